"""The inertial-reaction compensation of the push phase: :class:`InertialCompensator` (the motion estimate and the
reaction it adds back, :func:`control.payload.inertial_reaction`) and the moves of a wrench's torque point between
TCP and CoM. Pure math, no I/O (derivation in the package docstring and docs/how-it-works/push-phase.md)."""

from __future__ import annotations

from collections import deque
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.law.push_phase.settings import CompensationSettings
from control.payload import InertialParams, cross3, inertial_reaction


def wrench_about_com(wrench: Sequence[float], com_world: Sequence[float]) -> tuple[float, ...]:
    """``[F, τ_TCP] → [F, τ_CoM]`` with ``τ_CoM = τ_TCP − c_w × F`` (Eq. 13 applied to one sample)."""
    f = tuple(wrench[:3])
    cf = cross3(com_world, f)
    return (f[0], f[1], f[2], wrench[3] - cf[0], wrench[4] - cf[1], wrench[5] - cf[2])


def wrench_about_tcp(wrench_com: Sequence[float], com_world: Sequence[float]) -> tuple[float, ...]:
    """Inverse of :func:`wrench_about_com`: ``τ_TCP = τ_CoM + c_w × F``."""
    f = tuple(wrench_com[:3])
    cf = cross3(com_world, f)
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
        kinematics: a ``trajectories.ur10e.UR10eModel`` for the ``"measured"`` source (created when needed).
    """

    def __init__(self, physical: InertialParams, dt: float, settings: CompensationSettings | None = None,
                 kinematics: object | None = None) -> None:
        self.physical = physical
        self.dt = float(dt)
        self.settings = settings or CompensationSettings()
        self._kin = kinematics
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
        # With a wrench–motion skew: the joints and the acceleration estimates of the last steps, newest first.
        skew = self.settings.wrench_skew_s / self.dt
        self._skew_steps = skew
        depth = int(np.ceil(skew)) + 3
        self._joint_history: deque[tuple[NDArray[np.float64], NDArray[np.float64]]] = deque(maxlen=depth)
        self._qdd_history: deque[NDArray[np.float64]] = deque(maxlen=depth)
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
        if self._skew_steps > 0.0:
            qv, qdv, qdd = self._skewed(qv, qdv, qdd, lead)
        elif lead:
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

    def _skewed(self, q: NDArray[np.float64], qd: NDArray[np.float64], qdd_half: NDArray[np.float64], lead: float
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The joints and the acceleration ``s`` (σ steps) before the sample, linear between the last samples:
        the joints as logged, the acceleration as the per-sample estimates ``â_k = a_{k−½} + L (a_{k−½} − a_{k−3/2})``
        (what the lead alone gives at the sample). (Interpolating the differences themselves, each the mean over
        its period, is right only at whole steps: half a step back it missed the instant's acceleration by
        3 % of a push's momentum on the simulator.)"""
        self._joint_history.appendleft((q.copy(), qd.copy()))
        self._qdd_history.appendleft(qdd_half + lead * (qdd_half - self._prev_qdd))
        self._prev_qdd = qdd_half
        joints, estimates = self._joint_history, self._qdd_history
        sigma = self._skew_steps
        i = min(int(sigma), len(joints) - 1)
        j = min(i + 1, len(joints) - 1)
        f = sigma - i

        def mix(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
            return a if f == 0.0 else (1.0 - f) * a + f * b

        return (mix(joints[i][0], joints[j][0]), mix(joints[i][1], joints[j][1]), mix(estimates[i], estimates[j]))

    # ------------------------------------------------------------------------------------------- the wrench
    def wrench(self, rotation: ArrayLike, velocity: Sequence[float], angular_velocity: Sequence[float],
               q: ArrayLike | None = None, qd: ArrayLike | None = None) -> NDArray[np.float64]:
        """Wrench to add to the bias-corrected reading this step (N, N·m; world, about the TCP).

        Args:
            rotation: ``R`` of the emulated body (model) at the start of the step.
            velocity, angular_velocity: the model's ``v_k`` (m/s) and ``ω_k`` (rad/s) at the start of the step.
            q, qd: the robot's joints (rad, rad/s), needed for the ``"measured"`` source.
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
        return comp
