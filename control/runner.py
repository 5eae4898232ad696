# Over 500 lines on purpose: the real-time loop and every stop it takes are one sequence (named steps: _Session).
"""``control run``'s real-time loop: the admittance controller (:mod:`control.law.controller`) around a robot, with its
safety stops and its log.

Sequence (:func:`run_session`), against the :class:`control.robot.interface.Robot` interface only:

1. ``set_payload(mass, CoM)`` of the config: the UR compensates the mock-up's gravity, as in the paper.
2. ``move_j`` to ``robot.yaml``'s ``home_q``, its joint-space path checked first (``check_joint_move``: refused with
   exit 2, before anything moves, if the flange would leave the workspace box on the way).
3. Static bias calibration at rest: ``bias_samples`` paced readings of ``actual_TCP_force`` averaged; refused when they
   vary (someone touching the mock-up, :class:`control.law.errors.BiasCalibrationError`).
4. ``set_watchdog``, then per period ``dt = 1/rate``::

       t0 = init_period(); state = state()
       checks (connection, protective / emergency stop, stale state, NaN or missing wrench, overruns)
       result = controller.step(actual_TCP_force, q, q̇, periods)   # periods: elapsed on the robot's clock
       check_pose(result.pose)        # finite, inside the workspace box
       servo_l(result.pose, 0, 0, dt, lookahead 0.05 s, gain 500)
       log row; wait_period(t0)      (servoL itself feeds the RTDE watchdog; see the loop)

Every stop goes through ``servo_stop(STOP_DECELERATION)`` and closes the log (flushed row by row anyway) with the
reason in its sidecar (``stop_reason``, ``stop_code``). Exit codes: 0 when the duration is reached,
:data:`~control.cli.common.EXIT_INTERRUPTED` on Ctrl-C / SIGTERM, :data:`~control.cli.common.EXIT_FAULT` on any fault:

* ``disconnected``: ``is_connected()`` false (ur_rtde getters would keep returning stale values);
* ``protective_stop`` / ``emergency_stop``;
* ``stale_state``: the state's timestamp did not advance for more than ``bad_cycles`` periods;
* ``nan_wrench`` / ``missing_wrench``: a non-finite wrench, or one repeated bit for bit (a live sensor's noise never
  repeats), for more than ``bad_cycles`` consecutive periods (:func:`default_bad_cycles`: 40 ms, at least 3);
  shorter runs go through the controller, whose spike rejection turns a NaN sample into "no contact";
* ``workspace``: the commanded pose left the workspace box or is not finite (``trajectories.preflight.check_pose``);
* ``servo_refused``: ``servo_l`` returned False (no IK solution near the current joints) and, within
  :data:`~control.robot.interface.REFUSAL_CAUSE_WAIT_PERIODS` periods, the state showed no stop that would explain it (one
  that does is reported as that stop);
* ``overruns``: more than ``overrun_budget`` late periods within the last second
  (:func:`default_overrun_budget`: a quarter of the second's periods), or one gap over ``max(0.1 s, 10 periods)``.

What is late. Paced by the wall clock (a real robot, ``control fake-ur``, ``--realtime``) a period is late when the
loop itself was: its own wall-clock period exceeded 1.5 periods, or its compute (state read to servoL sent) exceeded
one period. The robot's timestamp is not a lateness signal there: the robot streams on its own clock, so a loop at
the stream's rate reads it at a phase that drifts; near a packet boundary the reads alternate between no new sample
and two (0 and 2 periods) while the loop is perfectly on time. Unpaced (the simulator's own time), the robot's clock
is the only clock, and a period is late when the timestamp advanced by more than 1.5 periods.

Any late period below those limits is caught up: the controller steps once per period elapsed on the robot's clock
(the state's timestamp), the sample held over the periods nobody read (log column ``model_periods``), so the
emulated body neither loses impulse nor time. What the budget protects against is then a loop that cannot keep its
rate for long: each late period reaches the robot's servo after the previous target's interpolation (``time = dt``)
has ended, so the arm halts and jumps; a few such periods in a second are harmless, a quarter of them is not an
emulation of a free-floating body any more. A stall is caught sooner by the gap limit, a dead connection by
``is_connected()``, the stale-state check and the robot's watchdog.
"""

from __future__ import annotations

import collections
import gc
import math
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, TextIO

import numpy as np

from control import interrupts
from control.config import ControllerParams, MockupConfig, controller_to_dict, mockup_to_dict
from control.exit_codes import EXIT_BAD_INPUT, EXIT_FAULT, EXIT_INTERRUPTED
from control.online.identification import LOG_FIELDS as ONLINE_LOG_FIELDS
from control.online.identification import OnlineIdentification
from control.online.phantom_motion import PhantomMotion
from control.law.conditioner import BiasEstimate, calibrate_bias
from control.law.controller import AdmittanceController
from control.law.errors import BiasCalibrationError
from control.law.step import StepResult
from control.logs import GROUND_TRUTH_COLUMNS, UR_VECTOR_COLUMNS, LogWriter
from control.robot.interface import STALE_MIN_S, Robot, RobotError, RobotState, StaleData, state_after_refusal
from control.robot.priority import realtime_priority
from control.run_stats import RunStats, StatusLine
from trajectories.limits import PreflightError, RobotLimits
from trajectories.preflight import check_joint_move, check_pose

STOP_DECELERATION = 5.0
"""Joint deceleration of every stop (rad/s²)."""
WATCHDOG_MIN_FREQUENCY = 10.0
"""ur_rtde watchdog (Hz): the robot stops by itself when no servoL arrives for 1/10 s, the same 100 ms as the loop's
own gap limit (``max(0.1 s, 10 periods)``), so a hung client is stopped by the controller and a stall the loop itself
would ride out does not trip it (20 Hz tripped the controller on 59 ms stalls of a loaded machine)."""
OVERRUN_FACTOR = 1.5
"""A period longer than this many nominal periods is an overrun."""
OVERRUN_WINDOW_S = 1.0
"""The overrun budget counts overruns within this trailing window (s)."""
SETTLE_S = 0.5
"""Rest after the move home before the bias calibration starts (s)."""


OVERRUN_BUDGET_FRACTION = 0.25
"""Default overrun budget as a fraction of the periods in :data:`OVERRUN_WINDOW_S` (see the module docstring)."""


def default_overrun_budget(rate_hz: float) -> int:
    """Late periods tolerated within :data:`OVERRUN_WINDOW_S`: a quarter of them (31 at 125 Hz, 125 at 500 Hz)."""
    return int(math.floor(OVERRUN_BUDGET_FRACTION * rate_hz * OVERRUN_WINDOW_S))


def default_bad_cycles(rate_hz: float) -> int:
    """How many consecutive NaN / missing-wrench / stale-state periods are tolerated:
    :data:`~control.robot.interface.STALE_MIN_S` (40 ms), at least 3."""
    return max(3, int(math.ceil(STALE_MIN_S * rate_hz - 1e-9)))


# ------------------------------------------------------------------------------------------------ log layout

CONTROLLER_FIELDS: tuple[tuple[str, int], ...] = (
    ("wrench_unbiased", 6),
    ("spike_rejected", 1),
    ("wrench_deadband", 6),
    ("force_counter", 1),
    ("torque_counter", 1),
    ("wrench_confirmed", 6),
    ("wrench_filtered", 6),
    ("model_velocity", 3),
    ("model_angular_velocity", 3),
    ("model_pose", 6),
    ("brake_factor", 1),
    ("loop_period_s", 1),
    ("loop_compute_s", 1),
    ("overrun", 1),
    ("model_periods", 1),
)
"""``control run``'s own columns after the ur_rtde ones (README 'Log columns')."""


def log_fields(ground_truth: bool) -> list[tuple[str, int]]:
    """The log's fields: ``timestamp``, the ur_rtde vectors, ``true_external_wrench`` (simulator), the pipeline."""
    fields: list[tuple[str, int]] = [("timestamp", 1)]
    fields += list(UR_VECTOR_COLUMNS.items())
    if ground_truth:
        fields += list(GROUND_TRUTH_COLUMNS.items())
    fields += list(CONTROLLER_FIELDS)
    return fields


# ------------------------------------------------------------------------------------------------- options


@dataclass
class RunOptions:
    """What ``control run`` was asked to do. Units: Hz, s, rad/s²."""

    config: MockupConfig
    limits: RobotLimits
    rate_hz: float = 125.0
    duration_s: float | None = 20.0  # None: until stopped
    log_path: Path | None = None  # None: no log (tests, benchmarks)
    command: str = "control run"
    status: bool = True  # live status line on stderr
    status_stream: TextIO | None = None  # default sys.stderr
    overrun_budget: int | None = None  # overruns tolerated within OVERRUN_WINDOW_S; default_overrun_budget(rate)
    bad_cycles: int | None = None  # default_bad_cycles(rate)
    stop_deceleration: float = STOP_DECELERATION
    limits_path: str | None = None
    scenario_path: str | None = None
    extra_meta: dict[str, Any] = field(default_factory=dict)
    # Called once per logged period with ``(timestamp, state, step result, loop_period_s, compute_s, overrun,
    # periods)``; must not block (``control run --view``: :meth:`control.view.feed.SampleRing.put`).
    monitor: Callable[[tuple[Any, ...]], None] | None = None


@dataclass
class RunResult:
    """How a run ended."""

    code: str  # duration | interrupted | terminated | disconnected | protective_stop | … | bias_refused | error
    reason: str  # one human sentence
    exit_code: int
    steps: int
    log_path: Path | None
    summary: dict[str, Any] = field(default_factory=dict)
    bias: BiasEstimate | None = None

    @property
    def ok(self) -> bool:
        return self.exit_code == 0


class StopRequest:
    """A thread- and signal-safe stop flag: the loop finishes its period, then stops with this reason."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.code = ""
        self.reason = ""
        self.polled = False  # set once the loop polls the flag every period; before that a signal interrupts

    def request(self, code: str, reason: str) -> None:
        if not self._event.is_set():
            self.code, self.reason = code, reason
            self._event.set()

    def is_set(self) -> bool:
        return self._event.is_set()


class _Stop(Exception):
    """Internal: leave the loop with a code, a reason and an exit code."""

    def __init__(self, code: str, reason: str, exit_code: int = EXIT_FAULT) -> None:
        super().__init__(reason)
        self.code, self.reason, self.exit_code = code, reason, exit_code


def _robot_stop(robot: Robot, st: RobotState | None) -> _Stop | None:
    """The stop the robot's connection or state calls for, or ``None``."""
    if not robot.is_connected() or (st is not None and not st.connected):
        return _Stop("disconnected", "connection to the robot lost (is_connected() false): readings would be stale")
    if st is not None and st.emergency_stopped:
        return _Stop("emergency_stop", "emergency stop on the robot")
    if st is not None and st.protective_stopped:
        return _Stop("protective_stop", "protective stop on the robot")
    return None


def _robot_check(robot: Robot, st: RobotState | None) -> None:
    """Raise :class:`_Stop` when the robot is disconnected or stopped."""
    stop = _robot_stop(robot, st)
    if stop is not None:
        raise stop


def _refusal_cause(robot: Robot) -> None:
    """Raise the robot's own stop as the reason for a refused servoL when its state shows one within a few periods
    (:func:`control.robot.interface.state_after_refusal`); return when it does not (the target itself was refused)."""
    _robot_check(robot, state_after_refusal(robot, lambda s: _robot_stop(robot, s) is not None))


# ------------------------------------------------------------------------------------------------- preparation


def check_start_pose(limits: RobotLimits, where: str = "robot limits") -> None:
    """Refuse (:class:`PreflightError`) a ``home_q`` whose flange pose is outside the workspace box: the loop's
    first command is that pose, so the run would move home, calibrate, and then stop on its first period."""
    from trajectories.ur10e import UR10eModel

    try:
        check_pose(UR10eModel().fk_pose(limits.home_q), limits)
    except PreflightError as exc:
        raise PreflightError(f"{where}: the start pose (home_q) is outside the workspace box, so control run "
                             f"could not command it: {exc}") from None


def prepare(robot: Robot, opts: RunOptions, stop: StopRequest | None = None
            ) -> tuple[BiasEstimate, RobotState, float]:
    """Steps 1–3 of the module docstring. Returns the bias, the last state at rest and its wall-clock time.

    Raises :class:`_Stop` (connection, stop, interruption, bias refused) or :class:`RobotError`.
    """
    params = opts.config.controller.for_rate(opts.rate_hz)
    payload = opts.config.payload
    _robot_check(robot, None)
    try:  # the start pose and the moveJ's path from wherever the arm is, before anything moves
        check_start_pose(opts.limits)
        check_joint_move(robot.state().q, opts.limits.home_q, opts.limits)
    except PreflightError as exc:
        raise _Stop("preflight", str(exc), EXIT_BAD_INPUT) from None
    if not robot.set_payload(payload.mass, [float(x) for x in payload.com]):
        raise _Stop("setup", f"set_payload({payload.mass:g} kg, {payload.com.tolist()} m) refused by the robot")
    if not robot.move_j([float(x) for x in opts.limits.home_q]):
        _robot_check(robot, robot.state())
        raise _Stop("setup", f"move_j to home_q {np.round(opts.limits.home_q, 4).tolist()} rad failed")
    n_settle = int(round(SETTLE_S * opts.rate_hz))
    samples: list[list[float]] = []
    st = robot.state()
    wall = time.perf_counter()
    for k in range(n_settle + params.bias_samples):
        t0 = robot.init_period()
        st = robot.state()
        wall = time.perf_counter()
        _robot_check(robot, st)
        stale = robot.stale_data()
        if stale is not None:
            raise _Stop("stale_state", stale + " (during the bias calibration)")
        if stop is not None and stop.is_set():
            raise _Stop(stop.code, stop.reason + " (during the bias calibration)", EXIT_INTERRUPTED)
        if k >= n_settle:
            samples.append(st.tcp_force.tolist())
        robot.kick_watchdog()
        robot.wait_period(t0)
    try:
        bias = calibrate_bias(samples, params)
    except BiasCalibrationError as exc:
        raise _Stop("bias_refused", str(exc)) from None
    return bias, st, wall


# ---------------------------------------------------------------------------------------------------- loop


def _metadata(robot: Robot, opts: RunOptions, params: ControllerParams, bias: BiasEstimate,
              pose0: list[float]) -> dict[str, Any]:
    cfg = opts.config
    try:
        truth = robot.ground_truth()
    except Exception as exc:  # noqa: BLE001 - informational only
        truth = {"error": str(exc)}
    meta: dict[str, Any] = {
        "command": opts.command,
        "config_path": str(cfg.path) if cfg.path is not None else None,
        "config": mockup_to_dict(cfg),
        "rate_hz": float(opts.rate_hz),
        "controller_at_rate": controller_to_dict(params),
        "initial_pose": [float(x) for x in pose0],
        "controller_payload": {"mass": float(cfg.payload.mass), "cog": [float(x) for x in cfg.payload.com]},
        "bias": bias.as_dict(),
        "duration_s": opts.duration_s,
        "limits_path": opts.limits_path,
        "workspace": {"min": opts.limits.workspace_min.tolist(), "max": opts.limits.workspace_max.tolist()},
        "home_q": opts.limits.home_q.tolist(),
        "scenario_path": opts.scenario_path,
        "backend": robot.describe(),
        "ground_truth": truth,
        "servo": {"lookahead_s": params.servo_lookahead, "gain": params.servo_gain, "time_s": 1.0 / opts.rate_hz},
        "safety": {"overrun_budget_per_s": _overrun_budget(opts),
                   "bad_cycles": opts.bad_cycles or default_bad_cycles(opts.rate_hz),
                   "stop_deceleration_rad_s2": opts.stop_deceleration,
                   "watchdog_min_frequency_hz": WATCHDOG_MIN_FREQUENCY},
    }
    meta.update(opts.extra_meta)
    return meta


def _overrun_budget(opts: RunOptions) -> int:
    return opts.overrun_budget if opts.overrun_budget is not None else default_overrun_budget(opts.rate_hz)


def run_session(robot: Robot, opts: RunOptions, stop: StopRequest | None = None,
                on_step: Callable[[int, RobotState, StepResult], None] | None = None) -> RunResult:
    """Prepare (payload, home, bias) and run the loop on an open ``robot``; always ends in a controlled stop.

    Paced by the wall clock, the session runs at real-time priority when the OS grants it
    (:func:`control.robot.priority.realtime_priority`; recorded in the sidecar). ``on_step`` (tests) is called after each
    logged step. The robot is not disconnected here.
    """
    with realtime_priority(bool(getattr(robot, "realtime", True))) as priority:
        return _Session(robot, opts, stop or StopRequest(), on_step, priority).run()


class _Session:
    """One ``control run`` on an open robot, in named steps: :meth:`run` = :func:`prepare`, :meth:`_start` (the
    controller and the log), :meth:`_period` until a :class:`_Stop`, :meth:`_controlled_stop`. Each period is
    :meth:`_clock` (stale state, gaps, lateness), :meth:`_wrench` (NaN / missing runs), :meth:`_catch_up`,
    the controller's step, :meth:`_command` (workspace check and servoL), :meth:`_late`, :meth:`_log_row` and
    :meth:`_end_checks` (overrun budget, stop request, duration)."""

    def __init__(self, robot: Robot, opts: RunOptions, stop: StopRequest,
                 on_step: Callable[[int, RobotState, StepResult], None] | None, priority: int | None) -> None:
        self.robot, self.opts, self.stop, self.on_step, self.priority = robot, opts, stop, on_step, priority
        self.rate = float(opts.rate_hz)
        self.period = 1.0 / self.rate
        self.params = opts.config.controller.for_rate(self.rate)
        self.bad_limit = opts.bad_cycles or default_bad_cycles(self.rate)
        self.budget = _overrun_budget(opts)
        self.status = StatusLine(opts.status, opts.status_stream)
        self.stats = RunStats()
        self.log: LogWriter | None = None
        self.steps = 0
        self.t_first = math.nan
        self.t_last = math.nan
        self.servo_started = False
        self.bias: BiasEstimate | None = None
        self.paced = bool(getattr(robot, "realtime", True))
        self.max_gap = max(0.1, 10.0 * self.period)
        self.lookahead, self.gain = self.params.servo_lookahead, self.params.servo_gain
        self.nan_run = self.stale_run = self.missing_run = 0
        self.online: OnlineIdentification | None = None
        self.phantom: PhantomMotion | None = None
        self.overrun_times: collections.deque[float] = collections.deque()  # the loop's clock (wall paced, else robot)
        # The model keeps the robot's clock: after a late period the sample stands for every period that passed
        # (control.law.controller: the pipeline runs once per period), so a late cycle during a push loses no impulse.
        # Counted from the first sample, so jitter of ±1 period does not accumulate.
        self.model_periods = 0
        self.k = 0

    def run(self) -> RunResult:
        code, reason, exit_code = "error", "", EXIT_FAULT
        pending: BaseException | None = None
        summary: dict[str, Any] = {}
        stop = self.stop
        try:
            self.bias, st_rest, self.wall_prev = prepare(self.robot, self.opts, stop)
            self._start(st_rest)
            while True:
                self._period()
        except _Stop as s:
            code, reason, exit_code = s.code, s.reason, s.exit_code
        except KeyboardInterrupt as exc:
            code, reason = (exc.code, exc.reason) if isinstance(exc, interrupts.Interrupted) else \
                ("interrupted", "interrupted (Ctrl-C)")
            if stop.is_set():
                code, reason = stop.code, stop.reason + "; a second Ctrl-C left the loop at once"
            exit_code = EXIT_INTERRUPTED
        except StaleData as exc:
            code, reason, exit_code = "stale_state", str(exc), EXIT_FAULT
        except RobotError as exc:
            code, reason, exit_code = "robot_error", f"robot error: {exc}", EXIT_FAULT
        except BaseException as exc:  # a bug: stop the robot and keep the log, then let it surface
            code, reason, exit_code = "error", f"{type(exc).__name__}: {exc}", EXIT_FAULT
            pending = exc
        finally:
            # The controlled stop: signals are only counted from here on, so nothing can skip servo_stop or the
            # sidecar's stop reason (a Ctrl-C while stopping would otherwise skip both).
            with interrupts.shield():
                reason, summary = self._controlled_stop(code, reason, exit_code)
        if pending is not None:
            raise pending
        log_path = self.opts.log_path if self.log is not None else None
        return RunResult(code, reason, exit_code, self.steps, log_path, summary, self.bias)

    # ---- before the loop
    def _start(self, st_rest: RobotState) -> None:
        """The controller at the pose of rest, the log (if asked for), the collector frozen, the watchdog armed."""
        opts, robot = self.opts, self.robot
        # From here a signal only sets the flag, which the first period acts on: it cannot land between a log
        # that exists and the code that closes it.
        self.stop.polled = True
        assert self.bias is not None
        pose0 = [float(x) for x in st_rest.tcp_pose]
        self.ctrl = AdmittanceController(opts.config.payload, self.params, pose0, self.bias)
        # Only with the key on; off, nothing below exists and the loop is the paper's bit for bit.
        self.online = (OnlineIdentification(opts.config.payload, self.rate, st_rest.tcp_pose, st_rest.ft_raw_wrench,
                                            in_process=self.paced,
                                            residual_drag=self.params.push_phase.residual_drag)
                       if self.params.online_identification else None)
        # The law's recent velocity increments, to take back what a new payload's weight did before it was identified.
        self.phantom = PhantomMotion(self.rate, self.params.force_deadband, self.params.torque_deadband) \
            if self.online is not None else None
        if opts.log_path is not None:
            meta = _metadata(robot, opts, self.params, self.bias, pose0)
            meta["safety"]["loop_realtime_priority"] = self.priority
            fields = log_fields(st_rest.true_external_wrench is not None)
            if self.online is not None:
                fields += list(ONLINE_LOG_FIELDS)
            self.log = LogWriter(opts.log_path, fields, meta)
        self.with_truth = self.log is not None and st_rest.true_external_wrench is not None
        self.ts_prev = float(st_rest.timestamp)
        self.prev_wrench: list[float] | None = st_rest.tcp_force.tolist()
        self.last_pose = pose0
        # Everything allocated so far (numpy, pinocchio, configs) out of the collector's sight: a full collection
        # mid-loop then scans only what the loop allocates.
        gc.collect()
        gc.freeze()
        # Armed only now: the collection above can take longer than the watchdog's 1/10 s.
        robot.set_watchdog(WATCHDOG_MIN_FREQUENCY)

    # ---- one period
    def _period(self) -> None:
        robot, period = self.robot, self.period
        t0 = robot.init_period()
        wall = time.perf_counter()
        st = robot.state()
        _robot_check(robot, st)
        clock = self._clock(st, wall)
        if clock is None:  # the state did not advance: the last target was held
            robot.wait_period(t0)
            return
        ts, loop_period, overrun = clock
        wrench = self._wrench(st)
        periods = self._catch_up(ts)
        online = self.online
        if online is not None:
            model = self.ctrl.model
            v_before, w_before = model.velocity, model.angular_velocity
        r = self.ctrl.step(wrench, st.q.tolist(), st.qd.tolist(), periods)
        fault = self._command(r.pose)
        if online is not None:
            assert self.phantom is not None
            # The force counter: a torque alone flickers at its deadband in a coast (the drag's moment about the CoM).
            contact = r.force_counter > 0 or r.spike_rejected
            # The estimator sees the reading the controller saw: with the sensor correction applied, without it.
            raw = st.ft_raw_wrench if self.ctrl.last_correction is None else \
                st.ft_raw_wrench - np.asarray(self.ctrl.last_correction)
            online.feed(ts, st.tcp_pose, st.tcp_speed, raw, contact)
            self.phantom.record(ts, v_before, w_before, r.velocity, r.angular_velocity, r.filtered)
            taken = online.take(ts - self.t_first)
            if taken is not None:  # between two steps: the next pose continues from this one
                new, onset, first_body = taken
                carried: tuple[Any, Any] = (None, None)
                if onset is not None:
                    (dvx, dvy, dvz), (dwx, dwy, dwz) = self.phantom.take_back(onset)
                    (vx, vy, vz), (wx, wy, wz) = r.velocity, r.angular_velocity
                    carried = ((vx - dvx, vy - dvy, vz - dvz), (wx - dwx, wy - dwy, wz - dwz))
                self.ctrl.change_payload(new, *carried, first_body=first_body)
        compute = time.perf_counter() - wall
        if self.paced and compute > period:  # unpaced (simulated time), the wall clock says nothing about real time
            overrun = True
        self._late(overrun, wall if self.paced else ts)
        if self.log is not None:
            self.log.write_named(self._log_row(ts, st, r, loop_period, compute, overrun, periods))
        self.steps += 1
        self.t_last = ts
        self.stats.add(r, compute, overrun, periods)
        monitor = self.opts.monitor
        if monitor is not None:
            monitor((ts, st, r, loop_period, compute, overrun, periods))
        if self.on_step is not None:
            self.on_step(self.k, st, r)
        if fault is not None:
            raise fault
        self._end_checks(ts, r)
        self.k += 1
        robot.wait_period(t0)

    def _clock(self, st: RobotState, wall: float) -> tuple[float, float, bool] | None:
        """``(timestamp, loop period, late)`` of this period, or ``None`` (last target held) when the state did not
        advance; :class:`_Stop` on a stall or a frozen state."""
        k, period, max_gap = self.k, self.period, self.max_gap
        ts = float(st.timestamp)
        dts = ts - self.ts_prev
        wall_dt = wall - self.wall_prev
        if self.paced and k > 0 and wall_dt > max_gap:
            raise _Stop("overruns", f"a control period took {wall_dt * 1e3:.1f} ms "
                                    f"(limit {max_gap * 1e3:.0f} ms): the loop lost real time")
        if not dts > 0.0:  # the state did not advance: hold the last target, do not log a duplicate time
            self.stale_run += 1
            if self.stale_run > self.bad_limit:
                raise _Stop("stale_state", f"the robot state did not update for {self.stale_run} periods "
                                           "(timestamp frozen): connection lost?")
            self.robot.servo_l(self.last_pose, 0.0, 0.0, period, self.lookahead, self.gain)  # also feeds the watchdog
            self.wall_prev = wall  # this period was the loop's own, on time: the next one is measured from here
            return None
        self.stale_run = 0
        loop_period = wall_dt if self.paced else dts
        # Paced, lateness is the loop's own wall-clock period (the robot's timestamps alias against the
        # stream's phase; see the module docstring); unpaced, the robot's clock is the only one.
        overrun = k > 0 and loop_period > OVERRUN_FACTOR * period
        if k > 0 and dts > max_gap:
            raise _Stop("overruns", f"the robot's clock advanced {dts * 1e3:.1f} ms in one control period "
                                    f"(limit {max_gap * 1e3:.0f} ms): the loop lost real time")
        self.ts_prev, self.wall_prev = ts, wall
        return ts, loop_period, overrun

    def _wrench(self, st: RobotState) -> list[float]:
        """This period's wrench (NaN × 6 when it has the wrong length); :class:`_Stop` after too long a run of NaN
        or of bit-for-bit repeated wrenches."""
        bad_limit = self.bad_limit
        wrench = st.tcp_force.tolist()
        if not all(math.isfinite(x) for x in wrench) or len(wrench) != 6:
            self.nan_run += 1
            if self.nan_run > bad_limit:
                raise _Stop("nan_wrench", f"the wrench was NaN or missing for {self.nan_run} consecutive periods "
                                          f"(limit {bad_limit})")
        else:
            self.nan_run = 0
        if wrench == self.prev_wrench:
            self.missing_run += 1
            if self.missing_run > bad_limit:
                raise _Stop("missing_wrench", f"the wrench did not change for {self.missing_run} consecutive "
                                              f"periods (limit {bad_limit}): the F/T sensor stopped delivering")
        else:
            self.missing_run = 0
        self.prev_wrench = wrench
        return wrench if len(wrench) == 6 else [math.nan] * 6

    def _catch_up(self, ts: float) -> int:
        """Periods this sample stands for on the robot's clock (≥ 1; more after late periods)."""
        if self.k == 0:
            self.t_first = ts
        periods = round((ts - self.t_first) / self.period) + 1 - self.model_periods
        periods = periods if periods > 1 else 1
        self.model_periods += periods
        return periods

    def _command(self, pose: list[float]) -> _Stop | None:
        """Check the controller's pose against the workspace and stream it; the fault (logged first) if either
        fails."""
        try:
            check_pose(pose, self.opts.limits)
        except PreflightError as exc:
            return _Stop("workspace", str(exc))
        if self.robot.servo_l(pose, 0.0, 0.0, self.period, self.lookahead, self.gain):
            self.servo_started = True
            self.last_pose = list(pose)
            return None
        _refusal_cause(self.robot)
        return _Stop("servo_refused", "servo_l refused the target pose "
                                      f"{[round(x, 4) for x in pose]} (no IK solution near the "
                                      "current joints: out of reach or at a singularity)")

    def _late(self, overrun: bool, now: float) -> None:
        """Count a late period in the trailing :data:`OVERRUN_WINDOW_S` on the loop's clock ``now`` (s)."""
        times = self.overrun_times
        if overrun:
            times.append(now)
        while times and times[0] <= now - OVERRUN_WINDOW_S + 1e-9:
            times.popleft()

    def _log_row(self, ts: float, st: RobotState, r: StepResult, loop_period: float, compute: float,
                 overrun: bool, periods: int) -> dict[str, Any]:
        row: dict[str, Any] = {
            "timestamp": ts, "actual_TCP_pose": st.tcp_pose, "actual_TCP_speed": st.tcp_speed,
            "actual_TCP_force": st.tcp_force, "ft_raw_wrench": st.ft_raw_wrench,
            "target_TCP_pose": st.target_tcp_pose, "actual_q": st.q, "actual_qd": st.qd,
            "wrench_unbiased": r.unbiased, "spike_rejected": float(r.spike_rejected),
            "wrench_deadband": r.deadband, "force_counter": r.force_counter,
            "torque_counter": r.torque_counter, "wrench_confirmed": r.confirmed, "wrench_filtered": r.filtered,
            "model_velocity": r.velocity, "model_angular_velocity": r.angular_velocity, "model_pose": r.pose,
            "brake_factor": r.brake_factor, "loop_period_s": loop_period, "loop_compute_s": compute,
            "overrun": float(overrun), "model_periods": float(periods)}
        if self.with_truth:
            row["true_external_wrench"] = st.true_external_wrench
        if self.online is not None:
            row.update(self.online.columns())
        return row

    def _end_checks(self, ts: float, r: StepResult) -> None:
        """The overrun budget, the live status line, a stop request, the duration."""
        if len(self.overrun_times) > self.budget:
            raise _Stop("overruns", f"{len(self.overrun_times)} loop overruns within {OVERRUN_WINDOW_S:g} s "
                                    f"(budget {self.budget}): the loop cannot keep {self.rate:g} Hz")
        # No kick_watchdog() here: servoL's write of input_int_register_0 is what the watchdog watches, and a
        # kick right behind it overwrites the command register within the same 2 ms controller cycle, so the
        # controller never sees the servoL (the robot stops following, then jumps).
        self.status.update(ts - self.t_first, r, self.stats.overruns,
                           self.online.status() if self.online is not None else None)
        stop = self.stop
        if stop.is_set():
            raise _Stop(stop.code, stop.reason, EXIT_INTERRUPTED)
        duration = self.opts.duration_s
        if duration is not None and ts - self.t_first + self.period >= duration - 1e-9:
            raise _Stop("duration", f"duration reached ({duration:g} s)", 0)

    # ---- after the loop
    def _controlled_stop(self, code: str, reason: str, exit_code: int) -> tuple[str, dict[str, Any]]:
        """servo_stop, the summary, the log's sidecar closed with the reason; returns ``(reason, summary)`` (the
        reason gains a note when servo_stop itself failed)."""
        robot = self.robot
        gc.unfreeze()
        self.status.end()
        try:
            stopped = robot.servo_stop(self.opts.stop_deceleration)
        except Exception as exc:  # noqa: BLE001 - the stop must not hide the reason
            stopped = False
            reason += f"; servo_stop failed: {exc}"
        else:
            if not stopped:
                reason += "; servo stop sent, not confirmed"
        online = getattr(self, "online", None)
        online_info = online.close() if online is not None else None  # after the robot's stop: it may wait
        duration = (self.t_last - self.t_first + self.period) if self.steps else 0.0
        summary = self.stats.as_dict(self.steps, duration)
        summary["servo_started"] = self.servo_started
        summary["servo_stop_acknowledged"] = bool(stopped)
        if interrupts.ignored_signals():
            summary["signals_ignored_while_stopping"] = interrupts.ignored_signals()
        if self.log is not None:
            try:
                end_truth = robot.ground_truth()
            except Exception as exc:  # noqa: BLE001 - informational only; the log must still be closed
                end_truth = {"error": str(exc)}
            extra: dict[str, Any] = {"ground_truth_end": end_truth} if end_truth is not None else {}
            extra.update(robot.session_notes())
            if online is not None:
                extra["payload_updates"] = [u.as_dict() for u in online.updates]
                extra["online_identification"] = online_info
            self.log.close(reason=reason, ok=exit_code == 0, interrupted=exit_code == EXIT_INTERRUPTED, stop_code=code,
                           exit_code=exit_code, summary=summary, **extra)
        return reason, summary


# ------------------------------------------------------------------------------------------------- signals


class _Signals:
    """SIGINT / SIGTERM set the stop flag (the loop ends its period and stops cleanly); a second Ctrl-C leaves at
    once (:func:`control.interrupts.interrupt`), but never from the stop itself; restored on exit."""

    def __init__(self, stop: StopRequest) -> None:
        self.stop = stop
        self.saved: dict[int, Any] = {}

    def __enter__(self) -> "_Signals":
        self.saved = interrupts.install(self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if interrupts.shielded():
            interrupts.note_ignored()
        elif not self.stop.polled or (self.stop.is_set() and signum == signal.SIGINT):
            # Before the loop (connect, move home, calibration: commands that wait for the controller) and on a
            # second Ctrl-C: leave now; the stop path still runs, shielded.
            interrupts.interrupt(signum)
        else:
            code, reason = interrupts.SIGNAL_REASONS[signum]
            self.stop.request(code, reason)

    def __exit__(self, *exc: Any) -> None:
        interrupts.restore(self.saved)


def run(opts: RunOptions, host: str | None = None, scenario: Any = None, realtime: bool = False,
        on_step: Callable[[int, RobotState, StepResult], None] | None = None) -> RunResult:
    """Open the backend (the simulator unless ``host``), run a session under signal handlers, disconnect."""
    from control.robot.registry import open_robot

    robot = open_robot(host, scenario=scenario, rate_hz=opts.rate_hz, realtime=realtime)
    stop = StopRequest()
    try:
        with _Signals(stop):
            return run_session(robot, opts, stop, on_step)
    finally:
        robot.disconnect()


def format_summary(result: RunResult) -> str:
    """The end-of-run summary, a few lines."""
    s = result.summary
    lines = [f"stopped: {result.reason} [{result.code}, exit {result.exit_code}]"]
    if s.get("steps"):
        lines.append(f"  {s['steps']} steps, {s['duration_s']:.2f} s; max model speed {s['max_model_speed_mm_s']:.1f} "
                     f"mm/s, max ω {s['max_model_angular_speed_rad_s']:.3f} rad/s; contacts {s['contacts']}; "
                     f"spikes rejected {s['spikes_rejected']}; min brake {s['min_brake_factor']:.2f}")
        lines.append(f"  loop compute median {s['compute_median_us']:.0f} µs, max {s['compute_max_us']:.0f} µs; "
                     f"overruns {s['overruns']} ({s.get('periods_caught_up', 0)} periods caught up)")
    if result.bias is not None:
        b = result.bias.bias
        lines.append(f"  bias F [{b[0]:.3f}, {b[1]:.3f}, {b[2]:.3f}] N, τ [{b[3]:.4f}, {b[4]:.4f}, {b[5]:.4f}] N·m")
    if result.log_path is not None:
        lines.append(f"  log: {result.log_path}")
    return "\n".join(lines)
