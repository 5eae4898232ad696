"""Static poses for payload identification from gravity alone (UR PolyScope's payload wizard, force_torque_tools).

At rest the sensor reads, in ``{T}``, ``F_T = m·γ + b_F`` and ``τ_T = −γ × (m·c) + b_τ`` with ``γ = Rᵀg``: the
mass, the first moment ``h = m·c`` and the bias are linear in the data, and they separate only if ``γ`` takes
directions spread over a cone (a single direction confounds ``m`` with ``b_F`` and the part of ``h`` along ``γ`` is
never seen). The poses tilt the flange about the TCP from the start orientation ``R₀`` by angles ``φ_k`` toward
azimuths ``ψ_k`` of a Fibonacci spiral over a spherical cap of half-angle ``max_tilt``::

    φ_k = max_tilt · √((k + ½)/N),   ψ_k = k · 137.5°,   R_k = R₀ · exp([ψ-axis]·φ_k),  position fixed

which spreads the gravity directions seen by the sensor evenly over the cap. Each pose is solved by IK from the
previous one (so consecutive moveJ paths are short) and must keep its joints inside the limits and the flange in
the workspace box; a candidate that does not is tilted back in steps of :data:`TILT_STEP_RAD` until it does.

Pure math: no I/O.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import matrix_to_rotvec
from trajectories.limits import PreflightError, RobotLimits
from trajectories.ur10e import IKError, UR10eModel

DEFAULT_POSES = 12
DEFAULT_MAX_TILT_RAD = math.radians(60.0)
"""Largest tilt of the flange from the start orientation (rad): enough spread of γ for m, c and the bias."""
TILT_STEP_RAD = math.radians(5.0)
GOLDEN_ANGLE_RAD = math.pi * (3.0 - math.sqrt(5.0))


def tilt_directions(n: int, max_tilt: float = DEFAULT_MAX_TILT_RAD) -> list[tuple[float, float]]:
    """``(φ_k, ψ_k)`` for ``k < n``: tilt and azimuth (rad) of the Fibonacci spiral over the cap."""
    return [(max_tilt * math.sqrt((k + 0.5) / n), k * GOLDEN_ANGLE_RAD) for k in range(n)]


def plan_static_poses(limits: RobotLimits, n: int = DEFAULT_POSES, max_tilt: float = DEFAULT_MAX_TILT_RAD,
                      model: UR10eModel | None = None) -> list[NDArray[np.float64]]:
    """Joint targets (rad) of ``n`` static poses about the flange pose at ``limits.home_q``.

    Raises :class:`PreflightError` when fewer than ``n`` poses fit the limits, or ``n < 3``."""
    if n < 3:
        raise PreflightError(f"--poses must be at least 3 (mass, CoM and bias need three gravity directions), got {n}")
    kin = model or UR10eModel()
    home = np.asarray(limits.home_q, dtype=float)
    r0, p0 = kin.fk(home)
    out: list[NDArray[np.float64]] = []
    seed = home
    for k, (tilt, azimuth) in enumerate(tilt_directions(n, max_tilt)):
        axis = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])  # in {T} at R₀
        found = None
        phi = tilt
        while phi >= 0.0 and found is None:
            rot = r0 @ pin.exp3(axis * phi)
            pose = np.concatenate([p0, matrix_to_rotvec(rot)])
            try:
                q = kin.ik(pose, seed)
            except IKError:
                q = None
            if q is not None and _allowed(q, kin, limits):
                found = q
            phi -= TILT_STEP_RAD
        if found is None:
            raise PreflightError(f"static pose {k + 1} of {n}: no tilt toward azimuth {math.degrees(azimuth) % 360:.0f}° "
                                 "keeps the joints in their limits and the flange in the workspace box")
        out.append(found)
        seed = found
    return out


def _allowed(q: ArrayLike, kin: UR10eModel, limits: RobotLimits) -> bool:
    qv = np.asarray(q, dtype=float)
    if np.any(qv < limits.joint_position_min) or np.any(qv > limits.joint_position_max):
        return False
    return limits.in_workspace(kin.fk(qv)[1])


def gravity_in_tcp(poses_q: list[NDArray[np.float64]], model: UR10eModel | None = None,
                   gravity: ArrayLike = (0.0, 0.0, -9.81)) -> NDArray[np.float64]:
    """``γ_k = R_kᵀ g`` of each pose (m/s², ``{T}``): what the plan spreads."""
    kin = model or UR10eModel()
    g = np.asarray(gravity, dtype=float)
    return np.array([kin.fk(q)[0].T @ g for q in poses_q])
