"""Execute the static-pose protocol on a robot backend and log it (``ident sweep --static``).

Sequence (the payload wizard's, with the paper's sensor handling): payload 0 on the controller; ``moveJ`` to the
start joints, settle, ``zeroFtSensor`` (so the bias is the one the dynamic sweeps zero at the same pose); then for
each planned pose (:func:`trajectories.static_poses.plan_static_poses`) a ``moveJ``, ``settle_s`` of rest and
``average_s`` of averaging. Every ``moveJ`` path was checked (:func:`trajectories.preflight.check_joint_move`)
before the log exists or anything moves.

Log rows: one per control cycle while the arm rests (during settling and averaging), the ur_rtde columns plus
``static_pose_index``: the pose being averaged (0 … N−1), −1 while settling; ground truth on the simulator. A
fault, Ctrl-C or SIGTERM stops the arm and keeps the rows logged so far, like every sweep (:mod:`ident.sweep`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control import interrupts
from control.logs import GROUND_TRUTH_COLUMNS, UR_VECTOR_COLUMNS, LogWriter
from control.robot.interface import Robot
from ident.sweep import (_STATE_OF_COLUMN, CONTROLLER_PAYLOAD, SETTLE_S, SweepOutcome, SweepStopped, _progress,
                         _state_fault, refused_move, stopped_recording, zero_at_start)
from trajectories.limits import RobotLimits
from trajectories.preflight import check_joint_move

POSE_COLUMN = "static_pose_index"
AVERAGE_S = 2.0
"""Averaging time per pose (s)."""
POSE_SETTLE_S = 1.5
"""Rest after each moveJ before averaging (s): the arm's and the mock-up's swing die out."""


def check_moves(q_now: NDArray[np.float64], poses_q: list[NDArray[np.float64]], limits: RobotLimits) -> None:
    """Every moveJ of the protocol, checked before anything moves (raises PreflightError)."""
    path = [np.asarray(q_now, dtype=float), np.asarray(limits.home_q, dtype=float), *poses_q]
    for a, b in zip(path[:-1], path[1:]):
        check_joint_move(a, b, limits)


def execute_static(robot: Robot, poses_q: list[NDArray[np.float64]], limits: RobotLimits, log_path: str | Path,
                   meta: dict[str, Any], rate_hz: float, *, settle_s: float = SETTLE_S,
                   pose_settle_s: float = POSE_SETTLE_S, average_s: float = AVERAGE_S,
                   progress: bool = True) -> SweepOutcome:
    """Run the static poses on ``robot`` (open, pacing at ``rate_hz``) and log them; see the module docstring."""
    check_moves(robot.state().q, poses_q, limits)
    has_truth = robot.state().true_external_wrench is not None
    fields = [("timestamp", 1)] + list(UR_VECTOR_COLUMNS.items()) + [(POSE_COLUMN, 1)]
    if has_truth:
        fields += list(GROUND_TRUTH_COLUMNS.items())
    full_meta = dict(meta, rate_hz=rate_hz, controller_payload=dict(CONTROLLER_PAYLOAD),
                     start_q=[float(x) for x in limits.home_q], settle_s=settle_s, pose_settle_s=pose_settle_s,
                     average_s=average_s, poses_q=[[float(x) for x in q] for q in poses_q],
                     backend=robot.describe(), log_rows="one per control cycle while the arm rests")
    truth = robot.ground_truth()
    if truth is not None:
        full_meta["ground_truth"] = truth
    last = [-np.inf]

    def rest(seconds: float, index: int, when: str) -> None:
        for _ in range(int(round(seconds * rate_hz))):
            t0 = robot.init_period()
            state = robot.state()
            fault = _state_fault(robot, state)
            if fault:
                raise SweepStopped(f"{fault} {when}")
            if state.timestamp > last[0]:
                last[0] = state.timestamp
                ur = [getattr(state, _STATE_OF_COLUMN[c]) for c in UR_VECTOR_COLUMNS]
                extra = []
                if has_truth:
                    extra = [state.true_external_wrench if state.true_external_wrench is not None else np.full(6, np.nan)]
                writer.write(state.timestamp, *ur, float(index), *extra)
            robot.wait_period(t0)

    with interrupts.handlers():
        with stopped_recording(robot, lambda: LogWriter(log_path, fields, full_meta)) as end:
            writer = end.writer
            zero_at_start(robot, limits, rate_hz, settle_s, writer)
            with _progress(len(poses_q), progress, "static poses") as bar:
                for k, q in enumerate(poses_q):
                    if not robot.move_j(q):
                        raise SweepStopped(refused_move(robot, f"move_j to static pose {k + 1} failed"))
                    rest(pose_settle_s, -1, f"while settling at static pose {k + 1}")
                    rest(average_s, k, f"while averaging static pose {k + 1}")
                    bar.update(1)
    return SweepOutcome(Path(log_path), end.writer.rows, end.status, end.reason, end.servo_stop_ok)
