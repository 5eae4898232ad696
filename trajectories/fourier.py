"""The excitation trajectory: a finite Fourier series per TCP axis about a start pose, at rest at both ends.

Pure geometry, no I/O. The coefficients are chosen by the optimiser :mod:`ident.design`; reading and writing the
trajectory file is :mod:`ident.excitation_file`; :mod:`trajectories.preflight` checks it like any sweep.

Trajectory (Swevers' form)
--------------------------
Six axes ``i``: three translations of the flange origin (m, world axes) and the three components of a world
rotation vector θ (rad). With period ``T`` (s), ``H`` harmonics, ``ω_k = 2πk/T`` and coefficients ``a_ik, b_ik``:

* ``x_i(t)  = x_i0 + Σ_k (a_ik/ω_k) sin(ω_k t) − (b_ik/ω_k) cos(ω_k t)``  with ``x_i0 = Σ_k b_ik/ω_k`` so ``x_i(0) = 0``
* ``ẋ_i(t)  = Σ_k a_ik cos(ω_k t) + b_ik sin(ω_k t)``                         (m/s or rad/s)
* ``ẍ_i(t)  = Σ_k −a_ik ω_k sin(ω_k t) + b_ik ω_k cos(ω_k t)``                (m/s² or rad/s²)

Rest at both ends: ``Σ_k a_ik = 0`` (zero velocity) and ``Σ_k ω_k b_ik = 0`` (zero acceleration) at ``t = 0``; the
series is ``T``-periodic, so it is at rest again, at the start pose, after every whole period. The trajectory runs
``periods`` whole periods: ``duration = periods·T``.

Latency (why the designs are time-symmetric by default). If the wrench and the motion samples are offset by a small
time ``δ`` (sensor/pose latency, or a simulator's half-tick between the acceleration it applies and the state it
reports), least squares is biased by ``δ·M⁻¹ Σ Yᵀ W Ẏ θ`` to first order. For a trajectory that is even in time,
``x(−t) = x(t)`` (only the cosine terms: ``a_ik = 0``), ``R``, ``a``, ``α`` and every product ``ω ω`` are even and
``Ẏ`` is odd about ``t = 0`` and ``t = T/2``, so ``Σ Yᵀ W Ẏ = 0`` over the whole periods and the first-order
latency bias vanishes. Then ``x_i(t) = Σ_k (b_ik/ω_k)(1 − cos ω_k t)``, ``ẋ_i = Σ_k b_ik sin ω_k t``, ``ẍ_i =
Σ_k b_ik ω_k cos ω_k t``, and zero velocity at the ends holds by construction (what a general design's latency bias costs on the simulator
is in ``docs/how-it-works/identification.md``). :attr:`ident.design.DesignOptions.symmetric` = False frees the sine terms.

Pose: ``p(t) = p_start + x_{0:3}(t)``, ``R(t) = exp(S(θ(t)))·R_start`` (rotation about world axes through the TCP,
composed on SO(3), never by adding rotation-vector components). With the left Jacobian of SO(3)
``J_l(θ) = 1 + B(|θ|) S(θ) + C(|θ|) S(θ)²``, ``B = (1 − cos θ)/θ²``, ``C = (θ − sin θ)/θ³``:

* angular velocity ``ω = J_l(θ) θ̇`` (world, rad/s) — exactly ``S(ω) = Ṙ Rᵀ``;
* angular acceleration ``α = J_l(θ) θ̈ + J̇_l(θ, θ̇) θ̇`` (world, rad/s²).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix, skew
from trajectories.sweeps import Trajectory, TrajectorySamples
from trajectories.ur10e import HOME_Q

FORMAT_NAME = "ur-floating-excitation"
FORMAT_VERSION = 1
AXIS_NAMES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
"""The six axes of the series: flange-origin translations (m, world) and the world rotation vector θ (rad)."""


# ================================================================================================ Fourier series


def harmonic_frequencies(period: float, harmonics: int) -> NDArray[np.float64]:
    """Angular frequencies ``ω_k = 2πk/T`` (rad/s), ``k = 1..H``."""
    return 2.0 * math.pi * np.arange(1, harmonics + 1) / period


def fourier_basis(times: ArrayLike, period: float, harmonics: int) -> tuple[NDArray[np.float64], ...]:
    """Matrices ``(Φ_x, Φ_v, Φ_a, Φ_j)``, each ``(N, 2H)``, mapping coefficients ``[a_1..a_H, b_1..b_H]`` of one
    axis to its position offset, velocity, acceleration and jerk at ``times`` (s) — see the module docstring.

    The position basis includes the offset ``x_0 = Σ b_k/ω_k`` so that ``x(0) = 0``.
    """
    t = np.asarray(times, dtype=float).reshape(-1, 1)
    w = harmonic_frequencies(period, harmonics).reshape(1, -1)
    s, c = np.sin(w * t), np.cos(w * t)
    phi_x = np.hstack([s / w, (1.0 - c) / w])
    phi_v = np.hstack([c, s])
    phi_a = np.hstack([-w * s, w * c])
    phi_j = np.hstack([-w**2 * c, -w**2 * s])
    return phi_x, phi_v, phi_a, phi_j


def rest_constraint_matrix(period: float, harmonics: int) -> NDArray[np.float64]:
    """2×2H matrix ``E`` with ``E c = 0`` ⇔ zero velocity and acceleration at ``t = 0`` (hence at every ``kT``)."""
    w = harmonic_frequencies(period, harmonics)
    e = np.zeros((2, 2 * harmonics))
    e[0, :harmonics] = 1.0
    e[1, harmonics:] = w
    return e


# ================================================================================================ SO(3) helpers


def _abc(theta: float) -> tuple[float, float, float]:
    """``A = sinθ/θ``, ``B = (1 − cosθ)/θ²``, ``C = (θ − sinθ)/θ³`` (series near 0)."""
    if theta < 1e-3:
        x = theta * theta
        return 1.0 - x / 6.0 + x * x / 120.0, 0.5 - x / 24.0 + x * x / 720.0, 1.0 / 6.0 - x / 120.0 + x * x / 5040.0
    s, c = math.sin(theta), math.cos(theta)
    return s / theta, (1.0 - c) / theta**2, (theta - s) / theta**3


def _dbc(theta: float) -> tuple[float, float]:
    """``dB/dθ`` and ``dC/dθ`` (1/rad), series near 0."""
    if theta < 1e-3:
        return -theta / 12.0 + theta**3 / 180.0, -theta / 60.0 + theta**3 / 1260.0
    s, c = math.sin(theta), math.cos(theta)
    db = (theta * s - 2.0 * (1.0 - c)) / theta**3
    dc = (1.0 - c) / theta**3 - 3.0 * (theta - s) / theta**4
    return db, dc


def left_jacobian(theta: ArrayLike) -> NDArray[np.float64]:
    """Left Jacobian of SO(3): ``d/dt exp(S(θ)) = S(J_l(θ) θ̇) exp(S(θ))``."""
    th = np.asarray(theta, dtype=float)
    n = math.sqrt(float(th @ th))
    _, b, c = _abc(n)
    s = skew(th)
    return np.eye(3) + b * s + c * (s @ s)


def left_jacobian_rate(theta: ArrayLike, theta_dot: ArrayLike) -> NDArray[np.float64]:
    """``J̇_l = d/dt J_l(θ(t))`` for ``θ̇`` (1/s)."""
    th, thd = np.asarray(theta, dtype=float), np.asarray(theta_dot, dtype=float)
    n = math.sqrt(float(th @ th))
    _, b, c = _abc(n)
    db, dc = _dbc(n)
    n_dot = float(th @ thd) / n if n > 0.0 else 0.0
    s, sd = skew(th), skew(thd)
    return db * n_dot * s + b * sd + dc * n_dot * (s @ s) + c * (sd @ s + s @ sd)


# ================================================================================================ trajectory


class ExcitationTrajectory(Trajectory):
    """A Fourier-series excitation of the TCP about a start pose (see the module docstring); a
    :class:`~trajectories.sweeps.Trajectory`, so preflight and :func:`ident.sweep.execute_sweep` take it as a sweep.

    Args:
        start_pose: ur_rtde pose ``[x, y, z, rx, ry, rz]`` (m, rad) where the motion starts and ends at rest.
        period: ``T`` (s).
        periods: whole periods executed; ``duration = periods·T``.
        coefficients: ``(6, 2H)``: per axis (x, y, z in m; θx, θy, θz in rad) ``[a_1..a_H, b_1..b_H]``
            in m/s (rad/s).
        start_q: joints at the start pose (rad), the IK seed of the path.
        metadata: design figures carried into the saved file and the log sidecar (plain data: floats, str, lists).
    """

    def __init__(self, start_pose: ArrayLike, period: float, periods: int, coefficients: ArrayLike,
                 start_q: ArrayLike = HOME_Q, metadata: dict[str, Any] | None = None) -> None:
        self._start_pose = np.asarray(start_pose, dtype=float).reshape(6).copy()
        self.coefficients = np.asarray(coefficients, dtype=float).copy()
        self.start_q = np.asarray(start_q, dtype=float).reshape(6).copy()
        self.period = float(period)
        self.periods = int(periods)
        self.metadata = dict(metadata or {})
        if self.coefficients.ndim != 2 or self.coefficients.shape[0] != 6 or self.coefficients.shape[1] % 2:
            raise ValueError(f"coefficients must have shape (6, 2H), got {self.coefficients.shape}")
        if not (self.period > 0.0 and math.isfinite(self.period)) or self.periods < 1:
            raise ValueError("period must be > 0 s and periods ≥ 1")
        if not np.all(np.isfinite(self.coefficients)):
            raise ValueError("coefficients must be finite")

    @property
    def start_pose(self) -> NDArray[np.float64]:
        """The start (and end) pose ``[x, y, z, rx, ry, rz]`` (m, rad)."""
        return self._start_pose.copy()

    @property
    def harmonics(self) -> int:
        return self.coefficients.shape[1] // 2

    @property
    def duration(self) -> float:
        """Total time (s)."""
        return self.period * self.periods

    def describe(self) -> dict[str, Any]:
        """Sidecar description: kind, timing, and the whole trajectory file content (coefficients included)."""
        return {"kind": "excitation", "duration_s": self.duration, "period_s": self.period, "periods": self.periods,
                "harmonics": self.harmonics, "trajectory": self.to_dict()}

    def axes(self, t: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """Per-axis ``(x, ẋ, ẍ, x⃛)`` at ``t``, each ``(N, 6)`` (translations m…, rotation vector rad…)."""
        tt = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        phis = fourier_basis(tt, self.period, self.harmonics)
        return tuple(phi @ self.coefficients.T for phi in phis)

    def sample(self, t: ArrayLike) -> TrajectorySamples:
        """Pose, twist and acceleration at times ``t`` (s, clipped to ``[0, duration]``)."""
        tt = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        x, v, a, _ = self.axes(tt)
        r_start = rotvec_to_matrix(self._start_pose[3:])
        n = tt.size
        pose, twist, accel = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
        pose[:, :3] = self._start_pose[:3] + x[:, :3]
        twist[:, :3] = v[:, :3]
        accel[:, :3] = a[:, :3]
        for j in range(n):
            th, thd, thdd = x[j, 3:], v[j, 3:], a[j, 3:]
            jl = left_jacobian(th)
            pose[j, 3:] = matrix_to_rotvec(rotvec_to_matrix(th) @ r_start)
            twist[j, 3:] = jl @ thd
            accel[j, 3:] = jl @ thdd + left_jacobian_rate(th, thd) @ thd
        return TrajectorySamples(tt, pose, twist, accel)

    def rotations(self, t: ArrayLike) -> NDArray[np.float64]:
        """Rotation matrices ``R(t)`` (N, 3, 3)."""
        x = self.axes(t)[0]
        r_start = rotvec_to_matrix(self._start_pose[3:])
        return np.stack([rotvec_to_matrix(th) @ r_start for th in x[:, 3:]])

    # ------------------------------------------------------------------------------------------------ storage
    def to_dict(self) -> dict[str, Any]:
        """Plain data (YAML/JSON) form: format tag, timing, start pose/joints, coefficients per axis."""
        h = self.harmonics
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "duration_s": self.duration,
            "period_s": self.period,
            "periods": self.periods,
            "harmonics": h,
            "start_pose": [float(v) for v in self.start_pose],
            "start_q": [float(v) for v in self.start_q],
            "coefficients": {
                name: {"a": [float(v) for v in self.coefficients[i, :h]], "b": [float(v) for v in self.coefficients[i, h:]]}
                for i, name in enumerate(AXIS_NAMES)
            },
            "units": "translations: a, b in m/s; rotations (world rotation vector): a, b in rad/s; "
                     "x(t) = Σ a_k/ω_k sin ω_k t + b_k/ω_k (1 − cos ω_k t), ω_k = 2πk/period",
            "metadata": dict(self.metadata),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<data>") -> "ExcitationTrajectory":
        """Inverse of :meth:`to_dict`; raises ``ValueError`` naming ``source`` on a malformed file."""
        if not isinstance(data, dict):
            raise ValueError(f"{source}: not an excitation trajectory (a {type(data).__name__}, not a mapping)")
        try:
            if data.get("format") != FORMAT_NAME:
                raise ValueError(f"not an excitation trajectory (format {data.get('format')!r}, expected {FORMAT_NAME!r})")
            h = int(data["harmonics"])
            coeffs = np.zeros((6, 2 * h))
            for i, name in enumerate(AXIS_NAMES):
                coeffs[i, :h] = np.asarray(data["coefficients"][name]["a"], dtype=float).reshape(h)
                coeffs[i, h:] = np.asarray(data["coefficients"][name]["b"], dtype=float).reshape(h)
            traj = cls(
                start_pose=np.asarray(data["start_pose"], dtype=float),
                period=float(data["period_s"]),
                periods=int(data["periods"]),
                coefficients=coeffs,
                start_q=np.asarray(data.get("start_q", HOME_Q.tolist()), dtype=float),
                metadata=dict(data.get("metadata") or {}),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{source}: bad excitation trajectory: {exc}") from None
        rest = rest_constraint_matrix(traj.period, h) @ coeffs.T
        if not np.allclose(rest, 0.0, atol=1e-9):
            raise ValueError(f"{source}: coefficients do not start and end at rest (residual {np.abs(rest).max():.2e})")
        return traj
