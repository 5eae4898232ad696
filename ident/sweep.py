"""Execute a checked identification sweep on a robot backend and log it (Section 2.2).

Thin over :class:`control.robot.interface.Robot`; the order of operations is the paper's:

1. set the controller payload to zero (mass 0 kg, CoM 0), so ``actual_TCP_force`` keeps the mock-up's whole
   gravity and inertial reaction;
2. ``moveJ`` to the start joints, then hold still ``settle_s`` (≈ 1 s) so the arm and the sensor settle;
3. ``zeroFtSensor`` at rest;
4. stream the preflighted path with ``servoL`` at the control rate (lookahead and gain from Table 1), one log row
   per control cycle, then hold the final pose for ``tail_s`` while the servo lag dies out. The path is indexed by
   the robot's clock: a cycle that comes late sends the sample of its time (the ones in between are skipped, and
   ``skipped_samples`` in the sidecar counts them), so the command keeps the robot's time base;
5. ``servoStop`` and close the log, recording in the sidecar why the recording ended.

A fault (lost connection, protective or emergency stop, ``servoL`` refused, non-finite joint or pose state),
Ctrl-C or SIGTERM stops the servo, keeps every row logged so far, records the reason, and returns a
:class:`SweepOutcome` whose :attr:`~SweepOutcome.exit_code` is non-zero. A non-finite *wrench* sample is logged as
it is and counted (the fit drops such rows); it is not a reason to stop the arm.

Log rows: ``timestamp`` and the ur_rtde vectors (:data:`control.logs.UR_VECTOR_COLUMNS`) as read at the start of the
cycle, then this cycle's command: ``sweep_time`` (s), ``commanded_pose_0..5`` (m, rad), ``commanded_twist_0..5``
(m/s, rad/s, world), ``commanded_accel_0..5`` (m/s², rad/s², world, analytic), and ``true_external_wrench_0..5`` when
the backend has ground truth (simulator).
"""

from __future__ import annotations

import contextlib
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
from tqdm import tqdm

from control import interrupts
from control.config import ControllerParams
from control.exit_codes import EXIT_FAULT, EXIT_INTERRUPTED
from control.logs import GROUND_TRUTH_COLUMNS, UR_VECTOR_COLUMNS, LogWriter
from control.robot.interface import Robot, RobotError, RobotState, state_after_refusal
from control.robot.priority import realtime_priority
from ident.options import SETTLE_S
from trajectories.limits import PreflightError, RobotLimits
from trajectories.preflight import PreflightReport, check_joint_move, check_pose
from trajectories.sweeps import Trajectory

_TABLE1 = ControllerParams()
SERVO_LOOKAHEAD_S = _TABLE1.servo_lookahead
"""servoL lookahead time (s), Table 1."""
SERVO_GAIN = _TABLE1.servo_gain
"""servoL gain, Table 1."""
TAIL_S = 0.25
"""Final pose held (and logged) after the path, while the servo lag dies out (s)."""
CONTROLLER_PAYLOAD: dict[str, Any] = {"mass": 0.0, "cog": [0.0, 0.0, 0.0]}
"""Payload configured on the controller during identification (kg, m in {T}): none, as in the paper."""

COMMAND_COLUMNS: dict[str, int] = {"sweep_time": 1, "commanded_pose": 6, "commanded_twist": 6, "commanded_accel": 6}
"""The sweep's own columns: the command streamed in that cycle."""

_KINEMATIC_FIELDS = ("tcp_pose", "tcp_speed", "target_tcp_pose", "q", "qd")
_WRENCH_FIELDS = ("tcp_force", "ft_raw_wrench")


class SweepStopped(Exception):
    """The sweep stopped on a fault; the message is the reason."""


@dataclass
class SweepOutcome:
    """How a sweep ended.

    Attributes:
        log_path: the CSV (its sidecar is ``NAME.meta.yaml``).
        samples: rows logged.
        status: ``"completed"``, ``"fault"`` or ``"interrupted"``.
        reason: why it ended, for the user and the sidecar.
    """

    log_path: Path
    samples: int
    status: str
    reason: str
    servo_stop_ok: bool = True

    @property
    def stop_line(self) -> str:
        """What the stop did, for the command's last line: confirmed by the controller or not."""
        return "servo stopped" if self.servo_stop_ok else "servo stop sent, not confirmed"

    @property
    def ok(self) -> bool:
        return self.status == "completed"

    @property
    def exit_code(self) -> int:
        """0, :data:`~control.cli.common.EXIT_FAULT` or :data:`~control.cli.common.EXIT_INTERRUPTED`."""
        return {"completed": 0, "interrupted": EXIT_INTERRUPTED}.get(self.status, EXIT_FAULT)


def log_fields(ground_truth: bool) -> list[tuple[str, int]]:
    """Ordered ``(name, size)`` log fields: timestamp, ur_rtde vectors, the command, and ground truth if any."""
    fields = [("timestamp", 1)] + list(UR_VECTOR_COLUMNS.items()) + list(COMMAND_COLUMNS.items())
    if ground_truth:
        fields += list(GROUND_TRUTH_COLUMNS.items())
    return fields


# The RobotState attribute behind each ur_rtde column, in UR_VECTOR_COLUMNS order.
_STATE_OF_COLUMN = {
    "actual_TCP_pose": "tcp_pose",
    "actual_TCP_speed": "tcp_speed",
    "actual_TCP_force": "tcp_force",
    "ft_raw_wrench": "ft_raw_wrench",
    "target_TCP_pose": "target_tcp_pose",
    "actual_q": "q",
    "actual_qd": "qd",
}


def _state_fault(robot: Robot, state: RobotState) -> str | None:
    """Why the robot cannot go on, or ``None``."""
    if not state.connected or not robot.is_connected():
        return "connection to the robot lost"
    if state.emergency_stopped:
        return "emergency stop"
    if state.protective_stopped:
        return "protective stop"
    stale = robot.stale_data()
    if stale is not None:
        return stale
    # One sum per field: NaN or ±inf anywhere makes it non-finite (cheaper than an elementwise test per cycle).
    for name in _KINEMATIC_FIELDS:
        value = getattr(state, name)
        if len(value) != 6 or not math.isfinite(float(np.sum(value))):
            return f"non-finite robot state ({name} = {np.asarray(value).tolist()})"
    return None


def _check_ready(robot: Robot, when: str) -> RobotState:
    state = robot.state()
    fault = _state_fault(robot, state)
    if fault:
        raise SweepStopped(f"{fault} {when}")
    return state


def _hold(robot: Robot, seconds: float, rate_hz: float, when: str) -> None:
    """Let ``seconds`` pass in control periods, watching for faults (nothing commanded)."""
    for _ in range(int(round(seconds * rate_hz))):
        t0 = robot.init_period()
        _check_ready(robot, when)
        robot.wait_period(t0)


def _progress(n: int, progress: bool, label: str) -> tqdm:
    """Progress bar on stderr (a context manager: closed however the loop ends)."""
    return tqdm(total=n, desc=label, unit="cycle", file=sys.stderr, disable=not progress, leave=True,
                dynamic_ncols=True, mininterval=0.2)


def execute_sweep(robot: Robot, trajectory: Trajectory, report: PreflightReport, limits: RobotLimits,
                  log_path: str | Path, meta: dict[str, Any], *, settle_s: float = SETTLE_S,
                  tail_s: float = TAIL_S, progress: bool = True, label: str = "sweep") -> SweepOutcome:
    """Run one preflighted sweep on ``robot`` and log it (see the module docstring for the sequence).

    Args:
        robot: an open backend, pacing at ``report.rate_hz``.
        trajectory: the sweep; streamed at the times of ``report`` (the checked control grid).
        report: the passed preflight of ``trajectory`` at the control rate.
        limits: robot limits (start joints ``home_q``; each command is also checked with :func:`check_pose`).
        log_path: CSV to write (its directory is created).
        meta: sidecar content from the caller (command, sweep parameters, …); backend, ground truth, payload and
            preflight figures are added here.
        settle_s: rest before zeroing the sensor (s).  tail_s: final pose held after the path (s).
        progress: show a progress bar on stderr.  label: its text.

    Returns:
        How it ended; the log and its sidecar exist in every case.
    """
    asked = interrupts.stop_was_asked()
    if asked is not None:  # a signal came while the previous recording stopped: nothing more moves
        raise asked
    rate = report.rate_hz
    dt = 1.0 / rate
    commands = trajectory.sample(report.time)
    n_tail = int(round(tail_s * rate))
    # The moveJ to the start joints from wherever the arm is: checked before the log exists or anything moves.
    check_joint_move(robot.state().q, limits.home_q, limits)
    truth = robot.ground_truth()
    has_truth = robot.state().true_external_wrench is not None
    full_meta = _sweep_metadata(robot, report, limits, meta, settle_s, tail_s, truth)
    counters = {"nan_wrench_samples": 0, "stale_samples": 0, "skipped_samples": 0}
    rows = _SweepRows(commands, has_truth, counters)
    # Our handlers from before the log exists until it is closed: the stop path below relies on them (a first
    # signal raises Interrupted and holds off the next ones; interrupts.shield() holds them off during the stop).
    # Paced by the wall clock (a robot, --realtime), the stream runs at real-time priority when granted: at normal
    # priority a loaded machine wakes the loop late and the robot's servo holds, then jumps.
    with interrupts.handlers(), realtime_priority(bool(getattr(robot, "realtime", True))):
        with stopped_recording(robot, lambda: LogWriter(log_path, log_fields(has_truth), full_meta), counters) as end:
            rows.writer = end.writer
            zero_at_start(robot, limits, rate, settle_s, end.writer)
            total = len(commands) + n_tail
            with _progress(total, progress, label) as bar:
                _stream(robot, commands, total, limits, dt, bar, rows, counters)
    return SweepOutcome(Path(log_path), end.writer.rows, end.status, end.reason, end.servo_stop_ok)


def _sweep_metadata(robot: Robot, report: PreflightReport, limits: RobotLimits, meta: dict[str, Any],
                    settle_s: float, tail_s: float, truth: dict[str, Any] | None) -> dict[str, Any]:
    """The caller's sidecar content with the stream's settings, the backend, the preflight figures and (on the
    simulator) the ground truth."""
    full_meta = dict(meta)
    full_meta.update(
        rate_hz=report.rate_hz,
        servo={"lookahead_s": SERVO_LOOKAHEAD_S, "gain": SERVO_GAIN, "time_s": 1.0 / report.rate_hz},
        controller_payload=dict(CONTROLLER_PAYLOAD),
        start_q=[float(x) for x in limits.home_q],
        settle_s=settle_s,
        tail_s=tail_s,
        backend=robot.describe(),
        preflight=report.summary(),
        log_rows="one per control cycle: state read at the cycle start, then the command sent in that cycle",
    )
    if truth is not None:
        full_meta["ground_truth"] = truth
    return full_meta


class _SweepRows:
    """Writes one log row per control cycle: the state read, then the command sent (the path's sample ``k``, or
    the held final pose in the tail). A repeated controller timestamp is a stale read and is counted, not logged,
    so the log keeps strictly increasing time."""

    def __init__(self, commands: Any, has_truth: bool, counters: dict[str, int]) -> None:
        self.commands, self.has_truth, self.counters = commands, has_truth, counters
        self.writer: LogWriter | None = None
        self.last_time = -math.inf
        self.zeros6 = np.zeros(6)

    def __call__(self, state: RobotState, t_sweep: float, k: int | None) -> None:
        if not state.timestamp > self.last_time:
            self.counters["stale_samples"] += 1
            return
        self.last_time = state.timestamp
        for name in _WRENCH_FIELDS:
            if not math.isfinite(float(np.sum(getattr(state, name)))):
                self.counters["nan_wrench_samples"] += 1
                break
        ur = [getattr(state, _STATE_OF_COLUMN[c]) for c in UR_VECTOR_COLUMNS]
        c = self.commands
        if k is None:
            command = [t_sweep, c.pose[-1], self.zeros6, self.zeros6]
        else:
            command = [t_sweep, c.pose[k], c.twist[k], c.accel[k]]
        extra = [state.true_external_wrench] if self.has_truth else []
        if self.has_truth and state.true_external_wrench is None:
            extra = [np.full(6, np.nan)]
        assert self.writer is not None
        self.writer.write(state.timestamp, *ur, *command, *extra)


def _stream(robot: Robot, commands: Any, total: int, limits: RobotLimits, dt: float, bar: Any, rows: _SweepRows,
            counters: dict[str, int]) -> None:
    """Stream the path (then its held tail) one control cycle at a time, on the robot's clock; raises
    :class:`SweepStopped` on a fault, a refused command or a pose off limits."""
    i, start_time = -1, None
    while True:
        t0 = robot.init_period()
        state = robot.state()
        # The path runs on the robot's clock: a period the loop missed (a loaded machine over RTDE) skips the
        # samples it stood for instead of stretching the path, so the log's command and motion share one time base
        # (what a multisine's lines and the fits assume).
        if start_time is None or not math.isfinite(state.timestamp):
            step = 1
        else:
            step = max(1, int(round((state.timestamp - start_time) / dt)) - i)
        if start_time is None and math.isfinite(state.timestamp):
            start_time = state.timestamp
        i += step
        counters["skipped_samples"] += step - 1
        if i >= total:
            return
        bar.update(step)
        fault = _state_fault(robot, state)
        k = i if i < len(commands) else None
        t_sweep = float(commands.time[k]) if k is not None else float(commands.time[-1]) + (i - len(commands) + 1) * dt
        if fault and (fault.startswith("connection") or fault.startswith("the robot's data")):
            # After a lost connection or a stalled stream the readings are stale: not new samples.
            raise SweepStopped(f"{fault} at sweep time {t_sweep:.3f} s")
        pose = commands.pose[k] if k is not None else commands.pose[-1]
        try:
            check_pose(pose, limits)
        except PreflightError as exc:
            raise SweepStopped(f"command refused at sweep time {t_sweep:.3f} s: {exc}") from None
        rows(state, t_sweep, k)
        if fault:
            raise SweepStopped(f"{fault} at sweep time {t_sweep:.3f} s")
        if not robot.servo_l(pose, 0.0, 0.0, dt, SERVO_LOOKAHEAD_S, SERVO_GAIN):
            # Over RTDE the safety bits arrive a cycle or two after the refusals begin.
            cause = _state_fault(robot, state_after_refusal(robot, lambda s: _state_fault(robot, s) is not None))
            if cause:
                raise SweepStopped(f"{cause} at sweep time {t_sweep:.3f} s")
            raise SweepStopped(f"servo_l refused the target at sweep time {t_sweep:.3f} s "
                               f"(pose {np.round(pose, 4).tolist()})")
        robot.wait_period(t0)


@dataclass
class RecordingEnd:
    """How a recording ended (``completed``, ``fault``, ``interrupted``) and why, and its log."""

    writer: LogWriter
    status: str = "completed"
    reason: str = "completed"
    servo_stop_ok: bool = False


@contextlib.contextmanager
def stopped_recording(robot: Robot, open_log: Callable[[], LogWriter],
                      counters: dict[str, Any] | None = None) -> Iterator[RecordingEnd]:
    """The motion inside the block, recorded; however it ends, the robot stops and the log closes saying why.

    :class:`SweepStopped` or a :class:`RobotError` is a fault, Ctrl-C/SIGTERM an interruption (both end the block
    quietly, the reason in :attr:`RecordingEnd.reason`); anything else closes the log as an error and propagates.
    The stop runs under :func:`control.interrupts.shield`: a second Ctrl-C 1 ms after the first is only counted.
    ``counters`` (read at the close) go into the sidecar. Call it inside :func:`control.interrupts.handlers`."""
    counters = counters if counters is not None else {}
    # The log is opened last before the try, so no signal can land between a log that exists and the code that
    # closes it.
    end = RecordingEnd(open_log())
    try:
        try:
            yield end
        except RobotError as exc:
            raise SweepStopped(f"robot error: {exc}") from None
    except SweepStopped as exc:
        end.status, end.reason = "fault", str(exc)
    except KeyboardInterrupt as exc:
        end.status = "interrupted"
        end.reason = exc.reason if isinstance(exc, interrupts.Interrupted) else "interrupted by Ctrl-C (SIGINT)"
    except BaseException as exc:
        with interrupts.shield():
            _safe_stop(robot)
            end.writer.close(reason=f"{type(exc).__name__}: {exc}", ok=False, outcome="error", **counters,
                             **robot.session_notes())
        raise
    with interrupts.shield():
        end.servo_stop_ok = stop_ok = _safe_stop(robot)
        end_truth = robot.ground_truth()
        extra: dict[str, Any] = dict(counters, outcome=end.status, servo_stop_ok=stop_ok, **robot.session_notes())
        if interrupts.ignored_signals():
            extra["signals_ignored_while_stopping"] = interrupts.ignored_signals()
        if end_truth is not None:
            extra["ground_truth_end"] = end_truth
        end.writer.close(reason=end.reason, ok=end.status == "completed", interrupted=end.status == "interrupted",
                         **extra)


def zero_at_start(robot: Robot, limits: RobotLimits, rate_hz: float, settle_s: float, writer: LogWriter) -> None:
    """Steps 1–3 of every identification recording: payload 0, moveJ to ``home_q``, settle, ``zeroFtSensor``;
    the simulator's truth right after zeroing goes into the sidecar. Raises :class:`SweepStopped`."""
    _check_ready(robot, "before moving")
    if not robot.set_payload(CONTROLLER_PAYLOAD["mass"], CONTROLLER_PAYLOAD["cog"]):
        raise SweepStopped("the controller refused set_payload(0 kg)")
    if not robot.move_j(limits.home_q):
        raise SweepStopped(refused_move(robot, "move_j to the start joints (robot limits home_q) failed"))
    _hold(robot, settle_s, rate_hz, "while settling at the start pose")
    if not robot.zero_ft_sensor():
        raise SweepStopped("the controller refused zero_ft_sensor")
    zeroed_truth = robot.ground_truth()
    if zeroed_truth is not None:
        # The sensor's true bias during the recording is the one right after zeroing; written at close.
        writer.meta["ground_truth_at_zero"] = zeroed_truth


def refused_move(robot: Robot, what: str) -> str:
    """``what`` (a refused move), with the cause the state shows within a few periods (a protective stop, …)."""
    cause = _state_fault(robot, state_after_refusal(robot, lambda s: _state_fault(robot, s) is not None))
    return f"{what}: {cause}" if cause else what


def _safe_stop(robot: Robot) -> bool:
    """``servo_stop`` that never raises (the log must still be closed after it); it also ends a moveJ in progress."""
    try:
        return bool(robot.servo_stop())
    except Exception:  # noqa: BLE001 - a dead connection must not hide the reason the sweep stopped
        return False
