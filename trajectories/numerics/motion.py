"""Motion of the flange from a logged pose (and twist): rotations, a_o, ω, α, with a zero-phase filter.

The identification regressor needs the classical acceleration of the flange origin ``a_o`` (m/s²), the angular
velocity ``ω`` (rad/s) and angular acceleration ``α`` (rad/s²), all world axes. They come from the logged actual
pose/speed, low-pass filtered with a zero-phase Butterworth filter (:mod:`trajectories.numerics.filters`) and
differentiated by central differences (also zero-phase). The same filter is applied to the wrench so that the
measurement and the regressor see the same frequency response.

Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import rotvec_to_matrix_batch
from trajectories.numerics.derivatives import angular_velocity_from_rotations, central_derivative
from trajectories.numerics.filters import DEFAULT_CUTOFF_HZ, edge_samples, lowpass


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
