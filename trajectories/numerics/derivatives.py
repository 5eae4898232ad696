"""Derivatives of sampled signals: central differences, the paper's five-point rule, ω from rotations.
Pure math: no I/O. All zero-phase (no delay), time along axis 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import small_rotation_log


def central_derivative(x: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """``dx/dt`` by second-order central differences on a possibly non-uniform grid (one-sided at the ends; two
    samples give their one difference)."""
    arr = np.asarray(x, dtype=float)
    return np.gradient(arr, np.asarray(t, dtype=float), axis=0, edge_order=2 if arr.shape[0] > 2 else 1)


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
