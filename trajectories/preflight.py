"""Checks that run before anything moves: the whole path against the robot's limits, and each commanded pose.

:func:`preflight` samples a :class:`~trajectories.sweeps.Trajectory` on the control grid (exactly the commands that
will be streamed), then checks, in order:

1. every sample is finite;
2. the path starts at the flange pose of the start joints (no jump at the first servo command);
3. the workspace box for the flange origin (``limits.workspace_min/max``);
4. TCP speed ``|v|``, acceleration ``|a|``, angular speed ``|ω|`` and angular acceleration ``|α|`` (analytic);
5. IK reachability, solved sequentially, each sample seeded from the previous sample's joints (the first from the
   start joints), as servoL's IK follows the branch nearest the current joints;
6. joint position limits;
7. joint speeds ``q̇_k = (q_k − q_{k−1}) / Δt_k``, the speeds the servo would need between commands (a branch flip
   shows up here as an impossible speed), and joint accelerations, their differences (``joint_acceleration_max``);
8. singularity margins: elbow ``q3`` and wrist ``q5`` at least ``limits.singularity_margin`` from 0 and ±π (the
   paper's brake zone is 0.05–0.12 rad).

A refusal raises :class:`~trajectories.limits.PreflightError` naming the limit, the worst point on the path (t in s and
the pose) and the excess; other failed checks are listed after it. A pass returns a :class:`PreflightReport` with
the joint path and the margins.

:func:`check_pose` is the cheap per-command check (finite, workspace box) for loops that compute poses online;
:func:`check_joint_move` checks the path of the ``moveJ`` to the start joints from wherever the arm is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.limits import PreflightError, RobotLimits
from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix
from trajectories.sweeps import Trajectory, TrajectorySamples
from trajectories.ur10e import IKError, UR10eModel

START_POSITION_TOLERANCE = 2e-3
"""How far (m) the first sample may be from the start joints' flange position."""
START_ANGLE_TOLERANCE = 0.01
"""How far (rad) the first sample's orientation may be from the start joints' flange orientation."""

_AXIS = ("x", "y", "z")


def format_pose(pose: ArrayLike) -> str:
    """``[x, y, z (m), rx, ry, rz (rad)]`` with 4 decimals, for messages."""
    p = np.asarray(pose, dtype=float).reshape(-1)
    return "[" + ", ".join(f"{v:.4f}" for v in p) + "]"


def _where(samples: TrajectorySamples, k: int) -> str:
    return f"at t = {samples.time[k]:.3f} s (pose {format_pose(samples.pose[k])} m, rad)"


@dataclass
class PreflightReport:
    """What a passed preflight found. Arrays have one row per control sample.

    Attributes:
        time: (N,) s.  pose: (N, 6) commanded poses.  q: (N, 6) joint path (rad).
        qd: (N, 6) joint speeds between samples (rad/s; first row 0).
        elbow_margin, wrist_margin: (N,) distance (rad) of q3 and q5 from 0/±π.
    """

    rate_hz: float
    time: NDArray[np.float64]
    pose: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    elbow_margin: NDArray[np.float64]
    wrist_margin: NDArray[np.float64]
    peaks: dict[str, float] = field(default_factory=dict)

    @property
    def start_q(self) -> NDArray[np.float64]:
        """Joints at the first sample (rad)."""
        return self.q[0]

    def summary(self) -> dict[str, Any]:
        """Plain-type figures for a log sidecar."""
        return {
            "samples": int(len(self.time)),
            "rate_hz": float(self.rate_hz),
            "min_elbow_margin_rad": float(np.min(self.elbow_margin)),
            "min_wrist_margin_rad": float(np.min(self.wrist_margin)),
            "max_joint_speed_rad_s": [float(x) for x in np.max(np.abs(self.qd), axis=0)],
            **{k: float(v) for k, v in self.peaks.items()},
        }


@dataclass
class _Violation:
    limit: str
    message: str


def _refuse(violations: Sequence[_Violation]) -> None:
    if not violations:
        return
    first = violations[0]
    others = [v.limit for v in violations[1:]]
    tail = f" (also failed: {', '.join(others)})" if others else ""
    raise PreflightError(f"preflight refused the path: {first.message}{tail}; nothing moved")


def _check_box(samples: TrajectorySamples, limits: RobotLimits) -> _Violation | None:
    pos = samples.pose[:, :3]
    below = limits.workspace_min - pos  # > 0 where outside
    above = pos - limits.workspace_max
    excess = np.maximum(below, above)
    k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    if excess[k, j] <= 0.0:
        return None
    side, bound = ("below the minimum", limits.workspace_min[j]) if below[k, j] > 0 else \
        ("above the maximum", limits.workspace_max[j])
    return _Violation("workspace box", (
        f"workspace box: flange {_AXIS[j]} = {pos[k, j]:.4f} m {_where(samples, int(k))} is "
        f"{excess[k, j] * 1e3:.1f} mm {side} {bound:.4f} m (robot limits workspace)"))


def _check_norm(samples: TrajectorySamples, values: NDArray[np.float64], limit: float, what: str, key: str,
                unit: str) -> _Violation | None:
    norms = np.linalg.norm(values, axis=1)
    k = int(np.argmax(norms))
    if norms[k] <= limit:
        return None
    return _Violation(what, (
        f"{what}: {norms[k]:.4g} {unit} {_where(samples, k)} is {norms[k] - limit:.4g} {unit} over the "
        f"limit {limit:.4g} {unit} ({key})"))


def _start_check(samples: TrajectorySamples, q_start: NDArray[np.float64], model: UR10eModel) -> _Violation | None:
    rotation, position = model.fk(q_start)
    d_pos = float(np.linalg.norm(samples.pose[0, :3] - position))
    d_ang = float(np.linalg.norm(matrix_to_rotvec(rotvec_to_matrix(samples.pose[0, 3:]) @ rotation.T)))
    if d_pos <= START_POSITION_TOLERANCE and d_ang <= START_ANGLE_TOLERANCE:
        return None
    start_pose = np.concatenate([position, matrix_to_rotvec(rotation)])
    return _Violation("start pose", (
        f"start pose: the path starts at {format_pose(samples.pose[0])}, {d_pos * 1e3:.1f} mm and "
        f"{math.degrees(d_ang):.2f}° from the start joints' flange pose {format_pose(start_pose)} "
        f"(tolerance {START_POSITION_TOLERANCE * 1e3:.0f} mm, {math.degrees(START_ANGLE_TOLERANCE):.2f}°): "
        "start the trajectory at the start joints' pose"))


def solve_joint_path(samples: TrajectorySamples, q_start: ArrayLike,
                     model: UR10eModel) -> tuple[NDArray[np.float64], int | None]:
    """Sequential IK of every sample, each seeded from the previous solution (the first from ``q_start``).

    Returns the joint path (rad) and ``None``, or the path up to the first sample with no solution near its seed
    and that sample's index.
    """
    q = np.empty((len(samples), 6))
    seed = np.asarray(q_start, dtype=float)
    for k in range(len(samples)):
        try:
            seed = model.ik(samples.pose[k], seed)
        except IKError:
            return q[:k], k
        q[k] = seed
    return q, None


def _check_joint_positions(samples: TrajectorySamples, q: NDArray[np.float64],
                           limits: RobotLimits) -> _Violation | None:
    lo_excess = limits.joint_position_min - q
    hi_excess = q - limits.joint_position_max
    excess = np.maximum(lo_excess, hi_excess)
    k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    if excess[k, j] <= 0.0:
        return None
    bound, side = (limits.joint_position_min[j], "below its minimum") if lo_excess[k, j] > 0 else \
        (limits.joint_position_max[j], "above its maximum")
    return _Violation("joint position limit", (
        f"joint position limit: joint {j + 1} at {q[k, j]:.4f} rad {_where(samples, int(k))} is "
        f"{excess[k, j]:.4f} rad {side} {bound:.4f} rad (joint_position_min/max)"))


def _check_joint_rates(samples: TrajectorySamples, values: NDArray[np.float64], limit: NDArray[np.float64],
                       what: str, unit: str, key: str) -> _Violation | None:
    """The joint whose speed (or acceleration) exceeds its limit most, relative to that limit."""
    ratio = np.abs(values) / limit
    k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    if ratio[k, j] <= 1.0:
        return None
    return _Violation(f"joint {what}", (
        f"joint {what} limit: joint {j + 1} needs {abs(values[k, j]):.4f} {unit} {_where(samples, int(k))}, "
        f"{abs(values[k, j]) - limit[j]:.4f} {unit} over its limit {limit[j]:.4f} {unit} ({key})"))


def _pi_multiple(n: int) -> str:
    return "0" if n == 0 else ("-" if n < 0 else "") + (f"{abs(n)}" if abs(n) > 1 else "") + "π"


def _check_margins(samples: TrajectorySamples, q: NDArray[np.float64], elbow: NDArray[np.float64],
                   wrist: NDArray[np.float64], margin: float) -> list[_Violation | None]:
    out: list[_Violation | None] = []
    for name, joint, values in (("elbow", 3, elbow), ("wrist", 5, wrist)):
        k = int(np.argmin(values))
        if values[k] >= margin:
            continue
        qj = q[k, joint - 1]
        out.append(_Violation(f"{name} singularity margin", (
            f"{name} singularity margin: q{joint} = {qj:.4f} rad {_where(samples, k)} is {values[k]:.4f} rad "
            f"from its singularity at {_pi_multiple(round(qj / math.pi))}, {margin - values[k]:.4f} rad inside "
            f"the margin {margin:.4f} rad (singularity_margin)")))
    return out


def preflight(trajectory: Trajectory | TrajectorySamples, limits: RobotLimits, rate_hz: float,
              q_start: ArrayLike | None = None, model: UR10eModel | None = None) -> PreflightReport:
    """Check a whole path at the control rate before anything moves (see the module docstring for the checks).

    Args:
        trajectory: a trajectory (sampled here with :func:`~trajectories.sweeps.control_times`) or samples already
            on the control grid.
        limits: the robot limits (``configs/robot.yaml``).
        rate_hz: control rate (Hz) at which the path will be streamed.
        q_start: joints (rad) the robot is at when the path starts; default ``limits.home_q``.
        model: a kinematic model to reuse (one is built otherwise).

    Returns:
        The joint path and margins. Raises :class:`PreflightError` on the first limit broken.
    """
    samples = trajectory.sample_at_rate(rate_hz) if isinstance(trajectory, Trajectory) else trajectory
    model = model or UR10eModel()
    q0 = np.asarray(limits.home_q if q_start is None else q_start, dtype=float)
    if len(samples) < 2:
        raise PreflightError("preflight refused the path: it has fewer than 2 samples at the control rate")

    # 1. finite values.
    for name in ("time", "pose", "twist", "accel"):
        values = np.asarray(getattr(samples, name)).reshape(len(samples), -1)
        bad = np.flatnonzero(~np.all(np.isfinite(values), axis=1))
        if bad.size:
            k = int(bad[0])
            raise PreflightError(f"preflight refused the path: finite values: {name} is not finite at sample {k} "
                                 f"(t = {samples.time[k]} s): the trajectory is broken; nothing moved")

    # 2–4. Cartesian checks: cheap, and they name the problem in the user's terms before IK gets a say.
    violations = [v for v in (
        _start_check(samples, q0, model),
        _check_box(samples, limits),
        _check_norm(samples, samples.twist[:, :3], limits.max_tcp_speed, "TCP speed", "max_tcp_speed", "m/s"),
        _check_norm(samples, samples.accel[:, :3], limits.max_tcp_acceleration, "TCP acceleration",
                    "max_tcp_acceleration", "m/s²"),
        _check_norm(samples, samples.twist[:, 3:], limits.max_tcp_angular_speed, "TCP angular speed",
                    "max_tcp_angular_speed", "rad/s"),
        _check_norm(samples, samples.accel[:, 3:], limits.max_tcp_angular_acceleration, "TCP angular acceleration",
                    "max_tcp_angular_acceleration", "rad/s²"),
    ) if v is not None]
    _refuse(violations)

    # 5. joints along the path; on an IK failure the solved part is still checked, because running into a
    # singularity or a joint limit is usually why IK fails and is the more useful thing to tell.
    if samples.joints is not None:
        q, failed = np.asarray(samples.joints, dtype=float), None
    else:
        q, failed = solve_joint_path(samples, q0, model)
    n = len(q)
    dt = np.diff(samples.time[:n])
    qd = np.zeros_like(q)
    qd[1:] = np.diff(q, axis=0) / np.maximum(dt, 1e-12)[:, None]
    # q̈ between consecutive speed intervals (central in time): what the servo has to deliver.
    qdd = np.zeros_like(q)
    if n > 2:
        mid = 0.5 * (dt[1:] + dt[:-1])
        qdd[1:-1] = np.diff(qd[1:], axis=0) / np.maximum(mid, 1e-12)[:, None]
    elbow = np.array([model.elbow_margin(qk) for qk in q])
    wrist = np.array([model.wrist_margin(qk) for qk in q])
    if n:
        violations += [v for v in (_check_joint_positions(samples, q, limits),
                                   *_check_margins(samples, q, elbow, wrist, limits.singularity_margin),
                                   _check_joint_rates(samples, qd, limits.joint_speed_max, "speed", "rad/s",
                                                      "joint_speed_max"),
                                   _check_joint_rates(samples, qdd, limits.joint_acceleration_max, "acceleration",
                                                      "rad/s²", "joint_acceleration_max")) if v is not None]
    if failed is not None:
        seed = q[-1] if n else q0
        violations.append(_Violation("IK reachability", (
            f"IK reachability: no joint solution {_where(samples, failed)} near the previous joints "
            f"{format_pose(seed)} rad (sample {failed} of {len(samples)}): the pose is out of reach or at a "
            "singularity")))
    _refuse(violations)

    peaks = {
        "max_tcp_speed_m_s": float(np.max(np.linalg.norm(samples.twist[:, :3], axis=1))),
        "max_tcp_acceleration_m_s2": float(np.max(np.linalg.norm(samples.accel[:, :3], axis=1))),
        "max_tcp_angular_speed_rad_s": float(np.max(np.linalg.norm(samples.twist[:, 3:], axis=1))),
        "max_tcp_angular_acceleration_rad_s2": float(np.max(np.linalg.norm(samples.accel[:, 3:], axis=1))),
        "max_joint_acceleration_rad_s2": float(np.max(np.abs(qdd))) if n else 0.0,
    }
    return PreflightReport(float(rate_hz), samples.time, samples.pose, q, qd, elbow, wrist, peaks)


JOINT_MOVE_STEP_RAD = 0.01
"""Sampling of a joint move's path for :func:`check_joint_move` (largest joint step between samples, rad)."""
JOINT_MOVE_BOX_TOLERANCE_M = 0.02
"""How far a joint move's path may graze outside the workspace box once inside it (m): a run stopped at the box's
edge leaves the arm there, and the way back to the start pose may touch the edge again."""


@dataclass
class JointMoveReport:
    """A checked joint move: its largest joint displacement and where the flange goes."""

    max_joint_displacement_rad: float
    lowest_flange_z_m: float
    starts_outside_box: bool  # the robot was parked outside the box: the path may only enter it, never leave it


def check_joint_move(q_from: ArrayLike, q_to: ArrayLike, limits: RobotLimits,
                     model: UR10eModel | None = None) -> JointMoveReport:
    """Check the path of a ``moveJ`` from the current joints to ``q_to`` before it is sent.

    moveJ interpolates linearly in joint space, so its path is ``q(s) = q_from + s (q_to − q_from)``, ``s ∈ [0, 1]``,
    sampled every :data:`JOINT_MOVE_STEP_RAD` of the largest joint. Refused: non-finite or out-of-limit joints at
    either end (the path between two in-limit configurations stays in limits), and a path whose flange leaves the
    workspace box once inside it (a robot parked outside the box may move into it: that part of the path is the
    operator's starting choice, reported, not refused), by more than :data:`JOINT_MOVE_BOX_TOLERANCE_M`.

    Raises :class:`PreflightError` naming the point of the path (``s``, joints, flange position) and the excess.
    """
    q0 = np.asarray(q_from, dtype=float).reshape(-1)
    q1 = np.asarray(q_to, dtype=float).reshape(-1)
    for name, q in (("current joints", q0), ("target joints", q1)):
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise PreflightError(f"joint move: the {name} are not 6 finite angles: {q.tolist()}")
        lo = q < limits.joint_position_min
        hi = q > limits.joint_position_max
        if np.any(lo | hi):
            j = int(np.flatnonzero(lo | hi)[0])
            bound = limits.joint_position_min[j] if lo[j] else limits.joint_position_max[j]
            raise PreflightError(f"joint move: the {name} have q{j + 1} = {q[j]:.4f} rad, beyond its limit "
                                 f"{bound:.4f} rad by {abs(q[j] - bound):.4f} rad: not sent")
    kin = model or UR10eModel()
    dq = q1 - q0
    n = max(2, int(math.ceil(float(np.max(np.abs(dq))) / JOINT_MOVE_STEP_RAD)) + 1)
    s = np.linspace(0.0, 1.0, n)
    flange = np.array([kin.fk_pose(q0 + si * dq)[:3] for si in s])
    inside = np.all((flange >= limits.workspace_min) & (flange <= limits.workspace_max), axis=1)
    tol = JOINT_MOVE_BOX_TOLERANCE_M
    near = np.all((flange >= limits.workspace_min - tol) & (flange <= limits.workspace_max + tol), axis=1)
    if inside.any():
        first_in = int(np.argmax(inside))
        out_after = np.flatnonzero(~near[first_in:])
        if out_after.size:
            k = first_in + int(out_after[0])
            p = flange[k]
            below, above = limits.workspace_min - p, p - limits.workspace_max
            excess = np.maximum(below, above)
            j = int(np.argmax(excess))
            side = "below the minimum" if below[j] > 0 else "above the maximum"
            bound = limits.workspace_min[j] if below[j] > 0 else limits.workspace_max[j]
            raise PreflightError(
                f"joint move to {np.round(q1, 4).tolist()} rad: at s = {s[k]:.2f} of the path (joints "
                f"{np.round(q0 + s[k] * dq, 3).tolist()} rad) the flange {_AXIS[j]} = {p[j]:.4f} m is "
                f"{excess[j] * 1e3:.1f} mm {side} {bound:.4f} m of the workspace box (tolerance "
                f"{tol * 1e3:.0f} mm): not sent; jog the arm closer to the start pose first")
    return JointMoveReport(float(np.max(np.abs(dq))), float(flange[:, 2].min()), not bool(inside[0]))


def check_pose(pose: ArrayLike, limits: RobotLimits) -> None:
    """Cheap check of one commanded pose: 6 finite numbers, flange origin inside the workspace box.

    Raises :class:`PreflightError` naming the limit and the excess; returns ``None`` when the pose may be sent.
    """
    p = np.asarray(pose, dtype=float).reshape(-1)
    if p.shape != (6,):
        raise PreflightError(f"commanded pose must have 6 components [x, y, z, rx, ry, rz], got {p.shape[0]}")
    if not np.all(np.isfinite(p)):
        raise PreflightError(f"commanded pose {format_pose(p)} has non-finite values: not sent")
    below = limits.workspace_min - p[:3]
    above = p[:3] - limits.workspace_max
    if np.any(below > 0.0) or np.any(above > 0.0):
        excess = np.maximum(below, above)
        j = int(np.argmax(excess))
        side, bound = ("below the minimum", limits.workspace_min[j]) if below[j] > 0 else \
            ("above the maximum", limits.workspace_max[j])
        raise PreflightError(f"workspace box: commanded pose {format_pose(p)} has flange {_AXIS[j]} = {p[j]:.4f} m, "
                             f"{excess[j] * 1e3:.1f} mm {side} {bound:.4f} m: not sent")
