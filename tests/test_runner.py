"""``control run``'s loop on the simulator: every stop is controlled, logged and explained; replays are exact."""

from __future__ import annotations

import dataclasses
import os
import signal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from configs import SCENARIO_DIR
from control.law.controller import replay_controller, replay_model
from control.robot.sim.backend import SimRobot
from control.config import Fault, MockupConfig, Push, load_mockup, load_robot_limits, load_scenario
from control.exit_codes import EXIT_FAULT, EXIT_INTERRUPTED
from control.logs import read_log
from control.runner import RunOptions, StopRequest, default_overrun_budget, run, run_session

RATE = 125.0
BIAS_SAMPLES = 50  # 0.4 s instead of 4 s: the tests are about the loop, not the calibration length
LOOP_START_S = 0.5 + BIAS_SAMPLES / RATE  # settle + calibration, simulated time at which the loop starts

README_CONTROLLER_COLUMNS = (
    [f"wrench_unbiased_{i}" for i in range(6)] + ["spike_rejected"] + [f"wrench_deadband_{i}" for i in range(6)]
    + ["force_counter", "torque_counter"] + [f"wrench_confirmed_{i}" for i in range(6)]
    + [f"wrench_filtered_{i}" for i in range(6)] + [f"model_velocity_{i}" for i in range(3)]
    + [f"model_angular_velocity_{i}" for i in range(3)] + [f"model_pose_{i}" for i in range(6)]
    + ["brake_factor", "loop_period_s", "loop_compute_s", "overrun", "model_periods"]
)
UR_COLUMNS = [f"{n}_{i}" for n in ("actual_TCP_pose", "actual_TCP_speed", "actual_TCP_force", "ft_raw_wrench",
                                   "target_TCP_pose", "actual_q", "actual_qd") for i in range(6)]


class SpyRobot(SimRobot):
    """The simulator, recording every servo_l target and servo_stop; optionally refusing servo_l after N calls."""

    def __init__(self, *args, refuse_after: int | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.sent: list[np.ndarray] = []
        self.stops: list[float] = []
        self.refuse_after = refuse_after

    def servo_l(self, pose, speed, acceleration, time, lookahead, gain) -> bool:
        if self.refuse_after is not None and len(self.sent) >= self.refuse_after:
            return False
        self.sent.append(np.array(pose, dtype=float))
        return super().servo_l(pose, speed, acceleration, time, lookahead, gain)

    def servo_stop(self, deceleration: float = 10.0) -> bool:
        self.stops.append(deceleration)
        return super().servo_stop(deceleration)


def config() -> MockupConfig:
    cfg = load_mockup()
    return dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, bias_samples=BIAS_SAMPLES))


def scenario(name: str = "push_x", pushes=None, faults=(), **sensor):
    sc = load_scenario(SCENARIO_DIR / f"{name}.yaml")
    kw = {}
    if pushes is not None:
        kw["pushes"] = tuple(pushes)
    else:  # the file's push, moved to 0.5 s after the (shortened) calibration
        shift = LOOP_START_S + 0.5 - sc.pushes[0].start_s
        kw["pushes"] = tuple(dataclasses.replace(p, start_s=p.start_s + shift) for p in sc.pushes)
    if sensor:
        kw["sensor"] = dataclasses.replace(sc.sensor, **sensor)
    return dataclasses.replace(sc, faults=tuple(faults), **kw)


def options(tmp_path: Path, duration: float = 3.0, rate: float = RATE, limits=None, **kw) -> RunOptions:
    return RunOptions(config(), limits or load_robot_limits(), rate, duration, tmp_path / "run.csv", status=False,
                      **kw)


def session(tmp_path, sc, rate=RATE, duration=3.0, refuse_after=None, limits=None, **kw):
    robot = SpyRobot(sc, rate_hz=rate, refuse_after=refuse_after)
    result = run_session(robot, options(tmp_path, duration, rate, limits), **kw)
    return robot, result


def assert_controlled_stop(robot: SpyRobot, result, code: str, exit_code: int = EXIT_FAULT):
    assert (result.code, result.exit_code) == (code, exit_code), result.reason
    assert robot.stops, "every stop goes through servo_stop"
    log = read_log(result.log_path)
    assert log.dropped_rows == 0 and len(log) == result.steps > 0
    meta = log.meta
    assert meta["stop_code"] == code and meta["stop_reason"] == result.reason and meta["exit_code"] == exit_code
    assert meta["status"] == {0: "completed", EXIT_INTERRUPTED: "interrupted"}.get(exit_code, "stopped on fault")
    assert meta["samples"] == len(log)
    return log


# --------------------------------------------------------------------------------------------- normal run


def test_duration_run_logs_every_stage_with_the_contract_columns(tmp_path):
    robot, result = session(tmp_path, scenario(pushes=[]), duration=2.0)
    log = assert_controlled_stop(robot, result, "duration", 0)
    header = list(log.columns)
    assert header == ["timestamp"] + UR_COLUMNS + [f"true_external_wrench_{i}" for i in range(6)] \
        + README_CONTROLLER_COLUMNS
    assert len(log) == 250  # 2 s at 125 Hz
    np.testing.assert_allclose(np.diff(log.time), 1.0 / RATE, atol=1e-9)
    meta = log.meta
    for key in ("command", "config", "rate_hz", "initial_pose", "controller_payload", "bias", "backend",
                "ground_truth", "stop_reason"):
        assert key in meta, key
    assert meta["config"]["controller"]["bias_samples"] == BIAS_SAMPLES
    assert meta["controller_payload"] == {"mass": 7.148, "cog": [0.1228, -0.0145, -0.0142]}
    assert meta["backend"]["backend"] == "sim" and meta["rate_hz"] == RATE
    # The bias is the mean at rest: the sensor's static bias was removed by set_payload's re-zeroing, so what is
    # left is noise and drift: well within 4σ/√50 = 0.17 N of zero.
    assert np.all(np.abs(meta["bias"]["wrench"][:3]) < 0.17)
    # No push: nothing is confirmed, the model does not move, every command is the start pose.
    assert np.all(log.scalar("force_counter") < 8)
    np.testing.assert_allclose(log.vector("model_pose")[:, :3], np.tile(meta["initial_pose"][:3], (250, 1)),
                               atol=1e-15)
    assert len(robot.sent) == 250 and robot.stops == [5.0]


def test_replay_of_a_recorded_run_reproduces_its_commands_exactly(tmp_path):
    robot, result = session(tmp_path, scenario("push_x"), rate=500.0, duration=3.5)
    log = assert_controlled_stop(robot, result, "duration", 0)
    speed = np.linalg.norm(log.vector("model_velocity"), axis=1)
    assert speed.max() > 0.05  # the push moved it
    meta = log.meta
    mock = load_mockup()  # the sidecar's config is Table 1 with bias_samples changed: rebuild it from the sidecar
    params = dataclasses.replace(mock.controller, **{k: v for k, v in meta["config"]["controller"].items()
                                                     if k not in ("brake_joint_speed", "brake_zone")}
                                 ).at_rate(meta["rate_hz"])
    poses, vels, omegas = replay_model(mock.payload, params, meta["initial_pose"], log.vector("wrench_filtered"),
                                       log.scalar("brake_factor"))
    assert np.array_equal(poses, log.vector("model_pose"))  # Simulation A: RMS 0.0 mm
    assert np.array_equal(vels, log.vector("model_velocity"))
    assert np.array_equal(omegas, log.vector("model_angular_velocity"))
    sent = np.array(robot.sent)
    assert np.array_equal(sent, log.vector("model_pose"))  # what was logged is what was sent
    # The whole pipeline from the raw logged inputs, with the sidecar's bias.
    full = replay_controller(mock.payload, params, meta["initial_pose"], meta["bias"]["wrench"],
                             log.vector("actual_TCP_force"), log.vector("actual_q"), log.vector("actual_qd"))
    assert np.array_equal(np.array([s.filtered for s in full]), log.vector("wrench_filtered"))
    assert np.array_equal(np.array([s.force_counter for s in full]), log.scalar("force_counter"))
    assert np.array_equal(np.array([s.pose for s in full]), sent)


# ------------------------------------------------------------------------------------------------ faults


@pytest.mark.parametrize("kind, code", [("disconnect", "disconnected"), ("protective_stop", "protective_stop")])
def test_robot_faults_stop_the_loop(tmp_path, kind, code):
    fault = Fault(kind, start_s=LOOP_START_S + 1.0)
    robot, result = session(tmp_path, scenario(pushes=[], faults=[fault]))
    log = assert_controlled_stop(robot, result, code)
    assert log.time[-1] < fault.start_s + 2.0 / RATE  # within a period of the fault
    assert log.time[-1] > fault.start_s - 2.0 / RATE


def test_nan_wrench_beyond_a_few_cycles_stops(tmp_path):
    fault = Fault("nan_wrench", start_s=LOOP_START_S + 1.0, duration_s=0.5)
    robot, result = session(tmp_path, scenario(pushes=[], faults=[fault]))
    log = assert_controlled_stop(robot, result, "nan_wrench")
    nan_rows = ~np.isfinite(log.vector("actual_TCP_force")[:, 0])
    assert nan_rows.sum() == 5  # 40 ms at 125 Hz tolerated (5 periods, logged); the 6th stops before a step
    assert np.all(log.scalar("spike_rejected")[nan_rows] == 1.0)  # and rejected, never reaching the model
    assert np.all(np.isfinite(log.vector("model_pose")))


def test_a_short_nan_burst_is_ridden_through(tmp_path):
    fault = Fault("nan_wrench", start_s=LOOP_START_S + 1.0, duration_s=0.02)
    robot, result = session(tmp_path, scenario(pushes=[], faults=[fault]), duration=2.0)
    log = assert_controlled_stop(robot, result, "duration", 0)
    assert 2 <= np.sum(log.scalar("spike_rejected")) <= 3


def test_missing_wrench_stops(tmp_path):
    fault = Fault("missing_wrench", start_s=LOOP_START_S + 1.0, duration_s=0.5)
    robot, result = session(tmp_path, scenario(pushes=[], faults=[fault]))
    log = assert_controlled_stop(robot, result, "missing_wrench")
    assert log.time[-1] < fault.start_s + 0.06


def test_late_cycles_exhaust_the_overrun_budget(tmp_path):
    fault = Fault("late_cycles", start_s=LOOP_START_S + 1.0, duration_s=1.0, magnitude=0.006)  # 14 ms periods
    robot, result = session(tmp_path, scenario(pushes=[], faults=[fault]))
    log = assert_controlled_stop(robot, result, "overruns")
    overrun = log.scalar("overrun")
    budget = int(RATE / 4)  # a quarter of a second's periods: 31 at 125 Hz
    assert default_overrun_budget(RATE) == budget and default_overrun_budget(500.0) == 125
    assert overrun.sum() == budget + 1 and np.all(overrun[-budget - 1:] == 1.0)  # the first one over stops
    assert np.all(log.scalar("loop_period_s")[-budget - 1:] > 1.5 / RATE)


class _StallingRobot(SpyRobot):
    """The simulator paced by the wall clock (as a robot), whose servo_l takes ``stall_s`` of wall time on the
    calls listed in ``stall_at`` (``None``: every call): a loop starved of the CPU."""

    def __init__(self, *args, stall_s: float, stall_at: set[int] | None = None, **kwargs) -> None:
        super().__init__(*args, realtime=True, **kwargs)
        self.stall_s, self.stall_at = stall_s, stall_at

    def servo_l(self, pose, speed, acceleration, time, lookahead, gain) -> bool:
        if self.stall_at is None or len(self.sent) in self.stall_at:
            import time as _time

            _time.sleep(self.stall_s)
        return super().servo_l(pose, speed, acceleration, time, lookahead, gain)


def test_a_stalled_paced_loop_stops_and_a_few_late_periods_do_not(tmp_path):
    """Paced by the wall clock: one 150 ms stall (over the 100 ms gap limit) stops the run with exit 3 at once; a
    loop whose every period takes three times its length exhausts the budget at its 32nd period; three 30 ms stalls
    (late periods, caught up on the robot's clock) are ridden out."""
    quiet = scenario(pushes=[])
    first = 10  # the loop's 10th servo_l (the move home and the calibration send none)
    stalled = _StallingRobot(quiet, rate_hz=RATE, stall_s=0.15, stall_at={first})
    result = run_session(stalled, options(tmp_path / "stall", 3.0))
    log = assert_controlled_stop(stalled, result, "overruns")
    assert "took" in result.reason and len(log) < 30
    slow = _StallingRobot(quiet, rate_hz=RATE, stall_s=2.0 / RATE)
    result = run_session(slow, options(tmp_path / "slow", 3.0))
    log = assert_controlled_stop(slow, result, "overruns")
    overrun = log.scalar("overrun")
    assert "within 1 s" in result.reason and overrun.sum() == default_overrun_budget(RATE) + 1
    assert np.all(overrun[1:] == 1.0) and np.all(log.scalar("loop_period_s")[1:] > 2.0 / RATE)
    jitter = _StallingRobot(quiet, rate_hz=RATE, stall_s=0.03, stall_at={first, first + 100, first + 200})
    result = run_session(jitter, options(tmp_path / "jitter", 2.0))
    log = assert_controlled_stop(jitter, result, "duration", 0)
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the loop's real-time priority ended with it
    assert log.scalar("overrun").sum() >= 3 and log.scalar("model_periods").max() >= 4  # late, and caught up
    assert 2.0 - 2.0 / RATE - 1e-9 <= log.time[-1] - log.time[0] <= 2.0  # the duration on the robot's clock


def test_servo_refusal_stops(tmp_path):
    robot, result = session(tmp_path, scenario(pushes=[]), refuse_after=40)
    log = assert_controlled_stop(robot, result, "servo_refused")
    assert len(log) == 41 and "servo_l refused" in result.reason


def test_workspace_box_is_never_left(tmp_path):
    limits = load_robot_limits()
    home_x = -0.4933204823827315
    limits = dataclasses.replace(limits, workspace_min=np.array([home_x - 0.03, -0.75, 0.2]))
    robot, result = session(tmp_path, scenario("push_x"), rate=500.0, duration=4.0, limits=limits)
    log = assert_controlled_stop(robot, result, "workspace")
    sent = np.array(robot.sent)
    assert np.all(sent[:, 0] >= home_x - 0.03)
    assert log.vector("model_pose")[-1, 0] < home_x - 0.03  # the offending pose is logged, not sent
    assert "workspace box" in result.reason


def test_bias_calibration_refuses_a_push(tmp_path):
    push = Push(start_s=0.6, duration_s=0.3, force=np.array([6.0, 0.0, 0.0]))  # during the calibration
    robot, result = session(tmp_path, scenario(pushes=[push]))
    assert (result.code, result.exit_code) == ("bias_refused", EXIT_FAULT)
    assert "touching" in result.reason and result.steps == 0 and not robot.sent
    assert robot.stops and not (tmp_path / "run.csv").exists()


def test_stop_request_and_signals(tmp_path):
    stop = StopRequest()

    def on_step(k, st, r):
        if k == 30:
            stop.request("interrupted", "interrupted (Ctrl-C)")

    robot, result = session(tmp_path, scenario(pushes=[]), stop=stop, on_step=on_step)
    log = assert_controlled_stop(robot, result, "interrupted", EXIT_INTERRUPTED)
    assert len(log) == 31
    for sig, code in ((signal.SIGTERM, "terminated"), (signal.SIGINT, "interrupted")):
        out = tmp_path / code
        out.mkdir()

        def send(k, st, r, sig=sig):
            if k == 20:
                os.kill(os.getpid(), sig)

        result = run(options(out), None, scenario(pushes=[]), on_step=send)
        assert (result.code, result.exit_code) == (code, EXIT_INTERRUPTED)
        meta = read_log(result.log_path).meta
        assert meta["stop_code"] == code and meta["samples"] == 21


def test_cli_run(tmp_path):
    from control.cli import main

    log = tmp_path / "cli.csv"
    code = main(["run", "--duration", "0.5", "--rate", "500", "--log", str(log), "--quiet",
                 "--scenario", str(SCENARIO_DIR / "push_y.yaml")])
    assert code == 0
    data = read_log(log)
    assert len(data) == 250 and data.meta["stop_code"] == "duration"
    assert main(["run", "--rate", "200", "--log", str(log)]) == 2


def test_cli_run_refuses_an_unstable_push_phase_before_anything_moves(tmp_path, capsys):
    """The improved push phase with the model's own acceleration ("commanded", one step behind: it leads the servo
    and the loop is unstable, docs/how-it-works/push-phase.md) is refused with one line naming the file, exit 2, no log."""
    import yaml

    from control.cli import main
    from control.config import mockup_to_dict

    data = mockup_to_dict(load_mockup())
    data["controller"]["inertial_compensation"] = True
    data["controller"]["ema_reset_unconfirmed"] = False
    data["controller"]["push_phase"]["source"] = "commanded"
    cfg = tmp_path / "unstable.yaml"
    cfg.write_text(yaml.safe_dump(data))
    log = tmp_path / "never.csv"
    assert main(["run", "--config", str(cfg), "--duration", "0.5", "--log", str(log), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(cfg) in err[0] and "stability region" in err[0] and "source commanded" in err[0]
    assert not log.exists() and not log.with_name("never.meta.yaml").exists()
    data["controller"]["push_phase"]["source"] = "measured"  # the default: inside the region, it runs
    cfg.write_text(yaml.safe_dump(data))
    assert main(["run", "--config", str(cfg), "--duration", "0.5", "--log", str(log), "--quiet"]) == 0


# -------------------------------------------------------------------------------------------- property


@settings(max_examples=8, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(5.0, 40.0), st.floats(0.1, 0.6))
def test_any_push_keeps_every_command_in_the_box(tmp_path_factory, ux, uy, uz, force, duration):
    u = np.array([ux, uy, uz])
    if np.linalg.norm(u) < 0.1:
        u = np.array([1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    limits = load_robot_limits()
    home = np.array([-0.4933204823827315, -0.17415, 0.6439480637260788])
    limits = dataclasses.replace(limits, workspace_min=home - 0.05, workspace_max=home + 0.05)
    push = Push(start_s=LOOP_START_S + 0.2, duration_s=duration, force=force * u)
    tmp = tmp_path_factory.mktemp("prop")
    robot, result = session(tmp, scenario(pushes=[push]), duration=2.0, limits=limits)
    assert result.code in ("duration", "workspace"), result.reason
    sent = np.array(robot.sent)
    assert np.all(np.isfinite(sent))
    assert np.all(sent[:, :3] >= limits.workspace_min) and np.all(sent[:, :3] <= limits.workspace_max)


def test_emergency_stop_and_a_frozen_state_stop_the_loop(tmp_path):
    def estop(k, st, r):
        if k == 25:
            robot.sim.trigger_emergency_stop()

    robot = SpyRobot(scenario(pushes=[]), rate_hz=RATE)
    result = run_session(robot, options(tmp_path / "e"), on_step=estop)
    assert len(assert_controlled_stop(robot, result, "emergency_stop")) == 26

    class Frozen(SpyRobot):
        """ur_rtde's receive side hanging: the same state again and again, still 'connected'."""

        frozen = None

        def state(self):
            if self.frozen is not None:
                return self.frozen
            return super().state()

    robot = Frozen(scenario(pushes=[]), rate_hz=RATE)

    def freeze(k, st, r):
        if k == 30:
            robot.frozen = st

    result = run_session(robot, options(tmp_path / "f"), on_step=freeze)
    log = assert_controlled_stop(robot, result, "stale_state")
    assert len(log) == 31 and len(robot.sent) == 31 + 5  # the last target held for the 5 tolerated periods


def test_late_periods_during_a_push_are_caught_up_on_the_robot_clock(tmp_path):
    """Every period of a push read late (16 ms instead of 8 ms): the body keeps the robot's time (the periods the
    controller ran add up to the elapsed time on the state's clock) and the push's impulse, so it leaves at the
    speed of an on-time run; Simulation A of that log, from the raw columns, is still exact."""
    from control.analysis.validation import validate

    sc = scenario()
    push = sc.pushes[0]
    late = Fault("late_cycles", start_s=push.start_s - 0.2, duration_s=push.duration_s + 0.6, magnitude=1.0 / RATE)
    speeds = {}
    for name, faults in (("on_time", ()), ("late", (late,))):
        robot = SpyRobot(scenario(faults=faults), rate_hz=RATE)
        opts = dataclasses.replace(options(tmp_path / name, 3.0), overrun_budget=10_000)
        (tmp_path / name).mkdir()
        result = run_session(robot, opts)
        assert result.code == "duration", result.reason
        log = read_log(result.log_path)
        periods = log.scalar("model_periods")
        elapsed = log.time[-1] - log.time[0] + 1.0 / RATE
        assert periods.sum() == pytest.approx(elapsed * RATE, abs=1e-6)
        speeds[name] = float(np.max(np.abs(log.vector("model_velocity")[:, 0])))
        if name == "late":
            assert (periods == 2).sum() > 0.8 * (push.duration_s + 0.6) * RATE / 2  # the push was read late
            res = validate(log, config().payload, config().controller, log.meta["initial_pose"], RATE,
                           bias=log.meta["bias"]["wrench"])
            assert res.replica is not None and res.replica.rms_mm == 0.0
            assert res.coasts and res.coasts[0].analytic_vs_sim_b_max_mm_s < 1e-6
    # The impulse is F·duration over the push's true (simulated) time: read late or not, the same speed.
    assert speeds["on_time"] > 0.05
    assert speeds["late"] == pytest.approx(speeds["on_time"], rel=0.03)


def test_a_home_move_that_would_leave_the_workspace_is_refused_before_anything_moves(tmp_path):
    """The arm starts with its base turned almost a full turn: the moveJ home would swing the mock-up out of the
    workspace box. Refused with exit 2 and the point named, no payload set, no log written, the arm where it was."""
    import math

    start = np.array(load_robot_limits().home_q, dtype=float)
    start[0] += 2.0 * math.pi - 0.2
    sc = dataclasses.replace(scenario(pushes=[]), initial_q=start)
    robot = SpyRobot(sc, rate_hz=RATE)
    result = run_session(robot, options(tmp_path, 1.0))
    assert (result.code, result.exit_code) == ("preflight", 2), result.reason
    assert "workspace box" in result.reason and "flange y" in result.reason
    assert not (tmp_path / "run.csv").exists() and not robot.sent
    np.testing.assert_allclose(robot.state().q, start, atol=1e-9)


def test_ident_sweep_refuses_the_same_home_move_with_one_line(tmp_path, capsys):
    import math

    import yaml

    from ident.cli import main as ident_main

    sc = yaml.safe_load((SCENARIO_DIR / "default.yaml").read_text())
    q = list(load_robot_limits().home_q)
    q[0] += 2.0 * math.pi - 0.2
    sc["initial_q"] = [float(x) for x in q]
    path = tmp_path / "parked.yaml"
    path.write_text(yaml.safe_dump(sc))
    out = tmp_path / "sweep.csv"
    assert ident_main(["sweep", "--axis", "x", "--scenario", str(path), "--out", str(out), "--quiet"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "joint move" in err[0] and "workspace box" in err[0]
    assert not out.exists() and not out.with_name("sweep.meta.yaml").exists()


def test_a_refused_servo_l_is_put_down_to_the_robots_stop_when_its_state_shows_it_late(tmp_path):
    """Over RTDE the controller refuses servoL a cycle or two before the safety bits arrive: the run reports the
    protective stop, not an IK failure, when the state shows it within a few periods."""

    class LateBits(SpyRobot):
        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            self.hide = 0

        def servo_l(self, pose, speed, acceleration, time, lookahead, gain) -> bool:
            if len(self.sent) == 60 and not self.sim.protective_stopped:
                self.sim.trigger_protective_stop("test: stop seen late")
                self.hide = 2  # the next two readings still show no stop
            return super().servo_l(pose, speed, acceleration, time, lookahead, gain)

        def state(self):
            st = super().state()
            if self.hide > 0:
                self.hide -= 1
                return dataclasses.replace(st, protective_stopped=False)
            return st

    robot = LateBits(scenario(pushes=[]), rate_hz=RATE)
    result = run_session(robot, options(tmp_path, 3.0))
    assert result.code == "protective_stop", result.reason
    assert result.exit_code == EXIT_FAULT and robot.stops
