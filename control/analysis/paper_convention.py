"""The coast and rotation figures as the paper reports them, beside the ones ``control validate`` measures by
default. Pure analysis: no I/O.

Two quantities of the paper's Tables 2 and 4 / Fig. 7 are not the ones a servo-tracking check would measure first,
so each is given under its own name (docs/how-it-works/paper-experiment.md):

* **Residual torque about the CoM** (``residual_torque_com_nm``): the bias-corrected reading ``[F, τ_TCP]`` (world
  axes, torque about the TCP) moved to the mock-up's CoM with Eq. 13, ``τ_CoM = τ_TCP − r_com × F`` with
  ``r_com = R(t)·c`` (``c`` the configured CoM in ``{T}``, m), then ``mean_t ‖τ_CoM‖`` over the coast (N·m). The
  paper's own check of this figure (its Section 4.2: "≈ ‖r_com‖·‖F_res‖") is about the CoM.
* **Rotation error, two conventions**, both from the first logged row ``k = 0`` and in world axes:

  - *geodesic* (:func:`geodesic_rotation_error_deg`): the angle of ``ΔR_robot(t)·ΔR_model(t)ᵀ`` with
    ``ΔR(t) = R(t)·R(0)ᵀ``, i.e. how far the robot's rotation since the start is from the model's, as one angle
    (°), independent of the start orientation and of any parametrisation;
  - *paper convention* (:func:`paper_convention_rotation`): per world axis ``j``, the change of the UR
    rotation-vector component ``r_j(t) − r_j(0)`` of ``actual_TCP_pose`` (the robot) against the model's angular
    velocity integrated per axis, ``Σ_k ω_j,k·(t_k − t_{k−1})`` (the model), error ``|robot − model|`` per axis.
    A rotation vector's rate is not ``ω``: ``ṙ = J_r⁻¹(r)·ω`` with ``J_r`` the right Jacobian of SO(3), which is
    the identity only at ``r = 0`` or for a turn about ``r``'s own axis. From an identity start about one fixed
    world axis the two conventions agree; from a start far from the identity (the paper's pose is a 120° rotation
    vector) the per-axis changes mix and scale the axes, and the paper-convention error is large and sign-flipped
    even when the robot follows the model exactly.

Per-axis RMS over the rows, total ``sqrt(mean over axes of RMS²)`` (the paper's total, as the default rotation
section's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.law.push_phase.compensator import wrench_about_com
from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix


def _rms(x: NDArray[np.float64]) -> float:
    a = x[np.isfinite(x)]
    return float(math.sqrt(np.mean(a * a))) if a.size else float("nan")


def torque_about_com(wrench_world: ArrayLike, poses: ArrayLike, com_tcp: ArrayLike) -> NDArray[np.float64]:
    """Eq. 13 per row: ``τ_CoM = τ_TCP − (R·c) × F`` (N·m, world axes), ``(n, 3)``; NaN where a row is not finite.

    Args:
        wrench_world: ``(n, 6)`` ``[F (N), τ about the TCP (N·m)]``, world axes.
        poses: ``(n, 6)`` TCP poses ``[p, rotation vector]`` (only the rotation is used).
        com_tcp: the CoM in ``{T}`` (m).
    """
    w = np.asarray(wrench_world, dtype=float)
    pose = np.asarray(poses, dtype=float)
    c = np.asarray(com_tcp, dtype=float)
    out = np.full((len(w), 3), np.nan)
    for i in range(len(w)):
        if np.all(np.isfinite(w[i])) and np.all(np.isfinite(pose[i, 3:])):
            out[i] = wrench_about_com(w[i].tolist(), (rotvec_to_matrix(pose[i, 3:]) @ c).tolist())[3:]
    return out


def mean_torque_about_com(wrench_world: ArrayLike, poses: ArrayLike, com_tcp: ArrayLike) -> float:
    """``mean_t ‖τ_CoM‖`` (N·m) over the finite rows: the coast's residual torque about the CoM."""
    tau = torque_about_com(wrench_world, poses, com_tcp)
    norms = np.linalg.norm(tau, axis=1)
    norms = norms[np.isfinite(norms)]
    return float(norms.mean()) if norms.size else float("nan")


def geodesic_rotation_error_deg(robot_poses: ArrayLike, model_poses: ArrayLike) -> NDArray[np.float64]:
    """Per row, the angle (°) of ``ΔR_robot·ΔR_modelᵀ`` with ``ΔR(t) = R(t)·R(0)ᵀ`` (each from its own first row)."""
    a, b = np.asarray(robot_poses, dtype=float), np.asarray(model_poses, dtype=float)
    out = np.full(len(a), np.nan)
    ok = np.all(np.isfinite(a[:, 3:]), axis=1) & np.all(np.isfinite(b[:, 3:]), axis=1)
    rows = np.flatnonzero(ok)
    if rows.size == 0:
        return out
    ra0t, rb0t = rotvec_to_matrix(a[rows[0], 3:]).T, rotvec_to_matrix(b[rows[0], 3:]).T
    for i in rows:
        d = (rotvec_to_matrix(a[i, 3:]) @ ra0t) @ (rotvec_to_matrix(b[i, 3:]) @ rb0t).T
        out[i] = math.degrees(float(np.linalg.norm(matrix_to_rotvec(d))))
    return out


@dataclass
class RotationConventions:
    """Both rotation errors of one run (module docstring): series over the log's rows and their RMS."""

    geodesic_deg: NDArray[np.float64] = field(repr=False)  # (N,) angle of ΔR_robot·ΔR_modelᵀ
    geodesic_rms_deg: float
    paper_robot_deg: NDArray[np.float64] = field(repr=False)  # (N, 3) r(t) − r(0), UR rotation-vector components
    paper_model_deg: NDArray[np.float64] = field(repr=False)  # (N, 3) ∫ω_model dt per world axis
    paper_error_deg: NDArray[np.float64] = field(repr=False)  # (N, 3) |robot − model|
    paper_rms_deg: NDArray[np.float64]  # (3,)
    paper_total_rms_deg: float


def paper_convention_rotation(time_s: ArrayLike, robot_poses: ArrayLike, model_omega: ArrayLike
                              ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The paper-convention rotation (°, world axes, from row 0): robot ``r(t) − r(0)`` of the logged rotation
    vectors, model ``Σ_{i≤k} ω_i·(t_i − t_{i−1})``, and ``|robot − model|``; each ``(N, 3)``."""
    t = np.asarray(time_s, dtype=float)
    rv = np.asarray(robot_poses, dtype=float)[:, 3:]
    w = np.nan_to_num(np.asarray(model_omega, dtype=float))
    robot = np.degrees(rv - rv[0])
    steps = np.diff(t, prepend=t[0])[:, None] * w
    model = np.degrees(np.cumsum(steps, axis=0))
    return robot, model, np.abs(robot - model)


def rotation_conventions(time_s: ArrayLike, robot_poses: ArrayLike, model_poses: ArrayLike,
                         model_omega: ArrayLike) -> RotationConventions:
    """Both rotation errors of a run: the geodesic angle and the paper's per-axis comparison (module docstring)."""
    geo = geodesic_rotation_error_deg(robot_poses, model_poses)
    robot, model, err = paper_convention_rotation(time_s, robot_poses, model_omega)
    per_axis = np.array([_rms(err[:, j]) for j in range(3)])
    return RotationConventions(geo, _rms(geo), robot, model, err, per_axis, float(math.sqrt(np.mean(per_axis ** 2))))
