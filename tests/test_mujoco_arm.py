"""The dynamic UR10e on MuJoCo, checked against physics worked out here, not against the code's own output.

MuJoCo computes the F/T reading from its own dynamics (an engine this project did not write); the checks compare it
with closed forms: a static payload reads ``[m·g, c_w × m·g]``; a translating payload with its CoM at the flange
reads ``m(g − a)`` with ``a`` the second difference of the flange positions; a steady push bends the arm by
``δx = J k⁻¹ Jᵀ W``; a wrong setPayload sags the arm by ``k⁻¹ Δτ_g``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from control.config import ArmModel
from control.robot.sim.mujoco_arm import MujocoArm
from control.payload import InertialParams, gravity_wrench
from trajectories.frames import GRAVITY
from trajectories.ur10e import HOME_Q, UR10eModel

TRUTH = InertialParams(7.2, np.array([0.118, -0.016, -0.012]),
                       np.array([[0.380, 0.012, -0.008], [0.012, 0.510, 0.015], [-0.008, 0.015, 0.295]]))
TILTED_Q = np.array([0.4, -1.6, 1.7, -1.1, -1.2, 0.7])  # flange tilted off every axis
KIN = UR10eModel()


def _hold(arm: MujocoArm, q: np.ndarray, ticks: int, external=None) -> None:
    for _ in range(ticks):
        arm.step(q, np.zeros(6), np.zeros(6), external)


@pytest.mark.parametrize("q", [HOME_Q, TILTED_Q])
def test_static_payload_reads_its_weight_and_its_lever_arm(q: np.ndarray) -> None:
    arm = MujocoArm(TRUTH, ArmModel(), q)
    arm.set_configured_payload(TRUTH.mass, TRUTH.com, TRUTH.inertia)
    arm.hold(q)  # at rest in the servo's equilibrium
    _hold(arm, q, 100)
    assert np.abs(arm.qd).max() < 1e-9  # still at rest after 0.2 s of MuJoCo
    rot, _ = KIN.fk(arm.q)
    expected = gravity_wrench(TRUTH.mass, TRUTH.com, rot, GRAVITY)
    w = arm.flange_wrench()
    np.testing.assert_allclose(w[:3], expected[:3], atol=1e-6)  # F = m·g: F_z = −70.6 N
    np.testing.assert_allclose(w[3:], expected[3:], atol=1e-6)  # τ = c_w × m·g
    assert w[2] == pytest.approx(-TRUTH.mass * 9.81, abs=1e-6)


def test_a_translating_payload_reads_m_times_g_minus_a() -> None:
    """CoM at the flange (no rotation terms can enter); the flange translates ±50 mm at 1 Hz along a diagonal, the
    joint reference from the IK of each instant. Acceleration: second difference of MuJoCo's flange positions."""
    payload = InertialParams(5.0, np.zeros(3), np.diag([0.05, 0.06, 0.07]))
    arm = MujocoArm(payload, ArmModel(), HOME_Q)
    arm.set_configured_payload(payload.mass, payload.com, payload.inertia)
    h = arm.tick_s
    rot0, p0 = KIN.fk(HOME_Q)
    direction = np.array([1.0, -0.5, 0.4]) / np.linalg.norm([1.0, -0.5, 0.4])
    n = 1000
    times = np.arange(n + 3) * h
    amp, w = 0.05, 2.0 * math.pi
    qs = []
    q = HOME_Q.copy()
    for t in times:
        pose = np.concatenate([p0 + amp * math.sin(w * t) ** 2 * direction, pin.log3(rot0)])  # starts at rest
        q = KIN.ik(pose, q)
        qs.append(q)
    qs = np.array(qs)
    positions, wrenches = [], []
    for k in range(n):
        qd = (qs[k + 1] - qs[k]) / h
        qdd = (qs[k + 2] - 2 * qs[k + 1] + qs[k]) / h**2
        arm.step(qs[k], qd, qdd)
        positions.append(KIN.fk(arm.q)[1])
        wrenches.append(arm.flange_wrench())
    p = np.array(positions)
    f = np.array(wrenches)[1:-1, :3]
    a = (p[2:] - 2 * p[1:-1] + p[:-2]) / h**2
    expected = payload.mass * (GRAVITY - a)
    dynamic = expected - payload.mass * GRAVITY
    assert np.sqrt(np.mean(dynamic**2)) > 1.0  # a real motion: N of inertial force
    err = np.sqrt(np.mean((f - expected) ** 2))
    assert err < 0.01 * np.sqrt(np.mean(dynamic**2)), err  # < 1 % of the inertial signal (RMS)


def test_a_push_bends_the_arm_as_the_joint_stiffness_says() -> None:
    """A steady 40 N push on the held arm: the flange moves along the push by ``J k⁻¹ Jᵀ W`` (W the push as a
    wrench about the flange), before any outer loop answers. Within a factor of 2, and in that direction."""
    arm_model = ArmModel()
    arm = MujocoArm(TRUTH, arm_model, HOME_Q)
    arm.set_configured_payload(TRUTH.mass, TRUTH.com, TRUTH.inertia)
    _hold(arm, HOME_Q, 200)
    rot0, p0 = KIN.fk(arm.q)
    force = np.array([40.0, -20.0, 10.0])

    def push(_t: float, rot: np.ndarray) -> np.ndarray:
        return np.concatenate([force, np.cross(rot @ TRUTH.com, force)])

    _hold(arm, HOME_Q, 1500, push)
    assert np.abs(arm.qd).max() < 1e-4  # settled
    rot1, p1 = KIN.fk(arm.q)
    moved = np.concatenate([p1 - p0, pin.log3(rot1 @ rot0.T)])
    jac = KIN.jacobian(HOME_Q)
    wrench = np.concatenate([force, np.cross(rot0 @ TRUTH.com, force)])
    closed_form = jac @ np.diag(1.0 / arm_model.stiffness) @ jac.T @ wrench
    ratio = np.linalg.norm(moved[:3]) / np.linalg.norm(closed_form[:3])
    cosine = moved[:3] @ closed_form[:3] / (np.linalg.norm(moved[:3]) * np.linalg.norm(closed_form[:3]))
    assert 0.5 < ratio < 2.0, ratio
    assert cosine > 0.95, cosine
    assert moved[:3] @ force > 0.0  # it gives way to the push
    assert np.linalg.norm(moved[:3]) > 1e-4  # m: a visible bend (0.1 mm class at 5000 N·m/rad)


def test_a_wrong_set_payload_shows_as_tracking_error() -> None:
    """setPayload 0 kg with 7.2 kg on the flange: the servo's feed-forward misses the payload's gravity torque
    ``Δτ = Jᵀ W_g`` and the joints sag by ``k⁻¹ Δτ`` (Coulomb friction 0 here, so no dead band)."""
    arm_model = ArmModel()
    arm = MujocoArm(TRUTH, arm_model, TILTED_Q)
    _hold(arm, TILTED_Q, 1500)
    rot, _ = KIN.fk(TILTED_Q)
    w_g = gravity_wrench(TRUTH.mass, TRUTH.com, rot, GRAVITY)  # the payload's pull on the flange
    sag = KIN.jacobian(TILTED_Q).T @ w_g / arm_model.stiffness
    np.testing.assert_allclose(arm.q - TILTED_Q, sag, rtol=0.05, atol=2e-5)
    assert np.abs(sag).max() > 1e-3  # rad: a real error
    arm.set_configured_payload(TRUTH.mass, TRUTH.com, TRUTH.inertia)
    _hold(arm, TILTED_Q, 1500)
    assert np.abs(arm.q - TILTED_Q).max() < 1e-6  # the right payload removes it
