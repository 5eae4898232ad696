"""The contact mode: off unless configured, its stability margin against the closed form, and the grid's corner
cells (the stiffest contact at the largest extra delay, the softest at none) run stable on the MuJoCo arm."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from configs import SCENARIO_DIR
from control.analysis.contacts import contacts_section
from control.config import ConfigError, ControllerParams, MockupConfig, ServoTruth, load_mockup, load_robot_limits, load_scenario
from control.law.push_phase.stability import ServoModel, contact_loop_radius, contact_margin
from control.logs import read_log
from control.robot.sim.backend import SimRobot
from control.runner import RunOptions, run_session

MASS = 7.148


def test_contact_emulation_needs_the_inertial_compensation(tmp_path):
    text = (SCENARIO_DIR.parent / "mockup.yaml").read_text().replace("controller:\n", "controller:\n  contact_emulation: true\n", 1)
    path = tmp_path / "contact.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="inertial_compensation"):
        load_mockup(path)


def test_exact_contact_loop_is_the_discrete_oscillator():
    """K = K̂: no delayed term; the semi-implicit step of m ẍ = −K̂x − D̂ẋ has |z| = √(1 − D̂ dt/m) (complex pair)."""
    k, d, dt = 1.0e4, 53.5, 1.0 / 125.0
    assert contact_loop_radius(MASS, k, d, 1.0, 0.1, dt) == pytest.approx(math.sqrt(1.0 - d * dt / MASS), rel=1e-9)
    # Too stiff for the rate (√(K̂/m)·dt > 2): no margin at all.
    p = dataclasses.replace(ControllerParams(), contact_stiffness=1.0e6, contact_damping=0.0)
    assert all(math.isnan(x) for x in contact_margin(p, MASS))


def test_margin_brackets_the_exact_contact_and_narrows_with_the_delay():
    p = dataclasses.replace(ControllerParams(), contact_stiffness=3.0e4, contact_damping=2 * 0.1 * math.sqrt(3.0e4 * MASS))
    lo, hi = contact_margin(p, MASS, dataclasses.replace(ServoModel.from_params(p), extra_delay_s=0.04))
    assert lo < 1.0 < hi
    # The delayed term's loop gain: stable only while |K − K̂| stays near 2ζ K̂ (ζ = 0.1), not for a 2× error.
    assert hi < 2.0 and lo > 0.2



def _gate(tmp_path, capsys, extra_delay_s: float | None) -> tuple[dict, str]:
    """control run's gate on a contact-mode config (K̂ = 3e4 N/m, ζ = 0.1) with the shipped robot config, or with
    one carrying a measured servo response of ``extra_delay_s``."""
    import argparse

    import yaml

    from control.cli.run import _check_improved_mode
    from control.config import DEFAULT_MOCKUP, DEFAULT_ROBOT, with_servo_response

    data = yaml.safe_load(DEFAULT_MOCKUP.read_text(encoding="utf-8"))
    data["controller"].update(inertial_compensation=True, ema_reset_unconfirmed=False, contact_emulation=True,
                              contact_stiffness=3.0e4,
                              contact_damping=2 * 0.1 * math.sqrt(3.0e4 * MASS))
    config = tmp_path / "contact.yaml"
    config.write_text(yaml.safe_dump(data), encoding="utf-8")
    robot = tmp_path / "robot.yaml"
    text = DEFAULT_ROBOT.read_text(encoding="utf-8")
    if extra_delay_s is not None:
        text = with_servo_response(text, {
            "extra_delay_s": extra_delay_s, "extra_delay_std_s": 0.001, "lag_time_constant_s": 0.0,
            "lag_time_constant_std_s": 0.0, "wrench_skew_s": 0.0, "wrench_skew_std_s": 0.0001, "lookahead_s": 0.05, "gain": 500.0, "rate_hz": 125.0,
            "axes": {"x": {}}, "provenance": {"date": "2026-12-17"}})
    robot.write_text(text, encoding="utf-8")
    args = argparse.Namespace(config=config, limits=robot, robot=None, assume_servo_model=False, rate=125.0)
    _, gates = _check_improved_mode(args, load_mockup(config))
    return gates, capsys.readouterr().err


def test_contact_gate_uses_the_measured_servo_response_and_says_so(tmp_path, capsys):
    """Without a servo_response the assumed model; with one its delay, which narrows the margin (the delayed error
    term's loop gain grows with the delay) and is said on stderr and in what the sidecar records."""
    assumed, err_assumed = _gate(tmp_path, capsys, None)
    measured, err_measured = _gate(tmp_path, capsys, 0.04)
    assert assumed["servo"] == "assumed" and "contact mode stable" in err_assumed and "assumed servo" in err_assumed
    assert measured["servo"] == "measured" and "measured servo response" in err_measured.split("contact mode")[1]
    lo_a, hi_a = assumed["contact_margin"]
    lo_m, hi_m = measured["contact_margin"]
    assert lo_a <= lo_m < 1.0 < hi_m < hi_a


@pytest.mark.slow
@pytest.mark.parametrize("stiffness, speed, delay", [(3.0e4, 0.10, 0.04), (3.0e3, 0.02, 0.0)])
def test_corner_cell_runs_stable(tmp_path, stiffness: float, speed: float, delay: float):
    """The contact mode on the MuJoCo arm: the run completes (no fault, no protective stop), one contact as in the
    free-body reference, the emulated body's speed bounded by what the reference gives it."""
    sc = load_scenario(SCENARIO_DIR / "contact_probe_x.yaml")
    damping = 2.0 * 0.1 * math.sqrt(stiffness * sc.payload.mass)
    chaser = dataclasses.replace(sc.chaser, touch_s=1.5, stiffness=stiffness, damping=damping, speed=speed)
    scenario = dataclasses.replace(sc, chaser=chaser, servo=ServoTruth(extra_delay_s=delay))
    cfg = load_mockup()
    params = dataclasses.replace(cfg.controller, bias_samples=60, inertial_compensation=True,
                                 ema_reset_unconfirmed=False, contact_emulation=True, contact_stiffness=stiffness,
                                 contact_damping=damping, translational_damping=0.0, translational_decay=1.0,
                                 rotational_decay=1.0)
    path = tmp_path / "corner.csv"
    result = run_session(SimRobot(scenario, rate_hz=125.0),
                         RunOptions(config=MockupConfig(cfg.payload, params, cfg.path, cfg.extra),
                                    limits=load_robot_limits(), rate_hz=125.0, duration_s=1.2, log_path=path,
                                    status=False))
    assert result.ok, result
    log = read_log(path)
    section = contacts_section(log, cfg.payload, log.meta)
    assert len(section["events"]) == 1 and section["reference_repeated_contacts"] == 0
    ev = section["events"][0]
    ref_speed = np.linalg.norm(log.meta["ground_truth"]["contact_reference"]["events"][0]["momentum"]) / MASS
    assert float(np.abs(log.vector("model_velocity", 3)).max()) < 1.5 * ref_speed
    assert abs(ev["restitution"] - ev["reference_restitution"]) < 0.1
