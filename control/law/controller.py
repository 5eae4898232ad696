"""The paper's admittance controller (Section 2.3) as pure, deterministic code: state in, command out, no I/O.

The law apart from the plumbing (in the style of ros2_controllers' admittance controller): the real-time loop
(:mod:`control.runner`) reads the robot, calls :meth:`AdmittanceController.step` and sends the pose it returns.

Pipeline of one step at rate ``f`` (``dt = 1/f`` s), all vectors in ``{W}``, torques about the TCP unless said:

1. **Bias** (N, N·m): ``w_u = w − w_bias``; ``w_bias`` is the mean of ``bias_samples`` readings at rest
   (:func:`calibrate_bias`, which refuses when the readings vary: someone is touching the mock-up). With a
   sensor correction configured and applied (``sensor_correction.apply``) also
   ``w_u ← w_u − (B·e(q̇, ĝ_T) − B₀·e(0, ĝ_T0))`` (:class:`control.sensor_correction.SensorCorrector`, ``R`` the
   model's rotation, ``R₀`` the start's).
2. **Spike rejection**: a sample with ``‖F_u‖ > 50 N`` or ``‖τ_u‖ > 8 N·m`` (or any non-finite component) is
   rejected whole and replaced by zeros, so it counts as "no contact" in the counters.
3. **Deadband, per axis** (Eq. 7): ``x_dead = x if |x| ≥ x_db else 0`` with ``F_db = 2.5 N``, ``τ_db = 0.20 N·m``.
4. **Confirmation counters** (Eq. 8), one for force, one for torque:
   ``c ← min(c + 1, N_conf)`` when any deadbanded component of the channel is non-zero, else ``c ← max(c − 2, 0)``.
   The counter is updated first, then the channel passes when ``c = N_conf``: sustained contact passes on its
   ``N_conf``-th consecutive above-threshold sample (8 steps = 64 ms at 125 Hz); the torque passes only while the
   force counter is saturated too.
5. **EMA** (Eq. 9): ``w_filt ← α·w_conf + (1 − α)·w_filt`` with ``α = 1.5·α0`` while the model speed ``‖v‖``
   (before this step) is below 5 mm/s, ``0.4·α0`` above; ``α0 = 0.06`` force, ``0.03`` torque (per step at 125 Hz;
   :meth:`ControllerParams.at_rate` rescales ``α0``). With ``ema_reset_unconfirmed`` (the default) a channel's
   filtered output and state are zero while the channel is not confirmed, so nothing reaches the integrator during a
   coast, as the paper's Sections 3–4 state ("no torque is forwarded to the rigid-body integrator", "no spurious
   translational inputs reach the rigid-body integrator", the filtered force "drops to zero once the confirmation
   counter clears", Simulation B with ``F_filt = 0`` from coast entry). Without it, Eq. 9 read literally lets the
   filtered wrench decay with ``(1 − α)^k`` after the counter drops (0.33 s for the force at speed), which keeps
   accelerating the body into the coast.
6. **Singularity brake** (Eq. 16, :func:`brake_factor`): ``β = min(β_vel, β_elbow, β_wrist) ∈ [0, 1]``.
7. **Floating body** (:class:`FloatingBodyModel`), translation (Eqs. 10–11) and rotation (Eqs. 12–15), then
   ``β`` and the integration of the pose (position explicitly, orientation exactly on SO(3)).

Determinism: every stage is plain Python float arithmetic in a fixed order (no numpy in the step, no threads, no
time), so the same inputs give the same bits. Logs write floats with ``repr``, which reads back exactly, hence
:func:`replay_model` fed a log's ``wrench_filtered_*`` and ``brake_factor`` from the sidecar's ``initial_pose``
reproduces its ``model_pose_*`` bit for bit (the paper's Simulation A, RMS 0.0 mm).

Late periods: a sample that stands for ``n`` elapsed periods (``periods`` of :meth:`AdmittanceController.step`, the
log's ``model_periods``) runs the pipeline ``n`` times on that sample, so the body's time is the robot's time; such a
log is reproduced bit for bit by :func:`replay_controller` from its raw columns (the filtered wrench of the runs in
between is not logged).
Plain floats are also for speed: numpy on 3-vectors costs ~100 µs a step; this costs a few µs.

Modules: :mod:`control.law.conditioner` (1–5), :mod:`control.law.brake` (6), :mod:`control.law.body` (7),
:mod:`control.law.step` (what a step reports), this one (the pipeline and the replays); the improved push phase in
:mod:`control.law.push_phase`, passed in or built here from ``params.inertial_compensation``.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.config import ControllerParams
from control.law.body import FloatingBodyModel, quat_to_matrix
from control.law.brake import brake_factor
from control.law.conditioner import BiasEstimate, WrenchConditioner
from control.law.contact_mode import ContactEmulation
from control.law.push_phase.pipeline import PushPhasePipeline
from control.law.step import StepResult
from control.law.vectors import ZERO6, Vec6
from control.payload import InertialParams
from control.sensor_correction import SensorCorrector
from trajectories.frames import GRAVITY

GRAVITY_TUPLE = tuple(float(x) for x in GRAVITY)


class AdmittanceController:
    """The full pipeline: bias → :class:`WrenchConditioner` → :class:`FloatingBodyModel`, with :func:`brake_factor`.

    Args:
        payload: the mock-up's inertial parameters (mass, CoM in ``{T}``, full inertia about the CoM).
        params: controller parameters at the loop's rate (:meth:`ControllerParams.at_rate`).
        pose0: initial model pose (the flange pose at the start), ur_rtde pose.
        bias: static wrench bias ``[F, τ]`` (N, N·m) from :func:`control.law.conditioner.calibrate_bias`.
        push_phase: the improved push phase's pipeline (:class:`control.law.push_phase.pipeline.PushPhasePipeline`)
            to run instead of the paper's step; default: one built from ``params`` when
            ``params.inertial_compensation``, else none.
    """

    __slots__ = ("payload", "params", "bias", "conditioner", "model", "push_phase", "calibrated_payload",
                 "_gravity_delta", "_gravity_at_rest", "_rest_rotation", "sensor_corrector", "last_correction",
                 "contact")

    def __init__(self, payload: InertialParams, params: ControllerParams, pose0: Sequence[float],
                 bias: Sequence[float] | BiasEstimate = ZERO6, push_phase: PushPhasePipeline | None = None) -> None:
        if isinstance(bias, BiasEstimate):
            bias = bias.bias
        b = tuple(float(x) for x in bias)
        if len(b) != 6 or not all(math.isfinite(x) for x in b):
            raise ValueError(f"bias must be 6 finite numbers, got {bias!r}")
        self.payload = payload
        self.params = params
        self.bias: Vec6 = b  # type: ignore[assignment]
        self.conditioner = WrenchConditioner(params)
        self.model = FloatingBodyModel(payload, params, pose0)
        # The improved push phase only when asked for (``push_phase``, or built from
        # ``params.inertial_compensation``); without it the paper's pipeline, bit for bit.
        if push_phase is None and params.inertial_compensation:
            push_phase = PushPhasePipeline(payload, params)
        self.push_phase = push_phase
        if push_phase is not None:
            self.conditioner = push_phase.conditioner
        # The contact mode (control/law/contact_mode.py) only when asked for, around the improved push phase.
        self.contact = ContactEmulation(params, push_phase) if params.contact_emulation and push_phase else None
        # The body the static bias was calibrated with; a later estimate's gravity differs from it.
        self.calibrated_payload = payload
        self._gravity_delta: tuple[float, float, float, float] | None = None
        self._gravity_at_rest: Vec6 = ZERO6
        self._rest_rotation = quat_to_matrix(self.model.quaternion)  # the orientation the bias was calibrated at
        # The reading's fitted systematic errors, relative to their value at rest where the bias was
        # calibrated (the model's start pose); only with ``apply``, so that a config without it runs the paper's bits.
        sc = params.sensor_correction
        self.sensor_corrector = SensorCorrector(sc, quat_to_matrix(self.model.quaternion)) \
            if sc is not None and sc.apply else None
        self.last_correction: Vec6 | None = None  # what the last step subtracted (world axes, N and N·m)

    def change_payload(self, payload: InertialParams, velocity: Sequence[float] | None = None,
                       angular_velocity: Sequence[float] | None = None,
                       first_body: tuple[float, float, float, float] | None = None) -> None:
        """Take a new estimate of the mock-up (online identification) between two steps.

        The emulated body changes without a jump (:meth:`FloatingBodyModel.change_payload`: pose kept, momentum
        conserved); the improved push phase compensates the new body's reaction; and the reading loses, every step
        from now, the gravity by which the new body differs from the one the static bias was calibrated with:
        ``Δw = [Δm·g, (R·Δh) × g]``, ``Δm = m' − m₀``, ``Δh = m'c' − m₀c₀`` (N, N·m; world axes, about the TCP; ``R``
        the model's rotation), since otherwise a grasped part's weight reads as a push.

        ``velocity``, ``angular_velocity`` (m/s, rad/s, world): the body's motion to carry over instead of the current
        one — the motion before the change's onset, so that what the new body's weight did to the model while it was
        read as a push is taken back (its momentum; the pose it moved is kept, no jump).

        ``first_body`` ``(m₁, c₁)`` (kg, m in {T}): the body that was on the sensor when the bias was calibrated, as
        now estimated, when it was not the configured one (a wrong config found out). The bias then holds that
        body's gravity difference at the rest orientation ``R₀``, ``Δw₁ = [Δm₁·g, (R₀·Δh₁) × g]`` with ``Δm₁ = m₁ − m₀``,
        ``Δh₁ = m₁c₁ − m₀c₀``, and the reading loses ``Δw(R) − Δw₁`` instead: zero for the same body at rest, so that
        correcting a wrong configured mass is not read as a push of its whole weight."""
        if velocity is not None and angular_velocity is not None:
            self.model.set_velocity(velocity, angular_velocity)
        self.model.change_payload(payload)
        # The model's body: the argument itself when it is an InertialParams, else one made of it.
        body = self.payload = self.model.payload
        if self.push_phase is not None:
            self.push_phase.change_payload(body)
        # In plain floats, as the rest of the switch: it runs inside one control period.
        p0 = self.calibrated_payload
        base = (float(p0.mass), *p0.com.tolist())
        self._gravity_delta = _mass_moment_delta((body.mass, *body.com.tolist()), base)
        if first_body is not None:
            self._gravity_at_rest = _gravity_wrench_world(_mass_moment_delta(first_body, base), self._rest_rotation)

    def step(self, wrench: Sequence[float], q: Sequence[float], qd: Sequence[float], periods: int = 1) -> StepResult:
        """One control step: the wrench read (``actual_TCP_force``: N, N·m), joints ``q`` (rad), ``q̇`` (rad/s).

        ``periods`` is how many control periods this sample stands for: 1 on time; ``n > 1`` after a late period, when
        the robot's clock says ``n·dt`` passed since the last sample. The whole pipeline then runs ``n`` times on this
        sample (the samples that were never read are taken equal to it, a zero-order hold), so the emulated body
        keeps the impulse ``F·n·dt`` and the counters, filters and decays keep the robot's time. Returns the last run.
        """
        w0, w1, w2, w3, w4, w5 = wrench
        b0, b1, b2, b3, b4, b5 = self.bias
        unbiased: Vec6 = (w0 - b0, w1 - b1, w2 - b2, w3 - b3, w4 - b4, w5 - b5)
        if self.sensor_corrector is not None:
            c0, c1, c2, c3, c4, c5 = self.last_correction = self.sensor_corrector.world(  # type: ignore[assignment]
                qd, quat_to_matrix(self.model.quaternion))
            unbiased = (unbiased[0] - c0, unbiased[1] - c1, unbiased[2] - c2,
                        unbiased[3] - c3, unbiased[4] - c4, unbiased[5] - c5)
        if self._gravity_delta is not None:
            unbiased = self._without_gravity_delta(unbiased)
        while periods > 1:
            self._step_unbiased(unbiased, q, qd)
            periods -= 1
        return self._step_unbiased(unbiased, q, qd)

    def _without_gravity_delta(self, w: Vec6) -> Vec6:
        d = _gravity_wrench_world(self._gravity_delta, quat_to_matrix(self.model.quaternion))  # type: ignore[arg-type]
        r = self._gravity_at_rest
        return (w[0] - d[0] + r[0], w[1] - d[1] + r[1], w[2] - d[2] + r[2],
                w[3] - d[3] + r[3], w[4] - d[4] + r[4], w[5] - d[5] + r[5])

    def _step_unbiased(self, unbiased: Vec6, q: Sequence[float], qd: Sequence[float]) -> StepResult:
        if self.contact is not None:
            return self.contact.step(self.model, unbiased, q, qd)
        if self.push_phase is not None:
            return self.push_phase.step(self.model, unbiased, q, qd)
        model = self.model
        rejected, dead, cf, ct, conf, filt, f_ok, t_ok = self.conditioner.step(unbiased, model.speed)
        beta = brake_factor(q, qd, self.params)
        model.step(filt, beta)
        return StepResult(unbiased, rejected, dead, cf, ct, conf, filt, model._v, model._w,  # noqa: SLF001
                          model._p + model._rotvec, beta, f_ok, t_ok)  # noqa: SLF001


def _mass_moment_delta(body: tuple[float, float, float, float], base: tuple[float, float, float, float]
                       ) -> tuple[float, float, float, float]:
    """``(Δm, Δh)`` of two bodies given as ``(m, c_x, c_y, c_z)`` (kg, m in {T}): ``m − m₀`` and ``m·c − m₀·c₀``."""
    m, cx, cy, cz = body
    m0, c0x, c0y, c0z = base
    return (m - m0, m * cx - m0 * c0x, m * cy - m0 * c0y, m * cz - m0 * c0z)


def _gravity_wrench_world(mh: tuple[float, float, float, float], r: tuple[float, ...]) -> Vec6:
    """``[m·g, (R·h) × g]`` (N, N·m, world, about the TCP) of a mass ``m`` (kg) with first moment ``h = m·c`` (kg·m,
    {T}) at the row-major rotation ``r``: in plain floats (it runs every step after a switch)."""
    dm, hx, hy, hz = mh
    gx, gy, gz = GRAVITY_TUPLE
    cx, cy, cz = r[0] * hx + r[1] * hy + r[2] * hz, r[3] * hx + r[4] * hy + r[5] * hz, r[6] * hx + r[7] * hy + r[8] * hz
    return (dm * gx, dm * gy, dm * gz, cy * gz - cz * gy, cz * gx - cx * gz, cx * gy - cy * gx)


def replay_model(payload: InertialParams, params: ControllerParams, pose0: Sequence[float],
                 wrench_filtered: ArrayLike, brake: ArrayLike
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Simulation A: the logged filtered wrench ``(N, 6)`` and brake factors ``(N,)`` through a fresh
    :class:`FloatingBodyModel` from ``pose0``.

    Returns ``(poses (N, 6), velocities (N, 3), angular_velocities (N, 3))``, row ``k`` being the state after step
    ``k`` — what the log's ``model_pose_*``, ``model_velocity_*``, ``model_angular_velocity_*`` hold; equal to them
    bit for bit when ``params`` are the run's (the sidecar's config at the sidecar's rate) and ``pose0`` its
    ``initial_pose``.
    """
    wf = np.asarray(wrench_filtered, dtype=float)
    br = np.asarray(brake, dtype=float).reshape(-1)
    if wf.ndim != 2 or wf.shape[1] != 6 or len(br) != len(wf):
        raise ValueError(f"wrench_filtered must be (N, 6) and brake (N,), got {wf.shape} and {br.shape}")
    model = FloatingBodyModel(payload, params, pose0)
    poses, vels, omegas = [], [], []
    for w, beta in zip(wf.tolist(), br.tolist()):
        model.step(w, beta)
        poses.append(model.pose())
        vels.append(model.velocity)
        omegas.append(model.angular_velocity)
    return (np.array(poses, dtype=float).reshape(-1, 6), np.array(vels, dtype=float).reshape(-1, 3),
            np.array(omegas, dtype=float).reshape(-1, 3))


def replay_controller(payload: InertialParams, params: ControllerParams, pose0: Sequence[float],
                      bias: Sequence[float], wrench: ArrayLike, q: ArrayLike, qd: ArrayLike,
                      periods: ArrayLike | None = None) -> list[StepResult]:
    """The whole pipeline replayed from a log's raw inputs (``actual_TCP_force``, ``actual_q``, ``actual_qd``) and,
    when given, its ``model_periods`` column (periods each sample stood for; default 1 each)."""
    ctrl = AdmittanceController(payload, params, pose0, bias)
    w = np.asarray(wrench, dtype=float).tolist()
    qq = np.asarray(q, dtype=float).tolist()
    qqd = np.asarray(qd, dtype=float).tolist()
    n = [1] * len(w) if periods is None else _periods_array(periods, len(w))
    return [ctrl.step(a, b, c, k) for a, b, c, k in zip(w, qq, qqd, n)]


def _periods_array(periods: ArrayLike, rows: int) -> list[int]:
    arr = np.asarray(periods, dtype=float).reshape(-1)
    if len(arr) != rows:
        raise ValueError(f"periods must have one entry per row ({rows}), got {len(arr)}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 1) or np.any(arr != np.round(arr)):
        raise ValueError("periods must be whole numbers ≥ 1 (the log's model_periods column)")
    return [int(x) for x in arr]
