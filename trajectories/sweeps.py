"""Trajectories of the flange and the paper's sinusoidal identification sweeps (Section 2.2, Eqs. 1 and 4).

The interface (:class:`Trajectory`) is shared by the sweeps here and by optimised excitation trajectories: a duration
and analytic samples of pose, twist and acceleration at any times. Everything is SI and world-frame
(``docs/reference/conventions.md``): positions in m, angles in rad, twists ``[v (m/s), ω (rad/s)]`` and accelerations
``[a (m/s²), α (rad/s²)]`` of the flange origin, world axes; poses are ur_rtde poses ``[x, y, z, rx, ry, rz]``.

Sweeps
------
A sweep moves one scalar ``s(t)`` (a displacement along a world axis, or an angle about a world axis through the TCP)
as the paper's sinusoid under a smooth amplitude envelope ``e(t)``::

    s(t) = A · e(t) · sin(2π f t),            0 ≤ t ≤ D
    ṡ(t) = A · (ė sin φ + e ω cos φ)                          φ = ω t, ω = 2π f
    s̈(t) = A · (ë sin φ + 2 ė ω cos φ − e ω² sin φ)

``e(t) = h(t/T_r) · h((D − t)/T_r)`` with the C³ "smootherstep" ``h(u) = 35u⁴ − 84u⁵ + 70u⁶ − 20u⁷`` (``u`` clipped to
[0, 1]), whose first three derivatives vanish at both ends. So ``e`` rises from 0 to 1 over the ramp ``T_r`` at the
start and falls back to 0 over ``T_r`` at the end, and every sweep starts and ends at rest at its start pose with
continuous velocity, acceleration and jerk. ``T_r`` is one period ``1/f`` (or ``D/2`` for a sweep shorter than two
periods).

**Cycles** count every period of the sinusoid in the sweep, the ramp-up and ramp-down periods included:
``D = cycles / f``. The paper's 4 cycles at 0.5 Hz are 8 s: one ramp-up cycle, two at full amplitude, one
ramp-down cycle. The rotation sweeps' 12 s at 0.5 Hz are 6 cycles.

* :class:`TranslationSweep` (Eq. 1): ``p(t) = p_start + s(t)·n`` along a world unit axis ``n``, orientation fixed.
* :class:`RotationSweep` (Eq. 4): ``R(t) = R_n(θ(t)) · R_start`` with ``θ = s``, the flange origin fixed: a true
  world-axis rotation about ``n`` through the TCP, never a sum of rotation-vector components. Then ``ω = θ̇ n`` and
  ``α = θ̈ n`` (``n`` is constant in ``{W}``).
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix
from trajectories.paper_protocol import (DEFAULT_FREQUENCY_HZ, DEFAULT_ROTATION_AMPLITUDE_RAD,  # noqa: F401
                                         DEFAULT_ROTATION_DURATION_S, DEFAULT_TRANSLATION_AMPLITUDE_M,
                                         DEFAULT_TRANSLATION_CYCLES)

AXES: dict[str, NDArray[np.float64]] = {
    "x": np.array([1.0, 0.0, 0.0]),
    "y": np.array([0.0, 1.0, 0.0]),
    "z": np.array([0.0, 0.0, 1.0]),
}
"""World axes by name."""


# ------------------------------------------------------------------------------------------------- interface


@dataclass(frozen=True)
class TrajectorySamples:
    """A trajectory sampled at ``N`` times.

    Attributes:
        time: (N,) s from the start of the trajectory.
        pose: (N, 6) ur_rtde poses of the flange ``[x, y, z, rx, ry, rz]`` (m, rad).
        twist: (N, 6) ``[v, ω]`` of the flange origin, world axes (m/s, rad/s).
        accel: (N, 6) ``[a, α]``: classical acceleration of the flange origin and angular acceleration, world axes
            (m/s², rad/s²).
        joints: optional (N, 6) joint positions (rad) for trajectories defined in joint space (``pose`` must then be
            their forward kinematics); preflight checks these instead of solving IK.
    """

    time: NDArray[np.float64]
    pose: NDArray[np.float64]
    twist: NDArray[np.float64]
    accel: NDArray[np.float64]
    joints: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        n = len(self.time)
        for name in ("pose", "twist", "accel") + (("joints",) if self.joints is not None else ()):
            shape = np.shape(getattr(self, name))
            if shape != (n, 6):
                raise ValueError(f"TrajectorySamples.{name} must have shape ({n}, 6), got {shape}")

    def __len__(self) -> int:
        return len(self.time)


class Trajectory(abc.ABC):
    """A flange trajectory of finite duration that starts and ends at rest.

    Subclasses give :attr:`duration` and :meth:`sample` with analytic derivatives; at and beyond the ends
    (``t ≤ 0``, ``t ≥ duration``) samples are the rest poses with zero twist and acceleration.
    """

    @property
    @abc.abstractmethod
    def duration(self) -> float:
        """Length of the trajectory (s)."""

    @abc.abstractmethod
    def sample(self, t: ArrayLike) -> TrajectorySamples:
        """Pose, twist and acceleration at times ``t`` (s, any shape flattened to (N,))."""

    @property
    def start_pose(self) -> NDArray[np.float64]:
        """Pose at ``t = 0`` (m, rad)."""
        return self.sample(np.zeros(1)).pose[0]

    def sample_at_rate(self, rate_hz: float) -> TrajectorySamples:
        """Samples on the control grid :func:`control_times` (what is both checked and executed)."""
        return self.sample(control_times(self.duration, rate_hz))

    def describe(self) -> dict[str, Any]:
        """Parameters for a log sidecar (plain types, SI units)."""
        return {"kind": type(self).__name__, "duration_s": float(self.duration)}


def control_times(duration: float, rate_hz: float) -> NDArray[np.float64]:
    """Control-cycle times ``t_k = k / rate`` (s) from 0 up to and including ``duration``.

    The last time is ``duration`` itself (a shorter last step when ``duration·rate`` is not a whole number), so the
    final command is the trajectory's rest pose.
    """
    if not (duration > 0.0 and math.isfinite(duration)):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    if not (rate_hz > 0.0 and math.isfinite(rate_hz)):
        raise ValueError(f"rate must be a positive number of Hz, got {rate_hz!r}")
    n = max(1, math.ceil(duration * rate_hz - 1e-9))
    t = np.arange(n + 1, dtype=float) / rate_hz
    t[-1] = duration
    return t


# ------------------------------------------------------------------------------------------------- envelope


def smootherstep(u: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``h(u) = 35u⁴ − 84u⁵ + 70u⁶ − 20u⁷`` and its first two derivatives, ``u`` clipped to [0, 1].

    ``h' = 140 u³(1−u)³`` and ``h'' = 420 u²(1−u)²(1−2u)``; ``h', h'', h'''`` vanish at 0 and 1 (C³ ramp).
    """
    x = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    y = 1.0 - x
    h = x**4 * (35.0 - 84.0 * x + 70.0 * x**2 - 20.0 * x**3)
    dh = 140.0 * x**3 * y**3
    ddh = 420.0 * x**2 * y**2 * (1.0 - 2.0 * x)
    return h, dh, ddh


def envelope(t: ArrayLike, duration: float, ramp: float) -> tuple[NDArray[np.float64], ...]:
    """Amplitude envelope ``e(t) = h(t/T_r)·h((D−t)/T_r)`` and ``ė``, ``ë`` (1, 1/s, 1/s²).

    With ``T_r ≤ D/2`` at most one factor differs from 1 at any time; outside [0, D] the envelope is 0.
    """
    tt = np.asarray(t, dtype=float)
    h1, d1, dd1 = smootherstep(tt / ramp)
    h2, d2, dd2 = smootherstep((duration - tt) / ramp)
    # d/dt of h((D−t)/T_r) is −h'/T_r; of h(t/T_r) is h'/T_r (chain rule).
    e = h1 * h2
    de = (d1 * h2 - h1 * d2) / ramp
    dde = (dd1 * h2 - 2.0 * d1 * d2 + h1 * dd2) / ramp**2
    return e, de, dde


# ---------------------------------------------------------------------------------------------------- sweeps


def _axis(axis: str | ArrayLike) -> tuple[str, NDArray[np.float64]]:
    """Name and unit vector of a world axis given as ``"x"``/``"y"``/``"z"`` or a 3-vector."""
    if isinstance(axis, str):
        key = axis.strip().lower()
        if key not in AXES:
            raise ValueError(f"axis must be one of x, y, z (or a 3-vector), got {axis!r}")
        return key, AXES[key].copy()
    v = np.asarray(axis, dtype=float).reshape(-1)
    norm = float(np.linalg.norm(v)) if v.shape == (3,) else 0.0
    if v.shape != (3,) or not math.isfinite(norm) or norm < 1e-12:
        raise ValueError(f"axis must be a non-zero finite 3-vector, got {axis!r}")
    n = v / norm
    for name, unit in AXES.items():
        if np.allclose(n, unit, atol=1e-12):
            return name, unit.copy()
    return "[" + ", ".join(f"{c:.4g}" for c in n) + "]", n


def _rotvec_near(rotation: NDArray[np.float64], reference: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vector of ``rotation`` equivalent form nearest ``reference``: ``θu`` or ``(θ − 2π)u``.

    Both describe the same rotation; picking the nearer keeps a commanded pose stream continuous through θ = π (the
    home orientation is a half-turn, where :func:`matrix_to_rotvec` would flip sign between samples).
    """
    rv = matrix_to_rotvec(rotation)
    theta = float(np.linalg.norm(rv))
    if theta < 1e-9:
        return rv
    alt = rv * (1.0 - 2.0 * math.pi / theta)
    return alt if np.linalg.norm(alt - reference) < np.linalg.norm(rv - reference) else rv


class SinusoidalSweep(Trajectory):
    """``s(t) = A·e(t)·sin(2πft)`` along or about one world axis; see the module docstring for the envelope.

    Args:
        start_pose: ur_rtde pose where the sweep starts and ends at rest (m, rad).
        axis: ``"x"``, ``"y"``, ``"z"`` or a world 3-vector (normalised).
        amplitude: ``A`` (m for translations, rad for rotations), > 0.
        frequency: ``f`` (Hz), > 0.
        cycles: number of periods including the ramp periods (``D = cycles / f``); exclusive with ``duration``.
        duration: ``D`` (s); exclusive with ``cycles``.
    """

    kind = "sweep"
    amplitude_unit = ""

    def __init__(self, start_pose: ArrayLike, axis: str | ArrayLike, amplitude: float, frequency: float,
                 cycles: float | None = None, duration: float | None = None) -> None:
        pose = np.asarray(start_pose, dtype=float).reshape(-1)
        if pose.shape != (6,) or not np.all(np.isfinite(pose)):
            raise ValueError(f"start_pose must be 6 finite numbers [x, y, z, rx, ry, rz], got {start_pose!r}")
        for name, value in (("amplitude", amplitude), ("frequency", frequency)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        if cycles is not None and duration is not None:
            raise ValueError("give cycles or duration, not both")
        if cycles is not None:
            if not (math.isfinite(cycles) and cycles > 0.0):
                raise ValueError(f"cycles must be positive, got {cycles!r}")
            duration = cycles / frequency
        if duration is None or not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"duration must be positive (s), got {duration!r}")
        self.start = pose
        self.axis_name, self.axis = _axis(axis)
        self.amplitude = float(amplitude)
        self.frequency = float(frequency)
        self._duration = float(duration)
        self.ramp = min(1.0 / self.frequency, 0.5 * self._duration)

    @property
    def duration(self) -> float:
        return self._duration

    @property
    def cycles(self) -> float:
        """Periods in the sweep, ramps included (``D·f``)."""
        return self._duration * self.frequency

    def profile(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``s, ṡ, s̈`` at times ``t`` (units of A, per s, per s²)."""
        tt = np.asarray(t, dtype=float).reshape(-1)
        e, de, dde = envelope(tt, self._duration, self.ramp)
        w = 2.0 * math.pi * self.frequency
        sn, cs = np.sin(w * tt), np.cos(w * tt)
        a = self.amplitude
        s = a * e * sn
        ds = a * (de * sn + e * w * cs)
        dds = a * (dde * sn + 2.0 * de * w * cs - e * w * w * sn)
        return s, ds, dds

    def describe(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "axis": self.axis_name,
            "axis_vector": [float(x) for x in self.axis],
            "amplitude": self.amplitude,
            "amplitude_unit": self.amplitude_unit,
            "frequency_hz": self.frequency,
            "cycles": self.cycles,
            "duration_s": self._duration,
            "ramp_s": self.ramp,
            "envelope": "C3 smootherstep ramp over the first and last ramp_s; cycles include the ramps",
            "start_pose": [float(x) for x in self.start],
        }


class TranslationSweep(SinusoidalSweep):
    """Eq. 1: ``p(t) = p_start + A·e(t)·sin(2πft)·n`` along world axis ``n``, orientation fixed at the start's.

    Defaults: the paper's amplitude for the axis (100 mm X/Y, 40 mm Z; other axes 100 mm), 0.5 Hz, 4 cycles.
    """

    kind = "translation"
    amplitude_unit = "m"

    def __init__(self, start_pose: ArrayLike, axis: str | ArrayLike, amplitude: float | None = None,
                 frequency: float = DEFAULT_FREQUENCY_HZ, cycles: float | None = None,
                 duration: float | None = None) -> None:
        if amplitude is None:
            name = axis.strip().lower() if isinstance(axis, str) else ""
            amplitude = DEFAULT_TRANSLATION_AMPLITUDE_M.get(name, DEFAULT_TRANSLATION_AMPLITUDE_M["x"])
        if cycles is None and duration is None:
            cycles = DEFAULT_TRANSLATION_CYCLES
        super().__init__(start_pose, axis, amplitude, frequency, cycles, duration)

    def sample(self, t: ArrayLike) -> TrajectorySamples:
        tt = np.asarray(t, dtype=float).reshape(-1)
        s, ds, dds = self.profile(tt)
        n = len(tt)
        pose = np.tile(self.start, (n, 1))
        pose[:, :3] += s[:, None] * self.axis
        twist = np.zeros((n, 6))
        twist[:, :3] = ds[:, None] * self.axis
        accel = np.zeros((n, 6))
        accel[:, :3] = dds[:, None] * self.axis
        return TrajectorySamples(tt, pose, twist, accel)


class RotationSweep(SinusoidalSweep):
    """Eq. 4: ``R(t) = R_n(θ(t))·R_start`` with ``θ(t) = Θ·e(t)·sin(2πft)``, about world axis ``n`` through the TCP.

    The flange origin stays at the start position; ``ω = θ̇·n``, ``α = θ̈·n`` (world axes).
    Defaults: Θ = 12°, 0.5 Hz, 12 s.
    """

    kind = "rotation"
    amplitude_unit = "rad"

    def __init__(self, start_pose: ArrayLike, axis: str | ArrayLike,
                 amplitude: float = DEFAULT_ROTATION_AMPLITUDE_RAD, frequency: float = DEFAULT_FREQUENCY_HZ,
                 cycles: float | None = None, duration: float | None = None) -> None:
        if cycles is None and duration is None:
            duration = DEFAULT_ROTATION_DURATION_S
        super().__init__(start_pose, axis, amplitude, frequency, cycles, duration)
        self._r_start = rotvec_to_matrix(self.start[3:])

    def sample(self, t: ArrayLike) -> TrajectorySamples:
        tt = np.asarray(t, dtype=float).reshape(-1)
        theta, dtheta, ddtheta = self.profile(tt)
        n = len(tt)
        pose = np.tile(self.start, (n, 1))
        reference = self.start[3:]
        for k in range(n):
            # A true world rotation applied on the left of the start orientation (Eq. 4); the rotvec form nearest the
            # start's keeps the stream continuous and makes each sample independent of which other times are asked.
            rotation = rotvec_to_matrix(theta[k] * self.axis) @ self._r_start
            pose[k, 3:] = _rotvec_near(rotation, reference)
        twist = np.zeros((n, 6))
        twist[:, 3:] = dtheta[:, None] * self.axis
        accel = np.zeros((n, 6))
        accel[:, 3:] = ddtheta[:, None] * self.axis
        return TrajectorySamples(tt, pose, twist, accel)


def paper_protocol(start_pose: ArrayLike) -> list[SinusoidalSweep]:
    """The paper's identification protocol from one start pose, in order: translations along X, Y, Z (100, 100,
    40 mm, 0.5 Hz, 4 cycles) then rotations about X, Y, Z (12°, 0.5 Hz, 12 s)."""
    sweeps: list[SinusoidalSweep] = [TranslationSweep(start_pose, a) for a in ("x", "y", "z")]
    sweeps += [RotationSweep(start_pose, a) for a in ("x", "y", "z")]
    return sweeps
