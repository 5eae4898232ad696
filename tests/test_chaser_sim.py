"""The chaser in the arm's MuJoCo model: the probe's contact reaches the simulated F/T sensor with the mock-up's
inertial reaction (checked against the rigid-body wrench, pinocchio's kinematics), and the scenario loads."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from configs import SCENARIO_DIR
from control.config import ConfigError, load_scenario
from control.payload import sensor_wrench
from control.robot.sim.motion import flange_motion
from control.robot.sim.mujoco_arm import MujocoArm
from trajectories.ur10e import UR10eModel


def test_sensor_sees_the_contact_with_the_inertial_reaction():
    """Arm held at its start pose, the probe strikes: MuJoCo's flange F/T pair equals the mock-up's rigid-body
    wrench (gravity, inertial reaction of its actual motion) plus the probe's contact wrench, at every tick."""
    sc = load_scenario(SCENARIO_DIR / "contact_probe_offset.yaml")
    chaser = replace(sc.chaser, touch_s=0.02, stroke_s=0.06)
    arm = MujocoArm(sc.payload, sc.arm, sc.initial_q, tick_s=0.002, chaser=chaser)
    arm.set_configured_payload(sc.payload.mass, sc.payload.com, sc.payload.inertia)
    arm.hold(sc.initial_q)  # configured as it is: the servo holds the mock-up at the pose the face was placed for
    kin = UR10eModel()
    q_ref, zero = sc.initial_q, np.zeros(6)
    peak, worst = 0.0, 0.0
    for _ in range(60):
        arm.step(q_ref, zero, zero)
        contact = arm.contact_wrench()
        rot, _, twist, acc = flange_motion(kin, arm.q, arm.qd, arm.qdd)
        expected = sensor_wrench(sc.payload, rot, acc[:3], twist[3:], acc[3:], contact)
        worst = max(worst, float(np.abs(arm.flange_wrench() - expected)[:3].max()))
        peak = max(peak, float(np.linalg.norm(contact[:3])))
    assert peak > 10.0  # the probe pushed
    assert worst < 0.01 * peak  # N: the sensor reads the contact and the mock-up's motion, nothing else


def test_contact_force_is_the_spring_dashpot_of_the_penetration_on_the_arm():
    """On the arm (servo forces acting) the probe's force is still K δ + D δ̇: δ from the probe's prescribed travel
    and the face's actual motion (MuJoCo's own soft contact would add the servo's force to it)."""
    sc = load_scenario(SCENARIO_DIR / "contact_probe_x.yaml")
    chaser = replace(sc.chaser, touch_s=0.02, stroke_s=0.1, damping=0.0)
    arm = MujocoArm(sc.payload, sc.arm, sc.initial_q, tick_s=0.002, chaser=chaser)
    arm.set_configured_payload(sc.payload.mass, sc.payload.com, sc.payload.inertia)
    arm.hold(sc.initial_q)
    face0 = arm.chaser.geometry.face_point
    site = arm.model.site("ft").id
    pose0 = arm.data.site_xpos[site].copy(), arm.data.site_xmat[site].reshape(3, 3).copy()
    zero = np.zeros(6)
    checked = 0
    for _ in range(50):
        arm.step(sc.initial_q, zero, zero)
        force = arm.contact_wrench()[:3]
        rot = arm.data.site_xmat[site].reshape(3, 3)
        face = arm.data.site_xpos[site] + rot @ pose0[1].T @ (face0 - pose0[0])  # the face point, moved with it
        travel = chaser.speed * (arm.time - chaser.touch_s)
        depth = travel - float((face - face0) @ chaser.direction)
        if depth > 1e-4:
            assert float(force @ chaser.direction) == pytest.approx(chaser.stiffness * depth, rel=0.02)
            checked += 1
    assert checked > 10


def test_chaser_scenarios_load_and_need_the_mujoco_engine(tmp_path):
    head_on = load_scenario(SCENARIO_DIR / "contact_probe_x.yaml").chaser
    offset = load_scenario(SCENARIO_DIR / "contact_probe_offset.yaml").chaser
    assert head_on is not None and offset is not None
    assert np.linalg.norm(head_on.offset) == 0.0 and np.linalg.norm(offset.offset) > 0.0
    text = (SCENARIO_DIR / "contact_probe_x.yaml").read_text().replace("engine: mujoco", "engine: kinematic")
    path = tmp_path / "kinematic.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="engine: mujoco"):
        load_scenario(path)
