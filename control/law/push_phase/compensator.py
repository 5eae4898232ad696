"""The inertial-reaction compensation of the push phase: the wrench math and :class:`InertialCompensator`.
Pure math, no I/O (derivation in the package docstring and docs/push-phase.md)."""

from __future__ import annotations

from collections import deque
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.law.push_phase.settings import CompensationSettings
from control.payload import InertialParams
from trajectories.frames import GRAVITY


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
