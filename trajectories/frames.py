"""Frames, poses and rotations: the one definition of the project's geometric conventions.

Conventions (``docs/reference/conventions.md``):

* ``{W}`` world = robot base frame, Z up, gravity ``GRAVITY = [0, 0, -9.81]`` m/s².
* ``{T}`` TCP frame at the tool flange (F/T sensor origin); ``{B}`` body frame parallel to ``{T}`` at the CoM.
* A pose is a ur_rtde pose ``[x, y, z, rx, ry, rz]``: position in ``{W}`` (m), orientation as a rotation
  vector (axis·angle, rad) of ``{T}`` in ``{W}``.
* Rotations compose as rotation matrices; rotation-vector components are never added.

Every rotation-vector ↔ matrix conversion goes through this module: :func:`rotvec_to_matrix` /
:func:`matrix_to_rotvec` (pinocchio's ``exp3``; the logarithm written out for accuracy near π, where the UR10e's
home orientation sits, so every logged pose uses it) and the batch forms :func:`rotvec_to_matrix_batch` (scipy)
and :func:`small_rotation_log` (sample-to-sample steps of 10⁵-sample fits). The controller step's quaternions
(``control.law.body``, µs budget) are the one unrolled form elsewhere, tested against these.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

GRAVITY: NDArray[np.float64] = np.array([0.0, 0.0, -9.81])
"""Gravity in ``{W}`` (m/s²)."""



def skew(v: ArrayLike) -> NDArray[np.float64]:
    """Skew-symmetric matrix ``S(v)`` such that ``S(v) @ u == np.cross(v, u)``."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rotvec_to_matrix(rotvec: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix ``exp(S(θu))`` of a rotation vector ``θ·u`` (rad): pinocchio's ``exp3``."""
    return pin.exp3(np.asarray(rotvec, dtype=float).reshape(3))


def matrix_to_rotvec(rotation: ArrayLike) -> NDArray[np.float64]:
    """Rotation vector (rad, angle in [0, π]) of a rotation matrix.

    Numerically careful near 0 and π, where the plain ``acos`` formula loses the axis. Not pinocchio's ``log3``:
    within about 0.01 rad of π (the UR10e's home orientation is a half-turn) it returns the angle with errors near
    1e-11 rad, which finite differences of commanded poses turn into 1e-7 rad/s; this stays at 1e-15.
    """
    # Plain floats: numpy's per-call overhead on a 3×3 is most of the cost, and the simulator logs two poses a tick.
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(rotation, dtype=float).tolist()
    cos_theta = 0.5 * (r00 + r11 + r22 - 1.0)
    vee = (0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01))
    sin_theta = math.sqrt(vee[0] * vee[0] + vee[1] * vee[1] + vee[2] * vee[2])
    # atan2 keeps full precision at every angle, where acos(cos θ) loses digits near 0 and π.
    theta = math.atan2(sin_theta, cos_theta)
    if theta < 1e-6:
        return np.array(vee)
    if cos_theta > -0.9:
        scale = theta / sin_theta
        return np.array((vee[0] * scale, vee[1] * scale, vee[2] * scale))
    # Near π the antisymmetric part vanishes; the axis comes from the symmetric part, (R+Rᵀ)/2 = cosθ·1 + (1−cosθ)uuᵀ:
    # its column of the largest diagonal entry, uuᵀ's column i = u_i·u.
    versine = 1.0 - cos_theta
    diag = ((r00 - cos_theta) / versine, (r11 - cos_theta) / versine, (r22 - cos_theta) / versine)
    i = max(range(3), key=diag.__getitem__)
    rows = ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))
    column = [0.5 * (rows[j][i] + rows[i][j]) / versine for j in range(3)]
    column[i] = diag[i]
    norm = math.sqrt(max(diag[i], 1e-300))
    axis = [c / norm for c in column]
    if axis[0] * vee[0] + axis[1] * vee[1] + axis[2] * vee[2] < 0.0:
        theta = -theta
    return np.array((axis[0] * theta, axis[1] * theta, axis[2] * theta))


def pose_to_rt(pose: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Split a ur_rtde pose into ``(R, p)``: rotation matrix of ``{T}`` in ``{W}`` and position (m)."""
    p = np.asarray(pose, dtype=float)
    if p.shape != (6,):
        raise ValueError(f"a pose has 6 components [x, y, z, rx, ry, rz], got shape {p.shape}")
    return rotvec_to_matrix(p[3:]), p[:3].copy()


def rt_to_pose(rotation: ArrayLike, position: ArrayLike) -> NDArray[np.float64]:
    """ur_rtde pose ``[x, y, z, rx, ry, rz]`` from a rotation matrix and a position (m)."""
    return np.concatenate([np.asarray(position, dtype=float), matrix_to_rotvec(rotation)])


def rotate_world(pose: ArrayLike, world_rotvec: ArrayLike) -> NDArray[np.float64]:
    """Pose rotated about its own origin by a rotation given in ``{W}``: ``R_new = R_world(θ)·R``."""
    r, p = pose_to_rt(pose)
    return rt_to_pose(rotvec_to_matrix(world_rotvec) @ r, p)


def integrate_rotation(rotation: ArrayLike, omega_world: ArrayLike, dt: float) -> NDArray[np.float64]:
    """Integrate ``Ṙ = S(ω) R`` over ``dt`` for a constant world-frame angular velocity ω (rad/s): exact on SO(3)."""
    return rotvec_to_matrix(np.asarray(omega_world, dtype=float) * dt) @ np.asarray(rotation, dtype=float)


def rotation_error(r_target: ArrayLike, r_actual: ArrayLike) -> NDArray[np.float64]:
    """World-frame rotation vector taking ``r_actual`` to ``r_target``: ``log(R_target·R_actualᵀ)`` (rad)."""
    return matrix_to_rotvec(np.asarray(r_target, dtype=float) @ np.asarray(r_actual, dtype=float).T)


def pose_error(target: ArrayLike, actual: ArrayLike) -> NDArray[np.float64]:
    """``[Δp (m), Δθ (rad, world rotation vector)]`` from ``actual`` to ``target`` pose."""
    rt, pt = pose_to_rt(target)
    ra, pa = pose_to_rt(actual)
    return np.concatenate([pt - pa, rotation_error(rt, ra)])


def world_to_tcp(rotation: ArrayLike, vectors_world: ArrayLike) -> NDArray[np.float64]:
    """Express world-frame 3-vectors (shape (3,) or (N, 3)) in ``{T}``: ``x_T = Rᵀ x_W``."""
    rm = np.asarray(rotation, dtype=float)
    return np.asarray(vectors_world, dtype=float) @ rm


def world_to_tcp_batch(rotations: ArrayLike, vectors_world: ArrayLike) -> NDArray[np.float64]:
    """``x_T = R_kᵀ x_W`` per sample: rotations ``(N, 3, 3)`` (flange in world), vectors ``(N, 3)`` → ``(N, 3)``;
    written out per component (much faster than batched tiny matmuls)."""
    r = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    v = np.asarray(vectors_world, dtype=float).reshape(-1, 3)
    return r[:, 0, :] * v[:, 0:1] + r[:, 1, :] * v[:, 1:2] + r[:, 2, :] * v[:, 2:3]


def wrench_world_to_tcp(rotations: ArrayLike, wrenches_world: ArrayLike) -> NDArray[np.float64]:
    """World-axis wrenches ``(N, 6)`` (N, N·m) in each sample's ``{T}`` axes: ``[R_kᵀF, R_kᵀτ]`` (the torque
    point is unchanged)."""
    w = np.asarray(wrenches_world, dtype=float).reshape(-1, 6)
    return np.hstack([world_to_tcp_batch(rotations, w[:, :3]), world_to_tcp_batch(rotations, w[:, 3:])])


def rotvec_to_matrix_batch(rotvec: ArrayLike) -> NDArray[np.float64]:
    """``exp(S(r))`` for each row of an ``(N, 3)`` array of rotation vectors (rad) → ``(N, 3, 3)``: scipy's
    vectorised ``Rotation.from_rotvec`` (through the quaternion; 2× faster than Rodrigues written per entry)."""
    return Rotation.from_rotvec(np.asarray(rotvec, dtype=float).reshape(-1, 3)).as_matrix()


def small_rotation_log(rotation: ArrayLike) -> NDArray[np.float64]:
    """Rotation vector of each of ``(N, 3, 3)`` rotations whose angle is well below π (sample-to-sample steps).

    ``atan2(‖vee‖, cos θ)·vee/‖vee‖`` from the antisymmetric part, written out: scipy's ``Rotation.from_matrix``
    first re-orthogonalises every matrix and is 13× slower on the 10⁵-sample logs a fit differentiates.
    """
    rm = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
    vee = 0.5 * np.stack([rm[:, 2, 1] - rm[:, 1, 2], rm[:, 0, 2] - rm[:, 2, 0], rm[:, 1, 0] - rm[:, 0, 1]], axis=1)
    sin_t = np.linalg.norm(vee, axis=1)
    cos_t = 0.5 * (np.trace(rm, axis1=1, axis2=2) - 1.0)
    theta = np.arctan2(sin_t, cos_t)
    scale = np.where(sin_t > 1e-12, theta / np.where(sin_t > 1e-12, sin_t, 1.0), 1.0)
    return vee * scale[:, None]
