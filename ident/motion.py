"""Motion of the flange from a logged pose (and twist): rotations, a_o, ω, α, with a zero-phase filter.

The identification regressor needs the classical acceleration of the flange origin ``a_o`` (m/s²), the angular
velocity ``ω`` (rad/s) and angular acceleration ``α`` (rad/s²), all world axes. They come from the logged actual
pose/speed, low-pass filtered with a zero-phase Butterworth filter (``filtfilt``: forward and backward, so no
delay) and differentiated by central differences (also zero-phase). The same filter is applied to the wrench
(:func:`lowpass`) so that the measurement and the regressor see the same frequency response.

Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import butter, sosfiltfilt

from ident.options import DEFAULT_CUTOFF_HZ

FILTER_ORDER = 4


def rotvec_to_matrix_batch(rotvec: ArrayLike) -> NDArray[np.float64]:
    """Rodrigues' formula for each row of an ``(N, 3)`` array of rotation vectors (rad) → ``(N, 3, 3)``.

    ``R = cos θ·1 + sin θ·S(u) + (1 − cos θ)·u uᵀ``, written per entry; below 1e-9 rad the first-order ``1 + S(r)``.
    """
    r = np.asarray(rotvec, dtype=float).reshape(-1, 3)
    theta = np.sqrt(np.einsum("ij,ij->i", r, r))
    small = theta < 1e-9
    safe = np.where(small, 1.0, theta)
    x, y, z = (r / safe[:, None]).T
    c = np.cos(theta)
    s = np.sin(theta)
    c1 = 1.0 - c
    if np.any(small):
        # First order: c = 1, s·u = r, (1 − c) = 0.
        c[small], c1[small] = 1.0, 0.0
        s[small] = 1.0
        x[small], y[small], z[small] = r[small, 0], r[small, 1], r[small, 2]
    out = np.empty((len(r), 3, 3))
    xs, ys, zs = x * s, y * s, z * s
    out[:, 0, 0] = c + c1 * x * x
    out[:, 1, 1] = c + c1 * y * y
    out[:, 2, 2] = c + c1 * z * z
    xy, xz, yz = c1 * x * y, c1 * x * z, c1 * y * z
    out[:, 0, 1], out[:, 1, 0] = xy - zs, xy + zs
    out[:, 0, 2], out[:, 2, 0] = xz + ys, xz - ys
    out[:, 1, 2], out[:, 2, 1] = yz - xs, yz + xs
    return out


def small_rotation_log(rotation: ArrayLike) -> NDArray[np.float64]:
    """Rotation vector of each of ``(N, 3, 3)`` rotations whose angle is well below π (sample-to-sample steps)."""
    rm = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
    vee = 0.5 * np.stack([rm[:, 2, 1] - rm[:, 1, 2], rm[:, 0, 2] - rm[:, 2, 0], rm[:, 1, 0] - rm[:, 0, 1]], axis=1)
    sin_t = np.linalg.norm(vee, axis=1)
    cos_t = 0.5 * (np.trace(rm, axis1=1, axis2=2) - 1.0)
    theta = np.arctan2(sin_t, cos_t)
    scale = np.where(sin_t > 1e-12, theta / np.where(sin_t > 1e-12, sin_t, 1.0), 1.0)
    return vee * scale[:, None]


def lowpass(x: ArrayLike, rate_hz: float, cutoff_hz: float = DEFAULT_CUTOFF_HZ, order: int = FILTER_ORDER) -> NDArray[np.float64]:
    """Zero-phase Butterworth low-pass along axis 0 (``sosfiltfilt``); DC gain 1, no delay.

    The effective response is ``|H(f)|²`` of an order-``order`` Butterworth at ``cutoff_hz``.
    """
    arr = np.asarray(x, dtype=float)
    if cutoff_hz >= 0.5 * rate_hz:
        return arr.copy()
    sos = butter(order, cutoff_hz, btype="low", fs=rate_hz, output="sos")
    padlen = min(arr.shape[0] - 1, int(3 * rate_hz / cutoff_hz))
    return sosfiltfilt(sos, arr, axis=0, padlen=padlen)


def central_derivative(x: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """``dx/dt`` by second-order central differences on a possibly non-uniform grid (one-sided at the ends)."""
    return np.gradient(np.asarray(x, dtype=float), np.asarray(t, dtype=float), axis=0, edge_order=2)


def five_point_derivative(x: ArrayLike, dt: float) -> NDArray[np.float64]:
    """The paper's five-point central difference ``(−x₊₂ + 8x₊₁ − 8x₋₁ + x₋₂)/(12·dt)``; ends by ``np.gradient``."""
    arr = np.asarray(x, dtype=float)
    out = np.gradient(arr, dt, axis=0)
    if arr.shape[0] >= 5:
        out[2:-2] = (-arr[4:] + 8.0 * arr[3:-1] - 8.0 * arr[1:-3] + arr[:-4]) / (12.0 * dt)
    return out


def angular_velocity_from_rotations(rotation: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """World angular velocity (rad/s) at the samples from ``Ṙ = S(ω)R``.

    ``log(R_{k+1} R_kᵀ)/Δt`` is ω at the midpoint of each step (exact for constant ω over the step); the value at a
    sample is the mean of its two neighbouring midpoints, which is second-order accurate like a central difference.
    """
    r = np.asarray(rotation, dtype=float)
    tt = np.asarray(t, dtype=float)
    steps = small_rotation_log(r[1:] @ np.transpose(r[:-1], (0, 2, 1)))
    mid = steps / np.diff(tt)[:, None]
    out = np.empty((len(tt), 3))
    out[1:-1] = 0.5 * (mid[1:] + mid[:-1])
    out[0], out[-1] = mid[0], mid[-1]
    return out


@dataclass
class Motion:
    """Flange motion per sample (world axes): the regressor's inputs, plus translational velocity."""

    time: NDArray[np.float64]  # s
    rotation: NDArray[np.float64]  # (N, 3, 3)
    velocity: NDArray[np.float64]  # m/s
    accel: NDArray[np.float64]  # a_o, m/s²
    omega: NDArray[np.float64]  # rad/s
    alpha: NDArray[np.float64]  # rad/s²
    valid: NDArray[np.bool_]  # False near the ends, where the zero-phase filter has edge transients


def commanded_motion(t: ArrayLike, pose: ArrayLike, twist: ArrayLike, accel: ArrayLike, rate_hz: float,
                     cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> Motion:
    """Flange motion from the trajectory generator's own commanded pose, twist and acceleration (the sweep logs'
    ``commanded_*`` columns: analytic, world axes), through the same zero-phase filter as the wrench.

    The paper's variant (Section 2.2: the acceleration "from the second derivative of the commanded trajectory"):
    no differentiation at all, but the command leads the arm by the servo's lag (tens of ms), which the fit then
    reads as a smaller mass: a lag τ scales a sinusoid's fitted mass by ``cos(2πfτ)`` (on the simulator's paper
    sweeps the paper method's mass comes out 0.34 % below its value from the measured motion).
    """
    tt = np.asarray(t, dtype=float)
    p = np.asarray(pose, dtype=float)
    tw = lowpass(np.asarray(twist, dtype=float), rate_hz, cutoff_hz)
    ac = lowpass(np.asarray(accel, dtype=float), rate_hz, cutoff_hz)
    valid = np.ones(len(tt), dtype=bool)
    e = edge_samples(rate_hz, cutoff_hz)
    valid[:e] = False
    valid[-e:] = False
    return Motion(tt, rotvec_to_matrix_batch(p[:, 3:6]), np.ascontiguousarray(tw[:, :3]), np.ascontiguousarray(ac[:, :3]),
                  np.ascontiguousarray(tw[:, 3:6]), np.ascontiguousarray(ac[:, 3:6]), valid)


def edge_samples(rate_hz: float, cutoff_hz: float) -> int:
    """Samples dropped at each end: the filter's edge transient after two differentiations, ``2.5/f_c``
    (measured: below 0.1 % of the signal after that), and at least 5."""
    return max(5, int(np.ceil(2.5 * rate_hz / cutoff_hz)))


def estimate_motion(
    t: ArrayLike,
    pose: ArrayLike,
    speed: ArrayLike | None = None,
    rate_hz: float | None = None,
    cutoff_hz: float = DEFAULT_CUTOFF_HZ,
) -> Motion:
    """Filtered flange motion from a logged pose ``[x, y, z, rx, ry, rz]`` and optionally twist ``[v, ω]`` (world).

    Velocity and ω come from the twist when given (filtered), else from differentiating the filtered position
    and the rotations (:func:`angular_velocity_from_rotations`, then filtered). ``a_o`` and ``α`` are central
    derivatives of the filtered velocities. The rotation itself is taken unfiltered (pose noise is µrad).
    """
    tt = np.asarray(t, dtype=float)
    p = np.asarray(pose, dtype=float)
    rate = float(rate_hz) if rate_hz else float(1.0 / np.median(np.diff(tt)))
    rot = rotvec_to_matrix_batch(p[:, 3:6])
    if speed is not None:
        sp = lowpass(np.asarray(speed, dtype=float), rate, cutoff_hz)
        vel, omega = sp[:, :3], sp[:, 3:6]
    else:
        vel = central_derivative(lowpass(p[:, :3], rate, cutoff_hz), tt)
        omega = lowpass(angular_velocity_from_rotations(rot, tt), rate, cutoff_hz)
    accel = central_derivative(vel, tt)
    alpha = central_derivative(omega, tt)
    valid = np.ones(len(tt), dtype=bool)
    e = edge_samples(rate, cutoff_hz)
    valid[:e] = False
    valid[-e:] = False
    return Motion(tt, rot, np.ascontiguousarray(vel), accel, np.ascontiguousarray(omega), alpha, valid)
