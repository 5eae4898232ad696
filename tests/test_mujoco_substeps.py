"""The MuJoCo arm's tick, stepped by MuJoCo itself, against the servo law written out here and against pinocchio.

:class:`MujocoArm` lets MuJoCo do a tick's sub-steps in one call (the set-point and the feed-forward ride on
integrator actuators' activations). The check integrates the same tick independently: MuJoCo's actuators switched
off and, at every sub-step, the torque of the module's closed form applied as ``qfrc_applied``,

    τ = k (u(s) − q) − (d + b) q̇ + τ_ff(s),   u(s) = q_r(s) + (d/k) q̇_r(s),   τ_ff linear between the tick's ends,

with ``q_r(s) = q_r + s q̇_r + ½ s² q̈_r``. The flange's motion read from MuJoCo's frame sensors is compared with
pinocchio's kinematics of the same ``(q, q̇, q̈)`` (:func:`control.robot.sim.motion.flange_motion`).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from control.config import ArmModel
from control.payload import InertialParams
from control.robot.sim.motion import flange_motion
from control.robot.sim.mujoco_arm import MujocoArm
from trajectories.ur10e import HOME_Q, UR10eModel

TRUTH = InertialParams(7.2, np.array([0.118, -0.016, -0.012]),
                       np.array([[0.380, 0.012, -0.008], [0.012, 0.510, 0.015], [-0.008, 0.015, 0.295]]))


def _reference(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A moving joint reference: tick ``k``'s start ``(q_r, q̇_r)`` and constant ``q̈_r``."""
    t = 0.002 * k
    phase = 3.0 * t + np.arange(6)
    return HOME_Q + 0.1 * np.sin(phase), 0.3 * np.cos(phase), -0.9 * np.sin(phase)


def _closed_form_tick(arm: MujocoArm, data: mujoco.MjData, q_r, qd_r, qdd_r) -> None:
    """One tick of the servo law above, sub-step by sub-step, with MuJoCo's actuators off."""
    j = arm.joints
    k, damp = np.asarray(j.stiffness), np.asarray(j.damping) + np.asarray(j.friction_viscous)
    big_h, n = arm.tick_s, arm.substeps
    h = big_h / n
    cfg = arm._cfg_model, arm._cfg_data
    ff0 = pin.nonLinearEffects(*cfg, q_r, qd_r).copy()
    ff1 = pin.nonLinearEffects(*cfg, q_r + big_h * qd_r + 0.5 * big_h**2 * qdd_r, qd_r + big_h * qdd_r).copy()
    for i in range(n):
        s = i * h
        u = q_r + s * qd_r + 0.5 * s * s * qdd_r + np.asarray(j.damping) / k * (qd_r + s * qdd_r)
        data.qfrc_applied[:6] = k * (u - data.qpos) - damp * data.qvel + ff0 + (s / big_h) * (ff1 - ff0)
        mujoco.mj_step(arm.model, data)


@pytest.mark.parametrize("timestep_s", [0.001, 0.0004])  # 2 sub-steps (one MuJoCo call) and 5 (two at a time)
def test_the_tick_applies_the_servo_law_at_every_sub_step(timestep_s: float) -> None:
    arm = MujocoArm(TRUTH, dataclasses.replace(ArmModel(), timestep_s=timestep_s), HOME_Q)
    arm.set_configured_payload(6.5, [0.1, 0.0, 0.0])  # a feed-forward that differs from the plant
    free = mujoco.MjData(arm.model)
    free.qpos[:], free.qvel[:] = arm.data.qpos, arm.data.qvel
    arm.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
    for k in range(40):
        _closed_form_tick(arm, free, *_reference(k))
    arm.model.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
    for k in range(40):
        arm.step(*_reference(k))
    assert arm.substeps == round(0.002 / timestep_s)
    moved = float(np.abs(arm.q - HOME_Q).max())
    assert moved > 0.05  # the reference moved the arm far
    assert np.abs(arm.q - free.qpos).max() < 1e-10  # rad: rounding only (a set-point a sub-step late: 1e-6)
    assert np.abs(arm.qd - free.qvel).max() < 1e-10  # rad/s


def test_the_flange_motion_from_mujocos_sensors_is_pinocchios_kinematics() -> None:
    arm = MujocoArm(TRUTH, ArmModel(), HOME_Q)
    for k in range(60):
        arm.step(*_reference(k))
    rot, pos, twist, acc, _ = arm.instant()
    rot_p, pos_p, twist_p, acc_p = flange_motion(UR10eModel(), arm.q, arm.qd, arm.qdd)
    assert np.abs(acc_p).max() > 0.5  # m/s², rad/s²: a real acceleration, gravity taken out
    np.testing.assert_allclose(rot, rot_p, atol=1e-12)
    np.testing.assert_allclose(pos, pos_p, atol=1e-12)
    np.testing.assert_allclose(twist, twist_p, atol=1e-12)
    np.testing.assert_allclose(acc, acc_p, atol=1e-9)
