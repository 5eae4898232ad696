"""The improved push phase with a measured servo response and wrench–motion skew:

* the motion estimate aligned with the configured skew gives a half-strength shove its momentum back (≤ 3 %) where
  the skew, unaligned, costs several percent (the simulator's ``sensor.wrench_skew_s``);
* ``control run`` checks the stability region with the measured response when the robot config has one, says
  which it used, and refuses the improved mode on ``--robot`` without one (unless ``--assume-servo-model``);
* the verdict matches the simulator with that servo truth: accepted settings settle, refused ones oscillate.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml

from configs import SCENARIO_DIR
from control.analysis.push_fidelity import push_phase_section
from control.cli import main
from control.config import (
    DEFAULT_ROBOT,
    MockupConfig,
    ServoResponse,
    ServoTruth,
    load_mockup,
    load_robot_limits,
    load_scenario,
    with_servo_response,
)
from control.law.conditioner import calibrate_bias
from control.law.controller import AdmittanceController
from control.law.push_phase.pipeline import PushPhasePipeline
from control.law.push_phase.settings import CompensationSettings
from control.law.push_phase.stability import ServoModel, stability_report
from control.logs import read_log
from control.robot.sim.backend import SimRobot
from control.runner import RunOptions, run_session

CFG = load_mockup()
TRUTH_DELAY_S, TRUTH_BANDWIDTH_HZ = 0.010, 6.0
MEASURED = ServoResponse(TRUTH_DELAY_S, 0.0002, 1.0 / (2 * math.pi * TRUTH_BANDWIDTH_HZ), 0.0002, None, None,
                         0.05, 500.0, 500.0, {}, {"date": "2026-12-17"})


def _half_push(skew: float, truth: ServoTruth = ServoTruth()):
    """push_x at half strength, no drag artefact, a trace of noise (a frozen sensor stops the loop)."""
    sc = load_scenario(SCENARIO_DIR / "push_x.yaml")
    sensor = dataclasses.replace(sc.sensor, velocity_drag=0.0, spike_rate_hz=0.0, force_noise_std=1e-4,
                                 torque_noise_std=1e-5, drift_std=(0.0, 0.0), wrench_skew_s=skew)
    push = dataclasses.replace(sc.pushes[0], start_s=1.0, force=0.5 * sc.pushes[0].force)
    return dataclasses.replace(sc, sensor=sensor, pushes=(push,), servo=truth)


def _momentum_error(tmp_path, name: str, rate: float, skew_sim: float, skew_cfg: float) -> float:
    params = dataclasses.replace(CFG.controller, inertial_compensation=True, ema_reset_unconfirmed=False,
                                 bias_samples=60,
                                 push_phase=dataclasses.replace(CFG.controller.push_phase, wrench_skew_s=skew_cfg))
    cfg = MockupConfig(CFG.payload, params, CFG.path, CFG.extra)
    path = tmp_path / f"{name}.csv"
    result = run_session(SimRobot(_half_push(skew_sim), rate_hz=rate),
                         RunOptions(config=cfg, limits=load_robot_limits(), rate_hz=rate, duration_s=3.5,
                                    log_path=path, status=False))
    assert result.ok, result
    section = push_phase_section(read_log(path), CFG.payload, params.for_rate(rate))
    return float(section["pushes"][0]["momentum_error_pct"])


@pytest.mark.parametrize("rate, skew", [(125.0, 0.008), (125.0, 0.016), (500.0, 0.004)])
def test_aligning_the_motion_with_the_skew_gives_the_push_its_momentum_back(tmp_path, rate, skew) -> None:
    unaligned = _momentum_error(tmp_path, "unaligned", rate, skew, 0.0)
    aligned = _momentum_error(tmp_path, "aligned", rate, skew, skew)
    assert aligned <= 3.0, (rate, skew, aligned)
    assert aligned < unaligned - 1.0, (aligned, unaligned)


def _robot_config(tmp_path, response: ServoResponse | None = MEASURED) -> str:
    path = tmp_path / "robot.yaml"
    text = DEFAULT_ROBOT.read_text(encoding="utf-8")
    if response is not None:
        section = {k: getattr(response, k) for k in ("extra_delay_s", "extra_delay_std_s", "lag_time_constant_s",
                                                      "lag_time_constant_std_s", "lookahead_s", "gain", "rate_hz",
                                                      "axes", "provenance")}
        section.update(wrench_skew_s=0.008, wrench_skew_std_s=0.0001)
        text = with_servo_response(text, section)
    path.write_text(text, encoding="utf-8")
    return str(path)


def _improved_config(tmp_path, source: str = "measured") -> str:
    data = yaml.safe_load(CFG.path.read_text(encoding="utf-8"))
    data["controller"]["inertial_compensation"] = True
    data["controller"]["ema_reset_unconfirmed"] = False
    data["controller"].setdefault("push_phase", {})["source"] = source
    path = tmp_path / "mockup.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return str(path)


def test_control_run_refuses_the_improved_mode_on_a_robot_without_a_measured_response(tmp_path, capsys) -> None:
    log = tmp_path / "run.csv"
    code = main(["run", "--robot", "127.0.0.9", "--config", _improved_config(tmp_path),
                 "--limits", _robot_config(tmp_path, None), "--log", str(log), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "servo_response" in err and "--assume-servo-model" in err and "\n" not in err
    assert not log.exists()


def test_control_run_checks_with_the_measured_response_and_says_so(tmp_path, capsys) -> None:
    code = main(["run", "--config", _improved_config(tmp_path, "commanded"), "--limits", _robot_config(tmp_path),
                 "--log", str(tmp_path / "run.csv"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "measured servo response" in err and "+ 10.0 ms delay" in err
    assert not (tmp_path / "run.csv").exists()


def _settles(settings: CompensationSettings, truth: ServoTruth) -> bool:
    """The improved loop on the simulator with the servo truth (its check bypassed): after a shove, does the body
    come to its coast (speed not growing, no sign changes) or oscillate?"""
    rate = 125.0
    p = dataclasses.replace(CFG.controller, bias_samples=60)  # settle and calibrate before the push at 1 s
    robot = SimRobot(_half_push(0.0, truth), rate_hz=rate)
    robot.set_payload(CFG.payload.mass, CFG.payload.com.tolist())
    robot.move_j(load_robot_limits().home_q.tolist())
    robot.advance(0.25)
    samples = []
    for _ in range(p.bias_samples):
        t0 = robot.init_period()
        samples.append(robot.state().tcp_force.tolist())
        robot.wait_period(t0)
    ctrl = AdmittanceController(CFG.payload, p, robot.state().tcp_pose.tolist(), calibrate_bias(samples, p),
                                push_phase=PushPhasePipeline(CFG.payload, p, settings=settings, check=False))
    speeds = []
    for _ in range(int(4.0 * rate)):
        t0 = robot.init_period()
        st = robot.state()
        r = ctrl.step(st.tcp_force.tolist(), st.q.tolist(), st.qd.tolist())
        if not robot.servo_l(r.pose, 0.0, 0.0, 1.0 / rate, p.servo_lookahead, p.servo_gain):
            return False
        speeds.append(r.velocity[0])
        robot.wait_period(t0)
    after = np.array(speeds[int(2.5 * rate):])  # from 1.5 s after the push
    flips = int(np.sum(np.diff(np.sign(after)) != 0))
    return flips == 0 and float(np.max(np.abs(after))) < 0.5


def test_the_measured_verdict_matches_the_simulator_with_that_servo(tmp_path) -> None:
    truth = ServoTruth(TRUTH_DELAY_S, TRUTH_BANDWIDTH_HZ)
    servo = ServoModel.from_params(CFG.controller, measured=MEASURED)
    stable = CompensationSettings.from_params(CFG.controller)
    refused = dataclasses.replace(stable, source="commanded")
    assert stability_report(CFG.controller, CFG.payload, settings=stable, servo=servo).stable
    assert not stability_report(CFG.controller, CFG.payload, settings=refused, servo=servo).stable
    assert _settles(stable, truth)
    assert not _settles(refused, truth)
