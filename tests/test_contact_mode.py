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
