"""``control characterize`` recovers the simulator's truths it was not told: the wrench–motion skew
(4, 8, 16 ms) within 1 ms with a σ that covers the error, the servo's extra delay within 2 ms and its bandwidth within
10 %, on both engines; bad input and faults write no config.

The truths are scenario keys (``sensor.wrench_skew_s``, ``servo:``; their own closed-form tests are in
``tests/test_sim_truths.py``); characterize sees only the logs of its own sweeps and the payload config.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from control.analysis.characterization import analyse_axis
from control.analysis.servo_response import assumed_response, extra_response, fit_extra_response
from control.cli import main
from control.config import DEFAULT_ROBOT, load_robot_limits, load_scenario, load_servo_response, with_servo_response
from control.logs import meta_path, read_log, read_meta
from trajectories.multisine import characterization_sweep
from trajectories.ur10e import UR10eModel

TRUTH = load_scenario().payload
DELAY_S, BANDWIDTH_HZ = 0.010, 6.0


def _files(tmp_path: Path, skew: float, engine: str = "kinematic", truth: bool = True,
           faults: list | None = None) -> tuple[Path, Path]:
    payload = {"mass": TRUTH.mass, "com": TRUTH.com.tolist(), "inertia": TRUTH.inertia.tolist()}
    scenario = {"payload": payload, "engine": engine, "sensor": {"wrench_skew_s": skew}}
    if truth:
        scenario["servo"] = {"extra_delay_s": DELAY_S, "bandwidth_hz": BANDWIDTH_HZ}
    if faults:
        scenario["faults"] = faults
    sc = tmp_path / "scenario.yaml"
    sc.write_text(yaml.safe_dump(scenario), encoding="utf-8")
    mock = tmp_path / "mockup.yaml"
    mock.write_text(yaml.safe_dump({"payload": payload}), encoding="utf-8")  # the identified payload: the truth
    return sc, mock


def _characterize(tmp_path: Path, scenario: Path, mockup: Path, axes: str) -> tuple[int, Path]:
    out = tmp_path / "robot.yaml"
    code = main(["characterize", "--scenario", str(scenario), "--config", str(mockup), "--axes", axes,
                 "--periods", "1", "--out", str(out), "--log-dir", str(tmp_path / "logs"),
                 "--report", str(tmp_path / "report"), "--quiet"])
    return code, out


@pytest.mark.parametrize("skew, axis", [(0.004, "x"), (0.008, "rz"), (0.016, "y")])
def test_characterize_recovers_the_skew_and_the_servo_truth_on_the_kinematic_engine(tmp_path, skew, axis) -> None:
    code, out = _characterize(tmp_path, *_files(tmp_path, skew), axis)
    assert code == 0
    resp = load_servo_response(out)
    assert resp is not None
    err = resp.wrench_skew_s - skew
    assert abs(err) < 0.001 and abs(err) < 3.0 * resp.wrench_skew_std_s + 1e-6, (resp.wrench_skew_s, resp.wrench_skew_std_s)
    assert abs(resp.extra_delay_s - DELAY_S) < 0.002
    bandwidth = 1.0 / (2.0 * math.pi * resp.lag_time_constant_s)
    assert abs(bandwidth / BANDWIDTH_HZ - 1.0) < 0.10, bandwidth
    assert resp.axes[axis]["lag_bandwidth_hz"] == pytest.approx(BANDWIDTH_HZ, rel=0.10)
    assert resp.provenance["scenario"] == str(tmp_path / "scenario.yaml") and resp.provenance["date"]
    load_robot_limits(out)  # still a valid robot config
    assert (tmp_path / "report" / "servo_response.png").stat().st_size > 10_000


def test_characterize_on_the_mujoco_arm(tmp_path) -> None:
    """The skew as above. The MuJoCo arm has dynamics of its own after the servo (the controller's model has none of
    it), so the truth is recovered from the ratio of the measured responses with and without it."""
    with_truth, nominal = tmp_path / "truth", tmp_path / "nominal"
    with_truth.mkdir()
    nominal.mkdir()
    code, out = _characterize(with_truth, *_files(with_truth, 0.008, "mujoco"), "x")
    assert code == 0
    resp = load_servo_response(out)
    err = resp.wrench_skew_s - 0.008
    assert abs(err) < 0.001 and abs(err) < 3.0 * resp.wrench_skew_std_s + 1e-6, (resp.wrench_skew_s, resp.wrench_skew_std_s)
    code, _ = _characterize(nominal, *_files(nominal, 0.0, "mujoco", truth=False), "x")
    assert code == 0
    start = UR10eModel().fk_pose(load_robot_limits(DEFAULT_ROBOT).home_q)
    sweep = characterization_sweep(start, "x", periods=1)
    a = analyse_axis(sweep, read_log(with_truth / "logs" / "characterize-x.csv"), 0.05, 500.0, 500.0)
    b = analyse_axis(sweep, read_log(nominal / "logs" / "characterize-x.csv"), 0.05, 500.0, 500.0)
    fit = fit_extra_response(a.frequencies_hz, a.measured, b.measured)
    assert abs(fit.delay_s - DELAY_S) < 0.002
    assert fit.lag_bandwidth_hz == pytest.approx(BANDWIDTH_HZ, rel=0.10)
    # and against the controller's model alone the arm's own lag shows: more than the injected truth
    assert resp.extra_delay_s + resp.lag_time_constant_s > DELAY_S + 1.0 / (2 * math.pi * BANDWIDTH_HZ)


def test_the_fit_recovers_a_delay_and_a_lag_exactly_from_their_closed_form() -> None:
    f = np.array([0.2, 0.6, 1.4, 2.8, 5.6, 10.8, 15.0])
    reference = assumed_response(f, 0.05, 500.0, 0.002)
    fit = fit_extra_response(f, reference * extra_response(f, 0.007, 0.02), reference)
    assert fit.delay_s == pytest.approx(0.007, abs=1e-9) and fit.time_constant_s == pytest.approx(0.02, abs=1e-9)
    plain = fit_extra_response(f, reference, reference)
    assert abs(plain.delay_s) < 1e-9 and plain.lag_bandwidth_hz is None


def test_the_section_replaces_itself_and_keeps_every_other_line() -> None:
    text = DEFAULT_ROBOT.read_text(encoding="utf-8")
    section = {"extra_delay_s": 0.01, "extra_delay_std_s": 0.001, "lag_time_constant_s": 0.02,
               "lag_time_constant_std_s": 0.001, "lookahead_s": 0.05, "gain": 500.0, "rate_hz": 500.0,
               "axes": {"x": {}}, "provenance": {"date": "2026-12-17"}}
    once = with_servo_response(text, section)
    twice = with_servo_response(once, dict(section, extra_delay_s=0.02))
    assert once.startswith(text.rstrip("\n")) and twice.count("servo_response:") == 1
    assert "extra_delay_s: 0.02" in twice and "# rad: q3 from 0" in twice


def test_bad_axes_or_a_wrong_out_file_write_nothing(tmp_path, capsys) -> None:
    sc, mock = _files(tmp_path, 0.004)
    out = tmp_path / "robot.yaml"
    assert main(["characterize", "--scenario", str(sc), "--config", str(mock), "--axes", "x,q", "--out", str(out),
                 "--log-dir", str(tmp_path / "logs")]) == 2
    err = capsys.readouterr().err.strip()
    assert "--axes" in err and "\n" not in err
    not_robot = tmp_path / "mock_as_out.yaml"
    not_robot.write_text(mock.read_text(encoding="utf-8"), encoding="utf-8")
    before = not_robot.read_text(encoding="utf-8")
    assert main(["characterize", "--scenario", str(sc), "--config", str(mock), "--axes", "x",
                 "--out", str(not_robot), "--log-dir", str(tmp_path / "logs")]) == 2
    assert not_robot.read_text(encoding="utf-8") == before
    assert not out.exists() and not (tmp_path / "logs").exists()


def test_a_fault_during_a_sweep_keeps_the_log_and_writes_no_response(tmp_path, capsys) -> None:
    sc, mock = _files(tmp_path, 0.004, faults=[{"type": "protective_stop", "start_s": 3.0}])
    code, out = _characterize(tmp_path, sc, mock, "x")
    assert code == 3
    assert not out.exists()
    log = tmp_path / "logs" / "characterize-x.csv"
    assert read_meta(meta_path(log))["outcome"] == "fault" and len(read_log(log)) > 100


def test_characterize_over_rtde_against_fake_ur_recovers_the_skew(tmp_path) -> None:
    """``control characterize --robot`` through the real ur_rtde client and ``control fake-ur``: on this loaded machine
    the client misses cycles (the log has gaps), which bent the filtered motion at every gap and gave 2.2 ms for a true
    8 ms before the missed cycles were filled back onto the robot's grid (trajectories.numerics.gaps)."""
    import os
    import subprocess
    import sys

    from control.robot.fake_ur.harness import wait_ports_free
    from control.robot.fake_ur.server import FakeUR

    scenario, mockup = _files(tmp_path, 0.008, truth=False)
    host = f"127.0.0.{2 + (os.getpid() + 7) % 250}"
    assert wait_ports_free(host), "the loopback ports are taken: another stand-in is running"
    out = tmp_path / "robot.yaml"
    lines: list[str] = []
    with FakeUR(load_scenario(scenario), host=host, log=lines.append):
        done = subprocess.run([sys.executable, "-m", "control.cli", "characterize", "--robot", host, "--config",
                               str(mockup), "--axes", "x", "--periods", "1", "--out", str(out), "--log-dir",
                               str(tmp_path / "logs"), "--quiet"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr + "\n".join(lines)
    resp = load_servo_response(out)
    assert resp is not None
    err = resp.wrench_skew_s - 0.008
    assert abs(err) < 0.001 and abs(err) < 3.0 * resp.wrench_skew_std_s + 1e-4, (resp.wrench_skew_s, resp.wrench_skew_std_s)


def test_missed_cycles_are_filled_on_the_grid_and_along_the_geodesic() -> None:
    """Against the closed form: a rotation about a fixed axis at constant rate through π (where the rotation
    vector flips), positions on a parabola; every tenth row and a run of five removed."""
    import pinocchio as pin

    from trajectories.numerics.gaps import fill_missed_cycles

    h = 0.002
    t = np.arange(400) * h
    axis = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    angle = math.pi - 0.2 + 1.0 * t  # crosses π at t = 0.2 s
    pose = np.column_stack([0.1 * t**2, -t, np.zeros_like(t), np.zeros((len(t), 3))])
    for i, a in enumerate(angle):
        pose[i, 3:] = pin.log3(pin.exp3(axis * a))
    keep = np.ones(len(t), dtype=bool)
    keep[::10] = False
    keep[0] = keep[-1] = True
    keep[100:105] = False
    wrench = np.column_stack([np.sin(20 * t)] * 6)
    ft, fp, (fw,), filled = fill_missed_cycles(t[keep], pose[keep], wrench[keep])
    assert filled == int((~keep).sum()) and len(ft) == len(t)
    assert np.allclose(ft, t, atol=1e-12)
    assert np.max(np.abs(fp[:, :3] - pose[:, :3])) < 0.1 * (6 * h) ** 2  # a parabola's chord error
    rot_err = [np.linalg.norm(pin.log3(pin.exp3(a).T @ pin.exp3(b))) for a, b in zip(fp[:, 3:], pose[:, 3:])]
    assert max(rot_err) < 1e-9  # constant-rate rotation: the geodesic is exact
    assert np.max(np.abs(fw - wrench)) < 0.5 * (20 * 6 * h) ** 2
    same_t, same_p, _, none = fill_missed_cycles(t, pose, wrench)
    assert none == 0 and same_p is not None and np.array_equal(same_t, t)
