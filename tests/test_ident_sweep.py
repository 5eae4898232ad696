"""``ident sweep`` end to end on the simulator: logs, sidecar, physics of the logged wrench, faults, interrupts."""

from __future__ import annotations

import math
import os
import signal
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
import yaml
from scipy.signal import savgol_filter

import control.robot.registry as robot_registry
from control.robot.sim.backend import SimRobot
from control.config import load_robot_limits, load_scenario
from control.exit_codes import EXIT_BAD_INPUT, EXIT_FAULT, EXIT_INTERRUPTED
from control.logs import GROUND_TRUTH_COLUMNS, UR_VECTOR_COLUMNS, column_names, meta_path, read_log
from ident.cli import main
from trajectories.ur10e import UR10eModel

SHORT = ["--cycles", "2", "--frequency", "1", "--settle", "0.2", "--quiet"]
TRUE_MASS = 7.2  # configs/scenarios/default.yaml


def _sidecar(log: Path) -> dict[str, Any]:
    return yaml.safe_load(meta_path(log).read_text(encoding="utf-8"))


def _scenario(tmp_path: Path, faults: list[dict[str, Any]]) -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump({
        "name": "fault-test", "seed": 3,
        "payload": {"mass": TRUE_MASS, "com": [0.118, -0.016, -0.012], "inertia": [0.38, 0.51, 0.295]},
        "faults": faults,
    }), encoding="utf-8")
    return path


def test_sweep_x_end_to_end_on_the_simulator(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    # 3 cycles at 1 Hz: ramp up, one full-amplitude cycle, ramp down.
    assert main(["sweep", "--axis", "x", "--amplitude", "30", "--cycles", "3", "--frequency", "1", "--settle", "0.2",
                 "--quiet"]) == 0
    logs = sorted((tmp_path / "logs").glob("sweep-translation-x-*.csv"))
    assert len(logs) == 1 and meta_path(logs[0]).is_file()
    log = read_log(logs[0])
    for name, size in {**UR_VECTOR_COLUMNS, **GROUND_TRUTH_COLUMNS}.items():
        for column in column_names(name, size):
            assert column in log.columns, column
    # 3 s at 500 Hz: 1501 path samples plus the held final pose.
    assert 1501 <= len(log) <= 1501 + 0.3 * 500
    assert np.all(np.diff(log.time) > 0)

    meta = log.meta
    assert meta is not None
    assert meta["kind"] == "translation" and meta["axis"] == "x"
    assert meta["amplitude"] == pytest.approx(0.030) and meta["frequency_hz"] == 1.0
    assert meta["cycles"] == pytest.approx(3.0) and meta["duration_s"] == pytest.approx(3.0)
    assert meta["rate_hz"] == 500.0
    assert meta["controller_payload"] == {"mass": 0.0, "cog": [0.0, 0.0, 0.0]}
    assert meta["backend"]["backend"] == "sim"
    assert meta["ground_truth"]["payload"]["mass"] == pytest.approx(TRUE_MASS)
    assert meta["status"] == "completed" and meta["samples"] == len(log)
    assert "software_version" in meta and meta["command"].startswith("ident sweep --axis x")

    # The robot went to home_q and the flange traced Eq. 1: x0 + A sin(2πft) in the full-amplitude cycle
    # (lagging by the servo's tens of ms, which also trims a few % off the amplitude at 1 Hz), y and z still.
    limits = load_robot_limits()
    x0, y0, z0 = UR10eModel().fk_pose(limits.home_q)[:3]
    pose = log.vector("actual_TCP_pose")
    np.testing.assert_allclose(pose[0, :3], [x0, y0, z0], atol=1e-6)
    assert np.max(pose[:, 0]) - x0 == pytest.approx(0.030, abs=1.5e-3)
    assert np.max(np.abs(pose[:, 1:3] - [y0, z0])) < 1e-4

    # Physics of the logged wrench (payload 0 on the controller, sensor zeroed at rest): F_x = −m·a_x,
    # a_x from the logged actual speed (smoothed derivative), m the scenario's true mass.
    t = log.time
    a = savgol_filter(log.vector("actual_TCP_speed")[:, 0], 21, 3, deriv=1, delta=float(np.median(np.diff(t))))
    force = log.vector("actual_TCP_force")[:, 0]
    mass = -float(a @ force) / float(a @ a)
    assert mass == pytest.approx(TRUE_MASS, rel=0.03)
    assert abs(np.mean(force[:25])) < 0.5  # zeroed at rest: only noise (1σ 0.3 N) before the motion builds up


def test_protocol_runs_every_sweep_into_one_folder(tmp_path: Path) -> None:
    out = tmp_path / "protocol"
    args = ["sweep", "--protocol", "paper", "--frequency", "0.75", "--cycles", "2", "--rate", "125",
            "--settle", "0.1", "--quiet", "--out-dir", str(out)]
    assert main(args) == 0
    logs = sorted(out.glob("*.csv"))
    names = sorted(p.name.split("-2")[0] for p in logs)
    assert names == sorted(f"sweep-{k}-{a}" for k in ("translation", "rotation") for a in "xyz")
    for path in logs:
        meta = _sidecar(path)
        assert meta["status"] == "completed" and meta["frequency_hz"] == 0.75
        if meta["kind"] == "rotation":
            assert meta["amplitude"] == pytest.approx(math.radians(12.0))


@pytest.mark.parametrize("fault, words", [("protective_stop", "protective stop"), ("disconnect", "connection")])
def test_a_fault_stops_the_sweep_and_keeps_a_readable_partial_log(tmp_path: Path, fault: str, words: str,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    # The fault fires 1.5 s into simulated time: after the 0.2 s settle, during the 2 s sweep.
    scenario = _scenario(tmp_path, [{"type": fault, "start_s": 1.5}])
    out = tmp_path / "partial.csv"
    code = main(["sweep", "--axis", "y", "--amplitude", "30", *SHORT, "--scenario", str(scenario), "--out", str(out)])
    assert code == EXIT_FAULT
    err = capsys.readouterr().err
    assert words in err and str(out) in err
    log = read_log(out)
    assert 100 < len(log) < 1001
    assert log.time[-1] <= 1.5 + 1e-9
    meta = _sidecar(out)
    assert meta["status"] == "stopped on fault" and meta["outcome"] == "fault"
    assert words in meta["stop_reason"] and meta["samples"] == len(log)


def test_nan_wrench_samples_are_logged_and_counted_not_a_fault(tmp_path: Path) -> None:
    # 50 ms of NaN wrench at 500 Hz: 25 rows, kept in the log for the fit to drop; the arm keeps going.
    scenario = _scenario(tmp_path, [{"type": "nan_wrench", "start_s": 1.0, "duration_s": 0.05}])
    out = tmp_path / "nan.csv"
    assert main(["sweep", "--axis", "x", "--amplitude", "30", *SHORT, "--scenario", str(scenario),
                 "--out", str(out)]) == 0
    log = read_log(out)
    nan_rows = int(np.sum(~np.all(np.isfinite(log.vector("actual_TCP_force")), axis=1)))
    assert abs(nan_rows - 25) <= 1
    assert _sidecar(out)["nan_wrench_samples"] == nan_rows


def test_late_cycles_skip_samples_and_keep_the_path_on_the_robots_clock(tmp_path: Path) -> None:
    """Periods 6 ms late for 0.4 s (the loaded machine over RTDE): the command a row logs is the path's sample at that
    row's robot time, not one per loop pass, so the path is not stretched; the skipped samples are counted."""
    scenario = _scenario(tmp_path, [{"type": "late_cycles", "start_s": 1.0, "duration_s": 0.4, "magnitude": 0.006}])
    out = tmp_path / "late.csv"
    assert main(["sweep", "--axis", "x", "--amplitude", "30", *SHORT, "--scenario", str(scenario),
                 "--out", str(out)]) == 0
    log = read_log(out)
    t, st = log.time, log.scalar("sweep_time")
    moving = np.flatnonzero(np.isfinite(st))
    lag = (t[moving] - t[moving[0]]) - (st[moving] - st[moving[0]])
    assert np.max(np.abs(lag)) < 1.01 * 0.002  # within one period of the robot's clock
    late_rows = int(np.sum(np.diff(t) > 0.003))
    assert late_rows > 20  # the fault made periods late
    skipped = _sidecar(out)["skipped_samples"]
    assert skipped >= late_rows  # each late period skipped at least the sample it missed


class _HookedSim(SimRobot):
    """The simulator with a hook run on the n-th servo_l call (to inject interrupts and refusals)."""

    def __init__(self, at: int, hook: Callable[["_HookedSim"], bool | None], **kw: Any) -> None:
        super().__init__(load_scenario(), **kw)
        self.at, self.hook, self.calls, self.stops = at, hook, 0, 0

    def servo_l(self, pose: Any, speed: float, acceleration: float, time: float, lookahead: float,
                gain: float) -> bool:
        self.calls += 1
        if self.calls == self.at:
            result = self.hook(self)
            if result is not None:
                return result
        return super().servo_l(pose, speed, acceleration, time, lookahead, gain)

    def servo_stop(self, deceleration: float = 10.0) -> bool:
        self.stops += 1
        return super().servo_stop(deceleration)


def _run_hooked(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, hook: Callable[[_HookedSim], bool | None],
                at: int = 300) -> tuple[int, Path, _HookedSim]:
    robots: list[_HookedSim] = []

    def fake_open(host: Any, scenario: Any, rate_hz: float = 500.0, realtime: bool = False) -> _HookedSim:
        robots.append(_HookedSim(at, hook, rate_hz=rate_hz, realtime=realtime))
        return robots[0]

    monkeypatch.setattr(robot_registry, "open_robot", fake_open)
    out = tmp_path / "hooked.csv"
    code = main(["sweep", "--axis", "x", "--amplitude", "30", *SHORT, "--out", str(out)])
    return code, out, robots[0]


def _raise_ctrl_c(robot: _HookedSim) -> None:
    raise KeyboardInterrupt


def _send_sigterm(robot: _HookedSim) -> None:
    os.kill(os.getpid(), signal.SIGTERM)


@pytest.mark.parametrize("hook, words", [(_raise_ctrl_c, "Ctrl-C"), (_send_sigterm, "SIGTERM")])
def test_ctrl_c_and_sigterm_stop_the_servo_and_keep_the_log(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                           hook: Callable[[_HookedSim], None], words: str) -> None:
    previous = signal.getsignal(signal.SIGTERM)
    code, out, robot = _run_hooked(tmp_path, monkeypatch, hook)
    assert code == EXIT_INTERRUPTED
    assert robot.stops >= 1
    assert signal.getsignal(signal.SIGTERM) == previous  # handler restored
    log = read_log(out)
    assert 250 <= len(log) <= 300
    meta = _sidecar(out)
    assert meta["outcome"] == "interrupted" and words in meta["stop_reason"]


def test_servo_l_refusal_is_a_fault(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    code, out, robot = _run_hooked(tmp_path, monkeypatch, lambda r: False)
    assert code == EXIT_FAULT and robot.stops >= 1
    assert "servo_l refused" in _sidecar(out)["stop_reason"]
    assert len(read_log(out)) == 300


def test_a_refusal_from_a_protective_stop_seen_late_is_reported_as_the_stop(tmp_path: Path,
                                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """The controller refuses servoL before its safety bits reach the client: the sweep names the protective stop."""
    def stop_and_refuse(robot: _HookedSim) -> bool:
        robot.sim.trigger_protective_stop("test: stop seen late")
        return False

    code, out, robot = _run_hooked(tmp_path, monkeypatch, stop_and_refuse)
    assert code == EXIT_FAULT and robot.stops >= 1
    assert "protective stop" in _sidecar(out)["stop_reason"]


class _NaNStateSim(SimRobot):
    """The simulator whose joint readings turn to NaN after the 200th servo command."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(load_scenario(), **kw)
        self.calls, self.stops = 0, 0

    def servo_l(self, *args: Any) -> bool:
        self.calls += 1
        return super().servo_l(*args)

    def state(self) -> Any:
        state = super().state()
        if self.calls >= 200:
            state.q = np.full(6, np.nan)
        return state

    def servo_stop(self, deceleration: float = 10.0) -> bool:
        self.stops += 1
        return super().servo_stop(deceleration)


def test_a_nan_joint_state_is_a_fault(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    robots: list[_NaNStateSim] = []
    monkeypatch.setattr(robot_registry, "open_robot",
                        lambda host, scenario, rate_hz=500.0, realtime=False:
                        robots.append(_NaNStateSim(rate_hz=rate_hz)) or robots[0])
    out = tmp_path / "nan_q.csv"
    assert main(["sweep", "--axis", "x", "--amplitude", "30", *SHORT, "--out", str(out)]) == EXIT_FAULT
    assert robots[0].stops >= 1
    meta = _sidecar(out)
    assert "non-finite robot state (q" in meta["stop_reason"]
    log = read_log(out)
    assert len(log) == 201 and np.all(np.isnan(log.vector("actual_q")[-1]))


def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    # 500 mm up from home leaves the workspace box: refused by preflight before anything connects.
    assert main(["sweep", "--axis", "z", "--amplitude", "500", "--quiet"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "workspace box" in err and "flange z" in err and "t = " in err
    assert main(["sweep", "--axis", "all", "--out", "one.csv", "--quiet"]) == EXIT_BAD_INPUT
    assert "--out-dir" in capsys.readouterr().err
    assert main(["sweep", "--protocol", "paper", "--amplitude", "5", "--quiet"]) == EXIT_BAD_INPUT
    assert main(["sweep", "--rotation", "--quiet"]) == EXIT_BAD_INPUT
    capsys.readouterr()
    for bad in (["--cycles", "2", "--duration", "3"], ["--amplitude", "-5"], ["--rate", "250"],
                ["--frequency", "nan"]):
        assert main(["sweep", "--axis", "x", *bad]) == EXIT_BAD_INPUT
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_help_explains_units(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    text = capsys.readouterr().out
    assert "mm for translations" in text and "deg with --rotation" in text and "Hz" in text


def test_a_ur_rtde_recorder_log_reads_back(tmp_path: Path) -> None:
    # A file as ur_rtde's startFileRecording writes it: its own column order, extra scalars, no sidecar.
    columns = (["timestamp"] + column_names("target_q", 6) + column_names("actual_q", 6) + column_names("actual_qd", 6)
               + column_names("actual_TCP_pose", 6) + column_names("actual_TCP_speed", 6)
               + column_names("actual_TCP_force", 6) + column_names("target_TCP_pose", 6)
               + ["robot_mode", "safety_mode", "speed_scaling"] + column_names("ft_raw_wrench", 6))
    t = np.arange(5) * 0.002 + 1234.5
    rows = np.column_stack([t] + [np.full(len(t), 0.1 * i) + 0.001 * np.arange(5)
                                  for i in range(1, len(columns))])
    path = tmp_path / "robot_data.csv"
    with path.open("w", encoding="utf-8") as handle:
        handle.write(",".join(columns) + "\n")
        for row in rows:
            handle.write(",".join(f"{v:.6f}" for v in row) + "\n")
    log = read_log(path)
    assert log.meta is None and len(log) == 5
    np.testing.assert_allclose(log.time, t, atol=1e-6)
    force_at = columns.index("actual_TCP_force_0")
    np.testing.assert_allclose(log.vector("actual_TCP_force")[:, 0], rows[:, force_at], atol=1e-6)
    assert log.vector("ft_raw_wrench").shape == (5, 6)
