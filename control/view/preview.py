"""What ``ident sweep --view`` and ``ident excite --dry-run --view`` show before anything moves: the whole path, the
preflight verdict, and how close the path comes to each limit. Pure: no I/O.

Closest approach per limit (SI; ``margin`` = how much is left, the same sign convention for all: ≥ 0 inside):

* workspace box: ``min_k min_i min(p_ki − lo_i, hi_i − p_ki)`` over samples ``k`` and axes ``i`` (m);
* TCP speed / acceleration / angular speed / angular acceleration: ``limit − peak`` of the preflight's peaks;
* joint speed: ``min_j (limit_j − max_k |q̇_kj|)`` (rad/s); joint position: ``min_kj min(q_kj − q_min, q_max − q_kj)``;
* elbow and wrist: ``min_k margin_k − singularity_margin`` (rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from control.view.replay import ReplayTrack
from trajectories.limits import RobotLimits
from trajectories.preflight import PreflightReport


@dataclass(frozen=True)
class Approach:
    """How close a path comes to one limit: the extreme value reached, the limit, what is left, and when."""

    limit: str
    unit: str
    reached: float
    bound: float
    margin: float
    at_s: float


def closest_approaches(report: PreflightReport, limits: RobotLimits) -> list[Approach]:
    """One :class:`Approach` per limit the preflight checks (module docstring)."""
    t, p, q, qd = report.time, report.pose[:, :3], report.q, report.qd
    out: list[Approach] = []
    gaps = np.minimum(p - limits.workspace_min, limits.workspace_max - p)
    k, i = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    out.append(Approach(f"workspace box ({'xyz'[i]})", "m", float(p[k, i]),
                        float(limits.workspace_min[i] if p[k, i] - limits.workspace_min[i] <= gaps[k, i] + 1e-15
                              else limits.workspace_max[i]), float(gaps[k, i]), float(t[k])))
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.maximum(np.diff(t), 1e-12)
    for key, name, unit, bound in (
            ("max_tcp_speed_m_s", "TCP speed", "m/s", limits.max_tcp_speed),
            ("max_tcp_acceleration_m_s2", "TCP acceleration", "m/s²", limits.max_tcp_acceleration),
            ("max_tcp_angular_speed_rad_s", "TCP angular speed", "rad/s", limits.max_tcp_angular_speed),
            ("max_tcp_angular_acceleration_rad_s2", "TCP angular acceleration", "rad/s²",
             limits.max_tcp_angular_acceleration)):
        peak = float(report.peaks.get(key, np.nan))
        at = float(t[int(np.argmax(speed)) + 1]) if key == "max_tcp_speed_m_s" and len(speed) else float("nan")
        out.append(Approach(name, unit, peak, float(bound), float(bound) - peak, at))
    left = limits.joint_speed_max[None, :] - np.abs(qd)
    k, j = np.unravel_index(int(np.argmin(left)), left.shape)
    out.append(Approach(f"joint {j + 1} speed", "rad/s", float(abs(qd[k, j])), float(limits.joint_speed_max[j]),
                        float(left[k, j]), float(t[k])))
    room = np.minimum(q - limits.joint_position_min[None, :], limits.joint_position_max[None, :] - q)
    k, j = np.unravel_index(int(np.argmin(room)), room.shape)
    out.append(Approach(f"joint {j + 1} position", "rad", float(q[k, j]),
                        float(limits.joint_position_min[j] if q[k, j] < 0 else limits.joint_position_max[j]),
                        float(room[k, j]), float(t[k])))
    for name, margin in (("elbow singularity (q3)", report.elbow_margin), ("wrist singularity (q5)",
                                                                            report.wrist_margin)):
        k = int(np.argmin(margin))
        out.append(Approach(name, "rad", float(margin[k]), float(limits.singularity_margin),
                            float(margin[k] - limits.singularity_margin), float(t[k])))
    return out


def approach_table(approaches: list[Approach]) -> str:
    """Markdown table of :func:`closest_approaches`."""
    rows = ["| limit | reached | limit | left | at |", "| --- | --- | --- | --- | --- |"]
    for a in approaches:
        at = "–" if not np.isfinite(a.at_s) else f"{a.at_s:.2f} s"
        rows.append(f"| {a.limit} | {a.reached:.4g} {a.unit} | {a.bound:.4g} | {a.margin:.4g} | {at} |")
    return "\n".join(rows)


def preview_track(report: PreflightReport) -> ReplayTrack:
    """The path as a :class:`ReplayTrack` (the arm on the preflight's joint path, speed from the poses)."""
    t, pose = report.time - report.time[0], report.pose
    speed = np.zeros(len(t))
    speed[1:] = np.linalg.norm(np.diff(pose[:, :3], axis=0), axis=1) / np.maximum(np.diff(t), 1e-12)
    return ReplayTrack(t, report.q, pose, pose, speed, None, None, None, None, "trajectory")
