"""Inertial-reaction compensation for the push phase (issue 8), and the stability limits of that feedback.

Pure math: no I/O. The derivation, the stability region and the measured figures are in ``docs/push-phase.md``.

Why
---
The F/T sensor sits between the flange and the physical mock-up, so it reads the external wrench *minus* the
mock-up's own inertial reaction (``shared/docs/conventions.md``). With the UR controller's payload configured to the
identified ``(m, c)`` its gravity is removed and, with ``c_w = R c``, ``I_w = R I_c Rᵀ`` and the CoM acceleration
``a_c = a_o + α × c_w + ω × (ω × c_w)``::

    F_read = F_ext − m a_c
    τ_read = τ_ext,TCP − c_w × m a_c − (I_w α + ω × I_w ω)

Fed unchanged to the admittance model ``m_v a = F − b v`` while the robot tracks the model (``a_c ≈ a``), the body
responds as ``(m_v + m) a = F_ext − b v``: a push transfers only ``m_v / (m_v + m)`` of its impulse to the emulated
body (one half when the virtual and physical masses match), and the rotation likewise sees ``I_v + I_p``.

What
----
:class:`InertialCompensator` adds back ``g · w_inertial`` (``g`` = ``compensation_gain``) with::

    w_inertial = [ m a_c ,  c_w × m a_c + I_w α + ω × I_w ω ]         (N, N·m; world axes, about the TCP)

from the identified payload and an estimate of the motion ``(a_o, ω, α)``:

* ``"commanded"``: the emulated body's own last step, one control step behind,
  ``a = (v_k − v_{k−1})/dt``, ``α = (ω_k − ω_{k−1})/dt``, ``ω = ω_k``: noise-free, deterministic from the model state.
* ``"measured"``: the robot's joints, ``[v, ω] = J(q) q̇`` and ``[a_o, α] = J(q) q̈ + J̇ q̇`` with
  ``q̈ = (q̇_k − q̇_{k−1})/dt`` (half a step behind the sensor; differencing noise), optionally smoothed.

When the UR's configured payload ``(m_cfg, c_cfg)`` differs from the identified one, the reading also carries the
gravity residual ``G(R) = [(m − m_cfg) g, c_w × m g − c_cfg,w × m_cfg g]``; the static bias calibrated at ``R0``
removed ``G(R0)``, so the compensator also subtracts ``G(R) − G(R0)``.

The torque path
---------------
Eq. 13 moves the filtered torque to the CoM, ``τ_CoM = τ_filt − c_w × F_filt``. Two things matter:

1. The compensation must add the torque ``c_w × m a_c`` together with the force ``m a_c``. Compensating the force
   alone makes Eq. 13 subtract ``c_w × m a_c`` once more: ``τ_CoM = τ_ext,CoM − I_w α − ω × I_w ω − c_w × m a_c``,
   a spurious torque that grows with the push. :func:`inertial_reaction` is consistent by construction, and with
   it ``τ_CoM = τ_ext,CoM`` exactly (plus estimate errors).
2. Eq. 13 is linear but the conditioning before it is not: per-axis deadbands, separate confirmation counters and
   different EMA coefficients for force and torque process ``τ_TCP = τ_CoM + c_w × F`` and ``F`` differently, so
   ``EMA_τ(db(τ_TCP)) − c_w × EMA_F(db(F)) ≠ EMA_τ(db(τ_CoM))``. A push through the CoM (``τ_CoM = 0``) then drives a
   rotation of up to the deadband (0.2 N·m per axis) during every rise and fall of the force, and through the
   filter mismatch, ``c_w × F`` times the difference of the two EMA step responses. The fix
   (``com_referenced_torque``) conditions the torque *about the CoM*: :func:`wrench_to_com` before the deadband,
   :func:`wrench_to_tcp` with the filtered force after the EMA, so the logged filtered torque is still about the TCP
   and the model's own Eq. 13 recovers the conditioned CoM torque. The force gating of the torque (Section 2.3)
   stays right: contact always has a force, and with the compensation the force reading is ``≈ F_ext`` so the gate
   opens and closes with the real contact.

Stability
---------
The compensation is a positive feedback of the measured or commanded acceleration through the EMA, the model and the
servo. :func:`closed_loop_matrix` builds the exact discrete-time closed loop of one channel (translation per axis, or
rotation about one principal axis) with the simulator's two-stage servo (:class:`ServoModel`), and
:func:`check_compensation_settings` refuses settings whose loop is not stable with the compensation 30 % stronger
(:class:`CompensationSettingsError`, a :class:`~control.config.ConfigError`).

The improved step
-----------------
:class:`PushPhasePipeline` (used by :class:`control.law.admittance.AdmittanceController` when
``inertial_compensation`` is on) adds, besides the compensation and the CoM torque, the :class:`ImpulseGate` (what
Eq. 8's confirmation and Eq. 7's deadband cut out of a confirmed contact) and one EMA coefficient with
impulse-preserving switching (Eq. 9's speed switch multiplies what is left in the filter by up to 3.9).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from control.config import PUSH_PHASE_SOURCES, ConfigError, ControllerParams, PushPhaseOptions
from control.payload import InertialParams
from trajectories.frames import GRAVITY

SOURCES = PUSH_PHASE_SOURCES
"""Where the compensator takes the motion from (module docstring)."""
_OPTIONS = PushPhaseOptions()

DEFAULT_SAFETY_FACTOR = 1.3
"""Settings are accepted when the loop is still stable with the compensation this much stronger (a 30 % mass
over-estimate, or a gain of 1.3). The linear loop puts the edge for a 25 % over-estimate at r = 0.24 (Table 1,
125 Hz), the simulator between 0.25 and 0.3 (``benchmarks/push_phase.py``): the check asks for 30 %, edge 0.29."""

RADIUS_TOLERANCE = 1e-9
"""A loop is accepted when its spectral radius is below 1 by at least this much (or, when the paper's own loop has a
pole on the unit circle — no damping and no decay, a truly free body — not above 1 by more)."""


class CompensationSettingsError(ConfigError):
    """Compensation settings outside the documented stability region (``docs/push-phase.md``)."""


# ================================================================================================ settings


@dataclass(frozen=True)
class CompensationSettings:
    """How the improved mode conditions the push phase; the defaults are the improved mode (docs/push-phase.md).

    The paper's pipeline is the controller with ``inertial_compensation`` off, not any setting here.

    Attributes:
        gain: fraction ``g`` of the inertial reaction added back (``compensation_gain``), 0 … 1.
        source: ``"commanded"`` or ``"measured"`` (module docstring).
        measured_lead: extrapolate the differenced acceleration (the mean over the last period) by this many
            steps, ``â = a_{k−½} + L (a_{k−½} − a_{k−3/2})``, towards the instant the sensor samples
            (``"measured"`` only). ½: the reading is the acceleration at the sample, the difference the mean over
            the period before it, half a step earlier (125 Hz, half-push scenarios: momentum error 2.8/2.0/4.4 % →
            1.2/0.4/2.9 %).
        extra_delay_steps: control steps of additional delay on the motion estimate (for the analysis and for
            robots whose reading lags the joint data).
        accel_filter_alpha: EMA coefficient per step on the measured acceleration (1 = none).
        com_referenced_torque: condition the torque about the CoM (the Eq. 13 fix, module docstring).
        impulse_gate: give back what Eq. 8's confirmation and Eq. 7's deadband cut out of a confirmed contact
            (:class:`ImpulseGate`); spikes still pass nothing.
        report_contact_until_settled: the reported force counter (``force_counter``/``force_confirmed`` of the
            step, what the validation's coast detection reads) stays saturated after a contact while the filtered
            force or the mock-up's reaction ``‖m â‖`` still exceeds the force deadband on an axis: the coast starts when
            the push has stopped arriving, as the paper's counter, which sees that reaction, has it. Only the
            reported value; the gating inside uses the counter as it is.
        residual_drag: ``k`` (N·s/m) of a known velocity-proportional residual ``−k v`` in the reading (the paper's
            residual sensor force, the simulator's ``velocity_drag``), added back as ``+k v`` with ``v`` the measured
            (or, for the commanded source, the model's) TCP velocity. 0 = not compensated.
        contact_ema_gain: one EMA coefficient ``α = gain·α0`` (force and torque) at every speed, instead of Eq. 9's
            switch between ``1.5·α0`` and ``0.4·α0`` (``None`` keeps Eq. 9). The high-speed ``0.4·α0`` was chosen
            against motion-induced artefacts that the compensation removes; it lags a push by ``(1 − α)/α`` steps
            (41 at 125 Hz) and drains what a push left in the filter into the first second of the coast.
        torque_ema_gain: the same for the torque alone (``None``: ``contact_ema_gain``). The defaults, 4·0.06 and
            8·0.03 (``α = 0.24`` for both at 125 Hz, a 25 ms time constant), take most of the filter's lag out of
            the push (velocity RMS 13 → 6 mm/s, rotation 0.3° → < 0.1° on a 4° turn, against 1.5·α0) and stay well
            inside the stability region (docs/push-phase.md).
        impulse_preserving_ema: when α changes (Eq. 9's speed switch, the contact EMA), rescale the filter state so
            that what is still to come out of it, ``y (1 − α)/α``, is unchanged. Eq. 9 as written multiplies it by
            ``(1 − α2)/α2 · α1/(1 − α1)`` (×3.9 when the body passes 5 mm/s early in a push, 1.5·α0 → 0.4·α0), so
            the emulated body receives more than the push gave.
    """

    # The user-facing defaults are the config's (controller.push_phase, control.config.PushPhaseOptions).
    gain: float = 1.0
    source: str = _OPTIONS.source
    measured_lead: float = _OPTIONS.lead_steps
    extra_delay_steps: int = 0
    accel_filter_alpha: float = 1.0
    com_referenced_torque: bool = _OPTIONS.com_referenced_torque
    impulse_gate: bool = _OPTIONS.impulse_gate
    report_contact_until_settled: bool = _OPTIONS.report_contact_until_settled
    residual_drag: float = _OPTIONS.residual_drag
    contact_ema_gain: float | None = _OPTIONS.contact_ema_gain
    torque_ema_gain: float | None = _OPTIONS.torque_ema_gain
    impulse_preserving_ema: bool = _OPTIONS.impulse_preserving_ema

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}, got {self.source!r}")
        if not 0.0 <= self.gain <= 2.0:
            raise ValueError(f"gain must be in [0, 2], got {self.gain}")
        if not 0.0 < self.accel_filter_alpha <= 1.0:
            raise ValueError(f"accel_filter_alpha must be in (0, 1], got {self.accel_filter_alpha}")
        if self.extra_delay_steps < 0:
            raise ValueError("extra_delay_steps must be ≥ 0")

    @classmethod
    def from_params(cls, params: ControllerParams, **overrides: object) -> "CompensationSettings":
        """The improved mode's settings for a controller config: ``compensation_gain`` and ``push_phase``."""
        o = params.push_phase
        kw: dict[str, object] = {
            "gain": float(params.compensation_gain), "source": o.source, "measured_lead": float(o.lead_steps),
            "com_referenced_torque": o.com_referenced_torque, "impulse_gate": o.impulse_gate,
            "report_contact_until_settled": o.report_contact_until_settled, "residual_drag": float(o.residual_drag),
            "contact_ema_gain": o.contact_ema_gain, "torque_ema_gain": o.torque_ema_gain,
            "impulse_preserving_ema": o.impulse_preserving_ema}
        kw.update(overrides)
        return cls(**kw)  # type: ignore[arg-type]


# ============================================================================================ the wrench math


def _cross(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    a0, a1, a2 = a
    b0, b1, b2 = b
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


def _matvec(m: NDArray[np.float64], v: Sequence[float]) -> tuple[float, float, float]:
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m.tolist()
    x, y, z = v
    return (m00 * x + m01 * y + m02 * z, m10 * x + m11 * y + m12 * z, m20 * x + m21 * y + m22 * z)


def com_acceleration(accel_origin: ArrayLike, omega: ArrayLike, alpha: ArrayLike, com_world: ArrayLike) -> NDArray[np.float64]:
    """CoM acceleration of a rigid body: ``a_c = a_o + α × c_w + ω × (ω × c_w)`` (m/s², world)."""
    a_o = np.asarray(accel_origin, dtype=float)
    w, al, c = (tuple(float(x) for x in np.asarray(v, dtype=float)) for v in (omega, alpha, com_world))
    return a_o + np.array(_cross(al, c)) + np.array(_cross(w, _cross(w, c)))


def inertial_reaction(params: InertialParams, rotation: ArrayLike, accel_origin: ArrayLike, omega: ArrayLike,
                      alpha: ArrayLike) -> NDArray[np.float64]:
    """The wrench the mock-up's own inertia takes out of a push (world axes, torque about the TCP).

    ``w = [m a_c, c_w × m a_c + I_w α + ω × I_w ω]`` with ``c_w = R c``, ``I_w = R I_c Rᵀ`` and
    ``a_c = a_o + α × c_w + ω × (ω × c_w)``. With the UR payload configured to ``params`` the sensor reads
    ``w_ext − w``; adding ``w`` back gives the external wrench.

    Args:
        params: identified payload (mass kg, CoM m in ``{T}``, inertia kg·m² about the CoM in ``{T}`` axes).
        rotation: ``R`` of ``{T}`` in ``{W}``.
        accel_origin: classical acceleration ``a_o`` of the flange origin (m/s², world).
        omega: angular velocity ``ω`` (rad/s, world).
        alpha: angular acceleration ``α`` (rad/s², world).
    """
    rm = np.asarray(rotation, dtype=float)
    c_w = _matvec(rm, params.com.tolist())
    w = tuple(float(x) for x in np.asarray(omega, dtype=float))
    al = tuple(float(x) for x in np.asarray(alpha, dtype=float))
    a_o = tuple(float(x) for x in np.asarray(accel_origin, dtype=float))
    ac_rot = _cross(al, c_w)
    ac_cen = _cross(w, _cross(w, c_w))
    m = params.mass
    f = (m * (a_o[0] + ac_rot[0] + ac_cen[0]), m * (a_o[1] + ac_rot[1] + ac_cen[1]), m * (a_o[2] + ac_rot[2] + ac_cen[2]))
    i_w = rm @ params.inertia @ rm.T
    iw_al = _matvec(i_w, al)
    gyro = _cross(w, _matvec(i_w, w))
    t_f = _cross(c_w, f)
    return np.array([f[0], f[1], f[2], t_f[0] + iw_al[0] + gyro[0], t_f[1] + iw_al[1] + gyro[1], t_f[2] + iw_al[2] + gyro[2]])


def gravity_residual(params: InertialParams, configured_mass: float, configured_com: ArrayLike, rotation: ArrayLike,
                     gravity: ArrayLike = GRAVITY) -> NDArray[np.float64]:
    """Gravity left in ``actual_TCP_force`` when the UR's payload ``(m_cfg, c_cfg)`` differs from the true one.

    ``G(R) = [m g − m_cfg g, (R c) × m g − (R c_cfg) × m_cfg g]`` (N, N·m; world, about the TCP).
    """
    rm = np.asarray(rotation, dtype=float)
    g = np.asarray(gravity, dtype=float)
    f_true, f_cfg = params.mass * g, float(configured_mass) * g
    c_true, c_cfg = rm @ params.com, rm @ np.asarray(configured_com, dtype=float)
    return np.concatenate([f_true - f_cfg, np.cross(c_true, f_true) - np.cross(c_cfg, f_cfg)])


def wrench_to_com(wrench: Sequence[float], com_world: Sequence[float]) -> tuple[float, ...]:
    """``[F, τ_TCP] → [F, τ_CoM]`` with ``τ_CoM = τ_TCP − c_w × F`` (Eq. 13 applied to one sample)."""
    f = tuple(wrench[:3])
    cf = _cross(com_world, f)
    return (f[0], f[1], f[2], wrench[3] - cf[0], wrench[4] - cf[1], wrench[5] - cf[2])


def wrench_to_tcp(wrench_com: Sequence[float], com_world: Sequence[float]) -> tuple[float, ...]:
    """Inverse of :func:`wrench_to_com`: ``τ_TCP = τ_CoM + c_w × F``."""
    f = tuple(wrench_com[:3])
    cf = _cross(com_world, f)
    return (f[0], f[1], f[2], wrench_com[3] + cf[0], wrench_com[4] + cf[1], wrench_com[5] + cf[2])


# ============================================================================================ the compensator


class InertialCompensator:
    """Per-step inertial-reaction compensation (stateful, deterministic, no I/O).

    Call :meth:`wrench` once per control step, *before* the model step, with the model's state at the start of the
    step (``v_k, ω_k`` and its rotation) and the robot's joints. It returns the 6-vector to add to the
    bias-corrected reading.

    Args:
        physical: the identified mock-up (what physically hangs on the sensor).
        dt: control period (s).
        settings: gain, source, delays, filter.
        configured_payload: ``(mass, com)`` the UR controller compensates; ``None`` = ``physical``'s (the paper's
            setup: ``actual_TCP_force`` then carries no gravity of the mock-up).
        bias_rotation: ``R0`` at which the static bias was calibrated (only used when the configured payload
            differs from ``physical``).
        kinematics: a ``trajectories.ur10e.UR10eModel`` for the ``"measured"`` source (created when needed).
    """

    def __init__(self, physical: InertialParams, dt: float, settings: CompensationSettings | None = None,
                 configured_payload: tuple[float, ArrayLike] | None = None,
                 bias_rotation: ArrayLike | None = None, kinematics: object | None = None) -> None:
        self.physical = physical
        self.dt = float(dt)
        self.settings = settings or CompensationSettings()
        self._kin = kinematics
        if configured_payload is None:
            self._gravity_mismatch = False
            self._cfg_mass, self._cfg_com = physical.mass, physical.com.copy()
        else:
            self._cfg_mass, self._cfg_com = float(configured_payload[0]), np.asarray(configured_payload[1], dtype=float)
            self._gravity_mismatch = not (self._cfg_mass == physical.mass and np.array_equal(self._cfg_com, physical.com))
        r0 = np.eye(3) if bias_rotation is None else np.asarray(bias_rotation, dtype=float)
        self._g0 = gravity_residual(physical, self._cfg_mass, self._cfg_com, r0) if self._gravity_mismatch else np.zeros(6)
        self.reset()

    def reset(self) -> None:
        """Forget the motion history (at rest)."""
        self._prev_v: tuple[float, ...] | None = None
        self._prev_w: tuple[float, ...] | None = None
        self._prev_qd: NDArray[np.float64] | None = None
        self._prev_qdd = np.zeros(6)
        self._last_velocity: tuple[float, ...] = (0.0, 0.0, 0.0)
        self._filtered = (0.0,) * 6
        self._history: deque[tuple[float, ...]] = deque([(0.0,) * 9] * self.settings.extra_delay_steps)
        self.last_motion: tuple[float, ...] = (0.0,) * 9  # [a_o, ω, α] used on the last step

    # ------------------------------------------------------------------------------------------- estimates
    def _commanded(self, velocity: Sequence[float], angular_velocity: Sequence[float]) -> tuple[float, ...]:
        v = tuple(float(x) for x in velocity)
        w = tuple(float(x) for x in angular_velocity)
        if self._prev_v is None or self._prev_w is None:
            a = al = (0.0, 0.0, 0.0)
        else:
            inv = 1.0 / self.dt
            a = tuple((v[i] - self._prev_v[i]) * inv for i in range(3))
            al = tuple((w[i] - self._prev_w[i]) * inv for i in range(3))
        self._prev_v, self._prev_w = v, w
        return (*a, *w, *al)

    def _kinematics(self) -> object:
        if self._kin is None:
            from trajectories.ur10e import UR10eModel  # pinocchio only when a joint-based source is used

            self._kin = UR10eModel()
        return self._kin

    def _measured(self, q: ArrayLike, qd: ArrayLike) -> tuple[float, ...]:
        kin = self._kinematics()
        qv, qdv = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        qdd = np.zeros(6) if self._prev_qd is None else (qdv - self._prev_qd) / self.dt
        self._prev_qd = qdv.copy()
        lead = float(self.settings.measured_lead)
        if lead:
            qdd_half = qdd
            qdd = qdd_half + lead * (qdd_half - self._prev_qdd)
            self._prev_qdd = qdd_half
        acc = kin.tcp_acceleration(qv, qdv, qdd)  # type: ignore[attr-defined]
        twist = kin.tcp_twist(qv, qdv)  # type: ignore[attr-defined]
        self._last_velocity = tuple(twist[:3].tolist())
        raw = (*acc[:3].tolist(), *acc[3:].tolist())
        b = self.settings.accel_filter_alpha
        if b < 1.0:
            raw = tuple(b * x + (1.0 - b) * y for x, y in zip(raw, self._filtered))
        self._filtered = raw
        return (*raw[:3], *twist[3:].tolist(), *raw[3:])

    # ------------------------------------------------------------------------------------------- the wrench
    def wrench(self, rotation: ArrayLike, velocity: Sequence[float], angular_velocity: Sequence[float],
               q: ArrayLike | None = None, qd: ArrayLike | None = None,
               commanded_pose: Sequence[float] | None = None) -> NDArray[np.float64]:
        """Wrench to add to the bias-corrected reading this step (N, N·m; world, about the TCP).

        Args:
            rotation: ``R`` of the emulated body (model) at the start of the step.
            velocity, angular_velocity: the model's ``v_k`` (m/s) and ``ω_k`` (rad/s) at the start of the step.
            q, qd: the robot's joints (rad, rad/s), needed for the ``"measured"`` source.
            commanded_pose: the pose streamed on the previous step (unused; kept for sources that need it).
        """
        s = self.settings
        if s.source == "commanded":
            motion = self._commanded(velocity, angular_velocity)
        elif q is None or qd is None:
            raise ValueError(f"the {s.source} source needs q and qd")
        else:
            motion = self._measured(q, qd)
        if s.extra_delay_steps:
            self._history.append(motion)
            motion = self._history.popleft()
        self.last_motion = motion
        comp = s.gain * inertial_reaction(self.physical, rotation, motion[0:3], motion[3:6], motion[6:9])
        if s.residual_drag:
            v = self._last_velocity if s.source == "measured" else tuple(float(x) for x in velocity)
            comp[0] += s.residual_drag * v[0]
            comp[1] += s.residual_drag * v[1]
            comp[2] += s.residual_drag * v[2]
        if self._gravity_mismatch:
            comp = comp - (gravity_residual(self.physical, self._cfg_mass, self._cfg_com, rotation) - self._g0)
        return comp


# ====================================================================================== confirmation catch-up


class ImpulseGate:
    """Eq. 8's gate without its impulse losses: what the confirmation and the deadband cut out of a real contact
    is given back, and a transient that never confirms still passes nothing.

    Per channel (force; torque, which as in Section 2.3 only passes while the force does):

    * while the counter climbs (``0 < c < N_conf``) the *un-deadbanded* samples are held, starting with the
      ``lookback`` samples before the counter left 0 (the rise below the deadband);
    * on the first confirmed step the held sum is released into the EMA with that step's sample; while confirmed,
      samples pass whole on the axes that rose above the deadband during the contact (the deadband decided that
      there is contact; it does not clip the contact's force), the other axes stay 0 as in the paper;
    * when the counter returns to 0 without having confirmed (a spike, Eq. 8's 3-step test), the held sum is dropped.

    Eq. 8 as written drops the first ``N_conf`` steps of every push (64 ms: 26 % of a 0.25 s constant shove, 11 % of
    a 0.3 s half-sine) and the deadband clips 2.5 N off every sample. What is not given back: the fall below the
    deadband after the last confirmed step (passing it would also pass the residuals that follow a contact).
    """

    __slots__ = ("_held", "_passing", "_prev_counter", "_history", "_lookback", "_active")

    def __init__(self, lookback: int) -> None:
        self._lookback = max(0, int(lookback))
        self.reset()

    def reset(self) -> None:
        self._held = [0.0] * 6
        self._passing = [False, False]
        self._prev_counter = [0, 0]
        self._active = [False] * 6
        self._history: deque[tuple[float, ...]] = deque(maxlen=self._lookback or 1)

    def update(self, sample: Sequence[float], force_counter: int, torque_counter: int, force_ok: bool,
               torque_ok: bool, deadband: Sequence[float] | None = None) -> tuple[float, ...]:
        """The wrench to feed the EMA this step, from the (compensated, spike-checked, un-deadbanded) sample.

        With ``deadband`` (Eq. 7's output) only the axes that rose above the deadband during this contact pass,
        so the sensor noise on the other axes stays out as in the paper.
        """
        out = [0.0] * 6
        held = self._held
        act = self._active
        if deadband is None:
            act[:] = [True] * 6
        for ch, (i, counter, ok) in enumerate(((0, force_counter, force_ok), (3, torque_counter, torque_ok))):
            if counter == 0 and not ok:
                act[i] = act[i + 1] = act[i + 2] = deadband is None
            elif deadband is not None:
                for j in range(i, i + 3):
                    if deadband[j] != 0.0:
                        act[j] = True
            if ok:
                for j in range(i, i + 3):
                    out[j] = (float(sample[j]) + held[j]) if act[j] else 0.0
                    held[j] = 0.0
                self._passing[ch] = True
            else:
                self._passing[ch] = False
                if counter == 0:
                    held[i] = held[i + 1] = held[i + 2] = 0.0
                else:
                    if self._prev_counter[ch] == 0 and self._lookback:
                        for past in self._history:
                            for j in range(i, i + 3):
                                held[j] += past[j]
                    for j in range(i, i + 3):
                        held[j] += float(sample[j])
            self._prev_counter[ch] = counter
        if self._lookback:
            self._history.append(tuple(float(x) for x in sample))
        return tuple(out)


# ============================================================================================ the improved step


def _conditioner_base() -> type:
    from control.law.admittance import WrenchConditioner

    return WrenchConditioner


class PushPhasePipeline:
    """The improved mode's step: compensation → (CoM torque) → conditioning (+ catch-up, contact EMA) → model.

    Used by :class:`control.law.admittance.AdmittanceController` when ``params.inertial_compensation`` is true; with it
    off the controller never builds one, so the paper's pipeline is untouched bit for bit.

    One step, ``w_u`` the bias-corrected reading, ``R, v_k, ω_k`` the model's state at the start of the step:

    1. ``w_c = w_u + g·w_inertial(â)`` (:class:`InertialCompensator`);
    2. with ``com_referenced_torque``: ``w_c ← [F, τ − c_w × F]`` (:func:`wrench_to_com`, ``c_w = R c``);
    3. spike, deadband, counters (:class:`control.law.admittance.WrenchConditioner`), the impulse gate
       (:class:`ImpulseGate`), the EMA with the contact coefficient and impulse-preserving switching;
    4. back to the TCP, ``τ_f ← τ_f + c_w × F_f`` (:func:`wrench_to_tcp`), so ``wrench_filtered`` keeps its meaning
       (torque about the TCP) and the model's Eq. 13 recovers the conditioned CoM torque; brake; model step.

    The log's ``wrench_deadband`` / ``wrench_confirmed`` then hold the compensated wrench with the torque about the
    CoM; ``wrench_unbiased`` stays the reading minus the bias; :attr:`last_compensation` is the added wrench.

    Args:
        virtual: the emulated body (the controller's payload: its mass, CoM and inertia drive the model).
        params: controller parameters at the loop's rate.
        physical: the identified mock-up hanging on the sensor (defaults to ``virtual``, the paper's setup).
        settings: the improved mode's settings (defaults from ``params``).
        check: refuse settings outside the stability region (:func:`check_compensation_settings`).
    """

    def __init__(self, virtual: InertialParams, params: ControllerParams, physical: InertialParams | None = None,
                 settings: CompensationSettings | None = None, check: bool = True,
                 configured_payload: tuple[float, ArrayLike] | None = None,
                 kinematics: object | None = None) -> None:
        self.params = params
        self.settings = settings or CompensationSettings.from_params(params)
        self.physical = physical or virtual
        self.report = check_compensation_settings(params, virtual, self.physical, self.settings) if check else None
        self.compensator = InertialCompensator(self.physical, params.dt, self.settings, configured_payload,
                                               kinematics=kinematics)
        self.conditioner = _make_conditioner(params, self.settings)
        self._c = tuple(float(x) for x in virtual.com)
        self.last_compensation: tuple[float, ...] = (0.0,) * 6
        self._in_contact = False

    def step(self, ctrl: object, unbiased: Sequence[float], q: Sequence[float], qd: Sequence[float]) -> object:
        """One improved step of ``ctrl`` (an :class:`~control.law.admittance.AdmittanceController`): a ``StepResult``."""
        from control.law.admittance import StepResult, brake_factor, quat_to_matrix

        model = ctrl.model  # type: ignore[attr-defined]
        rm = quat_to_matrix(model.quaternion)
        rot = np.array(rm).reshape(3, 3)
        comp = self.compensator.wrench(rot, model.velocity, model.angular_velocity, q, qd, model.pose())
        self.last_compensation = tuple(comp.tolist())
        w = tuple(u + c for u, c in zip(unbiased, self.last_compensation))
        cx, cy, cz = self._c
        c_w = (rm[0] * cx + rm[1] * cy + rm[2] * cz, rm[3] * cx + rm[4] * cy + rm[5] * cz,
               rm[6] * cx + rm[7] * cy + rm[8] * cz)
        if self.settings.com_referenced_torque:
            w = wrench_to_com(w, c_w)
        rejected, dead, cf, ct, conf, filt, f_ok, t_ok = self.conditioner.step(w, model.speed)
        if self.settings.com_referenced_torque:
            filt = wrench_to_tcp(filt, c_w)
        beta = brake_factor(q, qd, self.params)
        model.step(filt, beta)
        # The reported contact (the logged counter, which the validation's coast detection reads) lasts while the push
        # is still arriving: after the last confirmed sample the filter still delivers it, and the robot is still
        # catching up with the body (the mock-up's reaction ‖m â‖ on the sensor). In the paper's pipeline that
        # reaction is in the reading itself and keeps the counter saturated just so.
        cf_out, f_out = cf, f_ok
        if f_ok:
            self._in_contact = True
        elif self._in_contact and self.settings.report_contact_until_settled:
            db = self.params.force_deadband
            comp = self.last_compensation
            if (abs(filt[0]) >= db or abs(filt[1]) >= db or abs(filt[2]) >= db
                    or abs(comp[0]) >= db or abs(comp[1]) >= db or abs(comp[2]) >= db):
                cf_out, f_out = self.params.confirmation_steps, True
            else:
                self._in_contact = False
        return StepResult(tuple(unbiased), rejected, dead, cf_out, ct, conf, tuple(filt), model.velocity,
                          model.angular_velocity, model.pose(), beta, f_out, t_ok)


def _make_conditioner(params: ControllerParams, settings: CompensationSettings) -> object:
    base = _conditioner_base()
    lo, hi, thr = params.ema_low_speed_gain, params.ema_high_speed_gain, params.ema_speed_threshold
    a0f, a0t = params.force_ema_alpha, params.torque_ema_alpha
    g = settings.contact_ema_gain
    gt = settings.torque_ema_gain if settings.torque_ema_gain is not None else g
    contact = None if g is None else (min(1.0, g * a0f), min(1.0, (gt if gt is not None else g) * a0t))

    class PushPhaseConditioner(base):  # type: ignore[misc, valid-type]
        """Eqs. 7–8 as the paper's conditioner; the impulse gate; Eq. 9 with the contact EMA and, when α changes, the
        filter state rescaled so that the impulse still to come out of it is kept (``impulse_preserving_ema``)."""

        __slots__ = ("gate", "_alphas")

        def __init__(self) -> None:
            super().__init__(params)
            self.gate = ImpulseGate(params.confirmation_steps) if settings.impulse_gate else None
            self._alphas = (lo * a0f, lo * a0t)  # at rest

        def reset(self) -> None:
            super().reset()
            if getattr(self, "gate", None) is not None:
                self.gate.reset()
            self._alphas = (lo * a0f, lo * a0t)

        def step(self, unbiased: Sequence[float], model_speed: float) -> tuple:  # type: ignore[override]
            prev = self.filtered
            rejected, dead, cf, ct, conf, _, f_ok, t_ok = super().step(unbiased, model_speed)
            if self.gate is None:
                released = conf
            else:
                released = self.gate.update((0.0,) * 6 if rejected else unbiased, cf, ct, f_ok, t_ok, dead)
            if contact is not None:
                af, at = contact
            elif model_speed < thr:
                af, at = lo * a0f, lo * a0t
            else:
                af, at = hi * a0f, hi * a0t
            if settings.impulse_preserving_ema:
                # Pending output of an EMA in state y: Σ_{j>k} y_j = y (1 − α)/α with no more input. Keep it.
                pf, pt = self._alphas
                kf = (1.0 - pf) / pf * af / (1.0 - af) if af < 1.0 else 0.0
                kt = (1.0 - pt) / pt * at / (1.0 - at) if at < 1.0 else 0.0
                prev = (prev[0] * kf, prev[1] * kf, prev[2] * kf, prev[3] * kt, prev[4] * kt, prev[5] * kt)
            self._alphas = (af, at)
            bf, bt = 1.0 - af, 1.0 - at
            filt = (af * released[0] + bf * prev[0], af * released[1] + bf * prev[1], af * released[2] + bf * prev[2],
                    at * released[3] + bt * prev[3], at * released[4] + bt * prev[4], at * released[5] + bt * prev[5])
            self.filtered = filt
            return rejected, dead, cf, ct, conf, filt, f_ok, t_ok

    return PushPhaseConditioner()


# ========================================================================================= stability analysis


@dataclass(frozen=True)
class ServoModel:
    """Linear model of servoL tracking per Cartesian axis: the simulator's two-stage follower (docs/simulator.md).

    A set-point ``ẍ_s = ω_s² (x_c − x_s) − 2 ω_s ẋ_s`` (``ω_s = 2/lookahead``) follows the streamed target ``x_c``;
    the joints follow the set-point, ``ẍ = K_p (x_s − x) + K_d (ẋ_s − ẋ)`` (``K_p = gain``, ``K_d = 2√K_p``). The target
    moves to each new pose at constant speed over the period (``hold=False``: servoL's ``time``, and the simulator
    since it interpolates) or jumps to it and is held (``hold=True``: the simulator's first versions, whose robot then
    jerked within every 8 ms period), ``command_delay_s`` after the sample (one 2 ms tick). The robot's acceleration
    seen by the sensor is ``ẍ``.
    """

    omega_n: float  # rad/s, set-point filter
    kp: float = 500.0  # 1/s²
    kd: float = 2.0 * math.sqrt(500.0)  # 1/s
    command_delay_s: float = 0.002
    hold: bool = False

    @classmethod
    def from_params(cls, params: ControllerParams, command_delay_s: float = 0.002, hold: bool = False) -> "ServoModel":
        gain = float(params.servo_gain)
        return cls(2.0 / params.servo_lookahead, gain, 2.0 * math.sqrt(gain), command_delay_s, hold)

    @property
    def lag_s(self) -> float:
        """Tracking lag of a ramp (s): the set-point's ``2/ω_s`` plus the joints' ``K_d/K_p − 2/√K_p·…`` (≈ 0)."""
        return 2.0 / self.omega_n


@dataclass(frozen=True)
class LoopChannel:
    """One scalar channel of the push-phase loop (module docstring of :func:`closed_loop_matrix`).

    Translation: ``virtual = m_v`` (kg), ``physical = m_p``, ``estimate = m̂``, ``damping = b_t``.
    Rotation about a principal axis: the inertias (kg·m²) about the CoM, ``damping = 0``.
    """

    virtual: float
    physical: float
    estimate: float
    damping: float
    decay: float  # λ per step
    ema_alpha: float  # α per step
    name: str = ""


def _layout(settings: CompensationSettings) -> dict[str, int]:
    d = settings.extra_delay_steps
    names = (["F", "v"] + [f"vh{i}" for i in range(d + 1)] + ["p", "vs", "q", "vr"]
             + [f"vrh{i}" for i in range(d + 1)] + ["ahat", "araw"])
    return {n: i for i, n in enumerate(names)}


def _servo_maps(servo: ServoModel, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact transition maps of ``[p = x_c − x_s, v_s, q = x_s − x, v_r, u]`` over the command delay and the rest of
    the period; ``u`` is the target's speed (used only for a ramped target; a held one jumps between the maps)."""
    w, kp, kd = servo.omega_n, servo.kp, servo.kd
    ramp = 0.0 if servo.hold else 1.0
    a = np.array([[0.0, -1.0, 0.0, 0.0, ramp],
                  [w * w, -2.0 * w, 0.0, 0.0, 0.0],
                  [0.0, 1.0, 0.0, -1.0, 0.0],
                  [0.0, kd, kp, -kd, 0.0],
                  [0.0, 0.0, 0.0, 0.0, 0.0]])
    h = min(max(servo.command_delay_s, 0.0), dt)
    return expm(a * h), expm(a * (dt - h))


def loop_step(x: NDArray[np.float64], f_ext: float, channel: LoopChannel, settings: CompensationSettings,
              servo: ServoModel, dt: float, maps: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
              layout: dict[str, int] | None = None) -> NDArray[np.float64]:
    """One control step of the linearised push-phase loop of one channel (contact confirmed, β = 1, no caps).

    With the servo's states (:class:`ServoModel`: set-point error ``p = x_c − x_s``, set-point speed ``v_s``,
    joint error ``q = x_s − x``, robot velocity ``v_r``)::

        a_r   = K_p q + K_d (v_s − v_r)                        robot acceleration seen by the sensor
        â     = (v_{k−d} − v_{k−d−1})/dt (commanded)  or  (v_r,k−d − v_r,k−d−1)/dt (measured, then the lead L
                and the EMA β: â ← â + L (â − â_prev))
        F_c   = F_ext − m_p a_r + g m̂ â                    compensated reading
        F_f   = α F_c + (1 − α) F_f                          Eq. 9
        v⁺    = λ (v (1 − b dt/m_v) + dt F_f / m_v)          Eqs. 10–11
        servo: the two stages integrated exactly over the period; the new target takes over h after the
               sample, held (p += v⁺ dt) or ramping at v⁺ (ServoModel.hold)

    ``g`` = 0 is the paper's loop. Linear in ``(x, F_ext)``.
    """
    lay = layout or _layout(settings)
    phi1, phi2 = maps or _servo_maps(servo, dt)
    d = settings.extra_delay_steps
    y = x.copy()
    p, vs, q, vr = x[lay["p"]], x[lay["vs"]], x[lay["q"]], x[lay["vr"]]
    a_r = servo.kp * q + servo.kd * (vs - vr)
    if settings.source == "commanded":
        hist = [x[lay["v"]]] + [x[lay[f"vh{i}"]] for i in range(d + 1)]
    else:
        hist = [vr] + [x[lay[f"vrh{i}"]] for i in range(d + 1)]
    a_raw = (hist[d] - hist[d + 1]) / dt
    a_est = a_raw
    if settings.source == "measured" and settings.measured_lead:
        a_est = a_raw + settings.measured_lead * (a_raw - x[lay["araw"]])
    b = settings.accel_filter_alpha if settings.source == "measured" else 1.0
    ahat = b * a_est + (1.0 - b) * x[lay["ahat"]]
    f_c = f_ext - channel.physical * a_r + settings.gain * channel.estimate * ahat
    f_f = channel.ema_alpha * f_c + (1.0 - channel.ema_alpha) * x[lay["F"]]
    v = x[lay["v"]]
    v_next = channel.decay * (v * (1.0 - channel.damping * dt / channel.virtual) + dt * f_f / channel.virtual)
    z = phi1 @ np.array([p, vs, q, vr, v])  # until the new target takes over: the previous one (ramping at v_k)
    if servo.hold:
        z[0] += v_next * dt  # the held target jumps by one step of the model
    z[4] = v_next
    z = phi2 @ z
    y[lay["F"]] = f_f
    y[lay["v"]] = v_next
    for i in range(d, 0, -1):
        y[lay[f"vh{i}"]] = x[lay[f"vh{i - 1}"]]
        y[lay[f"vrh{i}"]] = x[lay[f"vrh{i - 1}"]]
    y[lay["vh0"]] = v
    y[lay["vrh0"]] = vr
    y[lay["p"]], y[lay["vs"]], y[lay["q"]], y[lay["vr"]] = z[0], z[1], z[2], z[3]
    y[lay["ahat"]] = ahat
    y[lay["araw"]] = a_raw
    return y


def closed_loop_matrix(channel: LoopChannel, settings: CompensationSettings, servo: ServoModel,
                       dt: float) -> NDArray[np.float64]:
    """State-transition matrix ``A`` of :func:`loop_step` (``x⁺ = A x`` with ``F_ext = 0``), column by column."""
    lay = _layout(settings)
    maps = _servo_maps(servo, dt)
    n = len(lay)
    a = np.empty((n, n))
    for i in range(n):
        x = np.zeros(n)
        x[i] = 1.0
        a[:, i] = loop_step(x, 0.0, channel, settings, servo, dt, maps, lay)
    return a


def spectral_radius(channel: LoopChannel, settings: CompensationSettings, servo: ServoModel, dt: float) -> float:
    """Largest closed-loop pole magnitude ``max |z_i|`` (< 1: stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(channel, settings, servo, dt)))))


def simulate_loop(channel: LoopChannel, settings: CompensationSettings, servo: ServoModel, dt: float,
                  f_ext: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Run the linear loop on a force sequence: model velocity ``v`` and robot velocity ``v_r`` per step."""
    lay = _layout(settings)
    maps = _servo_maps(servo, dt)
    x = np.zeros(len(lay))
    f = np.asarray(f_ext, dtype=float)
    v, vr = np.empty(len(f)), np.empty(len(f))
    for k, fk in enumerate(f):
        x = loop_step(x, float(fk), channel, settings, servo, dt, maps, lay)
        v[k], vr[k] = x[lay["v"]], x[lay["vr"]]
    return v, vr


# ---------------------------------------------------------------------------------------- the region


def _ema_alphas(params: ControllerParams, alpha0: float, settings: CompensationSettings, torque: bool = False) -> list[float]:
    """The EMA coefficients the pipeline can run with: Eq. 9's two, or the improved mode's fixed one."""
    gain = settings.contact_ema_gain
    if torque and settings.torque_ema_gain is not None and gain is not None:
        gain = settings.torque_ema_gain
    gains = [params.ema_low_speed_gain, params.ema_high_speed_gain] if gain is None else [gain]
    return sorted({min(1.0, alpha0 * g) for g in gains})


def loop_channels(params: ControllerParams, virtual: InertialParams, physical: InertialParams | None = None,
                  settings: CompensationSettings | None = None,
                  estimate: InertialParams | None = None) -> list[LoopChannel]:
    """The channels a config gives: translation, and rotation about each principal axis of the virtual inertia,
    each at every EMA coefficient the pipeline can use (low speed, high speed, contact)."""
    settings = settings or CompensationSettings()
    physical = physical or virtual
    estimate = estimate or physical
    out = []
    for alpha in _ema_alphas(params, params.force_ema_alpha, settings):
        out.append(LoopChannel(virtual.mass, physical.mass, estimate.mass, params.translational_damping,
                               params.translational_decay, alpha, f"translation α={alpha:.4g}"))
    moments, axes = np.linalg.eigh(virtual.inertia)
    for i in range(3):
        u = axes[:, i]
        ip, ie = float(u @ physical.inertia @ u), float(u @ estimate.inertia @ u)
        for alpha in _ema_alphas(params, params.torque_ema_alpha, settings, torque=True):
            out.append(LoopChannel(float(moments[i]), ip, ie, 0.0, params.rotational_decay, alpha,
                                   f"rotation axis {i + 1} (I_v={moments[i]:.3f}) α={alpha:.4g}"))
    return out


@dataclass(frozen=True)
class StabilityReport:
    """Spectral radius per channel: the paper's loop, at the settings, and at ``safety_factor`` times the gain."""

    radii: dict[str, float]
    radii_safety: dict[str, float]
    radii_paper: dict[str, float]
    safety_factor: float

    def limit(self, name: str) -> float:
        """Largest accepted radius of a channel: below 1 by :data:`RADIUS_TOLERANCE`; on the unit circle only when
        the paper's own loop has its pole there too (no damping and no decay: a truly free body)."""
        paper = self.radii_paper[name]
        return 1.0 + RADIUS_TOLERANCE if abs(paper - 1.0) <= RADIUS_TOLERANCE else 1.0 - RADIUS_TOLERANCE

    @property
    def margins(self) -> dict[str, float]:
        """``limit − radius`` per channel (the worse of the settings and the stronger gain); < 0 = outside."""
        return {k: self.limit(k) - max(self.radii[k], self.radii_safety[k]) for k in self.radii}

    @property
    def worst(self) -> float:
        return max(list(self.radii.values()) + list(self.radii_safety.values()))

    @property
    def stable(self) -> bool:
        return min(self.margins.values()) > 0.0


def default_servos(params: ControllerParams) -> tuple[ServoModel, ...]:
    """The servo model the region is drawn for: the target ramped over the period (servoL's ``time``, as the
    simulator does). :class:`ServoModel` with ``hold=True`` is a target applied at once and held
    (``docs/push-phase.md``, §7)."""
    return (ServoModel.from_params(params, hold=False),)


def stability_report(params: ControllerParams, virtual: InertialParams, physical: InertialParams | None = None,
                     settings: CompensationSettings | None = None,
                     servo: ServoModel | Sequence[ServoModel] | None = None,
                     safety_factor: float = DEFAULT_SAFETY_FACTOR) -> StabilityReport:
    """Closed-loop spectral radii of every channel (:func:`loop_channels`) under each servo model
    (:func:`default_servos` unless given): at the settings, at ``safety_factor`` times the gain, and with no
    compensation (the paper's loop, the reference for :meth:`StabilityReport.limit`)."""
    settings = settings or CompensationSettings.from_params(params)
    servos = default_servos(params) if servo is None else ((servo,) if isinstance(servo, ServoModel) else tuple(servo))
    dt = params.dt
    radii, radii_s, radii_p = {}, {}, {}
    strong = replace(settings, gain=min(2.0, settings.gain * safety_factor))
    paper = replace(settings, gain=0.0)
    for sv in servos:
        tag = f", {'held' if sv.hold else 'ramped'} target" if len(servos) > 1 else ""
        for ch in loop_channels(params, virtual, physical, settings):
            name = ch.name + tag
            radii[name] = spectral_radius(ch, settings, sv, dt)
            radii_s[name] = spectral_radius(ch, strong, sv, dt)
            radii_p[name] = spectral_radius(ch, paper, sv, dt)
    return StabilityReport(radii, radii_s, radii_p, safety_factor)


def check_compensation_settings(params: ControllerParams, virtual: InertialParams,
                                physical: InertialParams | None = None,
                                settings: CompensationSettings | None = None,
                                servo: ServoModel | Sequence[ServoModel] | None = None,
                                safety_factor: float = DEFAULT_SAFETY_FACTOR,
                                where: str = "controller") -> StabilityReport:
    """Refuse compensation settings outside the stability region; return the report when inside.

    Inside means: every channel's closed loop (translation; rotation about each principal axis; each EMA
    coefficient in use) has all poles strictly inside the unit circle (:meth:`StabilityReport.limit`) both at the
    settings and with the compensation ``safety_factor`` times stronger, under the servo model(s) of
    :func:`default_servos`.

    Raises:
        CompensationSettingsError: naming the worst channel, its pole radius, and what to change.
    """
    settings = settings or CompensationSettings.from_params(params)
    report = stability_report(params, virtual, physical, settings, servo, safety_factor)
    if not report.stable:
        name = min(report.margins.items(), key=lambda kv: kv[1])[0]
        radius = max(report.radii[name], report.radii_safety[name])
        ratio = virtual.mass / (physical or virtual).mass
        raise CompensationSettingsError(
            where, "compensation_gain",
            f"inertial compensation (gain {settings.gain:g}, source {settings.source}, delay "
            f"{settings.extra_delay_steps} step(s), {params.rate_hz:g} Hz, virtual/physical mass {ratio:.3g}) is "
            f"outside the stability region: {name} has a closed-loop pole at |z| = {radius:.6f} "
            f"(limit {report.limit(name):.6f}, checked up to gain ×{safety_factor:g})",
            "lower compensation_gain, make the virtual body heavier relative to the mock-up, or take the motion "
            "with less lag (no extra delay, less acceleration filtering) (docs/push-phase.md, 'Stability region')")
    return report


def min_stable_ratio(params: ControllerParams, physical: InertialParams, settings: CompensationSettings,
                     servo: ServoModel | Sequence[ServoModel] | None = None,
                     safety_factor: float = DEFAULT_SAFETY_FACTOR, lo: float = 0.02, hi: float = 20.0,
                     iterations: int = 12, grid: int = 16) -> float:
    """Edge of the region in the virtual/physical ratio ``r`` (mass and inertia scaled together).

    Scans ``r`` from ``hi`` down a geometric grid to the first setting outside the region, then bisects between it
    and the last one inside. Returns ``lo`` when the whole grid is inside and ``inf`` when ``hi`` is not.
    """

    def ok(r: float) -> bool:
        virtual = InertialParams(physical.mass * r, physical.com, physical.inertia * r)
        return stability_report(params, virtual, physical, settings, servo, safety_factor).stable

    if not ok(hi):
        return math.inf
    ratios = np.geomspace(hi, lo, grid)
    inside = hi
    for r in ratios[1:]:
        if not ok(float(r)):
            bad = float(r)
            break
        inside = float(r)
    else:
        return lo
    for _ in range(iterations):
        mid = math.sqrt(bad * inside)
        if ok(mid):
            inside = mid
        else:
            bad = mid
    return inside


__all__: list[str] = [
    "CompensationSettings", "CompensationSettingsError", "ImpulseGate", "InertialCompensator", "LoopChannel",
    "PushPhasePipeline",
    "ServoModel", "StabilityReport", "check_compensation_settings", "closed_loop_matrix", "com_acceleration", "default_servos",
    "gravity_residual", "inertial_reaction", "loop_channels", "loop_step", "min_stable_ratio",
    "simulate_loop", "spectral_radius", "stability_report", "wrench_to_com", "wrench_to_tcp", "SOURCES",
]
