"""Taking a new payload estimate in the admittance law: no jump in the pose, momentum conserved, and the
new body's extra weight no longer read as a push."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from control.config import ControllerParams
from control.law.body import FloatingBodyModel
from control.law.controller import AdmittanceController
from control.payload import InertialParams, combined_body
from trajectories.frames import GRAVITY

OLD = InertialParams(7.148, [0.1228, -0.0145, -0.0142], np.diag([0.384, 0.505, 0.290]))
PART = InertialParams(2.0, [0.10, 0.08, -0.06], np.diag([0.0033, 0.0033, 0.0033]))
NEW = combined_body(OLD, PART)
POSE0 = [-0.493, -0.174, 0.644, 2.2214, 2.2214, 0.0]  # tool down
P = dataclasses.replace(ControllerParams(), inertial_compensation=False)


@pytest.mark.parametrize("improved", [False, True])
def test_the_switch_keeps_the_pose_and_the_momentum(improved: bool) -> None:
    params = dataclasses.replace(P, inertial_compensation=improved)
    ctrl = AdmittanceController(OLD, params, POSE0)
    model = ctrl.model
    model.set_velocity([0.08, -0.03, 0.01], [0.05, -0.12, 0.2])
    for _ in range(10):
        model.step((0.0,) * 6)
    pose, v, w = model.pose(), np.array(model.velocity), np.array(model.angular_velocity)
    rot = pin.exp3(np.array(pose[3:]))
    ctrl.change_payload(NEW)
    assert model.pose() == pose  # bit for bit: no jump in the commanded pose
    v2, w2 = np.array(model.velocity), np.array(model.angular_velocity)
    # Linear momentum m·v and angular momentum about the CoM R I Rᵀ ω, worked out from the two bodies' numbers.
    assert np.allclose(NEW.mass * v2, OLD.mass * v, rtol=0, atol=1e-15)
    assert np.allclose(rot @ NEW.inertia @ rot.T @ w2, rot @ OLD.inertia @ rot.T @ w, rtol=0, atol=1e-14)
    assert np.linalg.norm(v2) < np.linalg.norm(v)  # heavier: slower
    # One step later the pose has moved by the new velocity, damped by the new mass (Eqs. 10–11, no force).
    model.step((0.0,) * 6)
    v_next = v2 * (1.0 - P.translational_damping * P.dt / NEW.mass) * P.translational_decay
    assert np.allclose(np.array(model.pose()[:3]) - np.array(pose[:3]), v_next * P.dt, rtol=0, atol=1e-15)


def _part_weight(rot: np.ndarray) -> list[float]:
    """The part's static reading, world axes about the TCP: ``[m g, (R c) × m g]`` (closed form)."""
    f = PART.mass * np.asarray(GRAVITY)
    return np.concatenate([f, np.cross(rot @ PART.com, f)]).tolist()


@pytest.mark.parametrize("improved", [False, True])
def test_after_the_switch_the_parts_weight_is_not_a_push(improved: bool) -> None:
    """The bias was calibrated with the old body; the part then hangs on the sensor. Without the switch its weight
    (19.6 N) drives the body down; with the switch to the combined body the body stays at rest."""
    params = dataclasses.replace(P, inertial_compensation=improved)
    rot = pin.exp3(np.array(POSE0[3:]))
    reading = _part_weight(rot)  # what the bias-corrected sensor reads once the part is on
    q, qd = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0], [0.0] * 6
    stays = AdmittanceController(OLD, params, POSE0)
    stays.change_payload(NEW)
    falls = AdmittanceController(OLD, params, POSE0)
    for _ in range(125):
        r_stays = stays.step(reading, q, qd)
        r_falls = falls.step(reading, q, qd)
    assert max(abs(x) for x in r_stays.velocity) < 1e-9 and max(abs(x) for x in r_stays.unbiased) < 1e-9
    assert r_falls.velocity[2] < -0.05  # m/s after 1 s: the weight was taken for a push


def test_without_a_switch_the_law_is_untouched() -> None:
    """The gravity correction exists only after change_payload: before it the unbiased reading is w − bias exactly."""
    ctrl = AdmittanceController(OLD, P, POSE0, bias=[0.5, -0.2, 1.0, 0.01, 0.02, -0.03])
    w = [3.0, -1.0, 2.0, 0.3, -0.2, 0.1]
    r = ctrl.step(w, [0.0] * 6, [0.0] * 6)
    assert r.unbiased == (3.0 - 0.5, -1.0 + 0.2, 2.0 - 1.0, 0.3 - 0.01, -0.2 - 0.02, 0.1 + 0.03)
    assert isinstance(FloatingBodyModel(OLD, P, POSE0).payload, InertialParams)


def test_the_switch_can_take_back_the_motion_a_misread_weight_gave() -> None:
    """With the motion before the change's onset given, that motion's momentum is what carries over (the pose the
    body moved meanwhile stays: no jump)."""
    ctrl = AdmittanceController(OLD, P, POSE0)
    ctrl.model.set_velocity([0.0, 0.0, -0.15], [0.0, 0.0, 0.0])  # what 1 s of a part's weight did
    pose = ctrl.model.pose()
    before_v, before_w = (0.04, 0.0, 0.0), (0.0, 0.0, 0.02)
    ctrl.change_payload(NEW, before_v, before_w)
    assert ctrl.model.pose() == pose
    assert np.allclose(NEW.mass * np.array(ctrl.model.velocity), OLD.mass * np.array(before_v), rtol=0, atol=1e-15)
    rot = pin.exp3(np.array(pose[3:]))
    assert np.allclose(rot @ NEW.inertia @ rot.T @ np.array(ctrl.model.angular_velocity),
                       rot @ OLD.inertia @ rot.T @ np.array(before_w), rtol=0, atol=1e-15)


def test_correcting_a_wrong_configured_mass_is_not_read_as_a_push() -> None:
    """The config said OLD but the body on the sensor at the bias calibration was NEW all along: the bias then
    holds NEW's extra weight at the rest orientation R₀, and the unbiased reading at R₀ is zero. Switching to NEW with
    ``first_body`` = NEW subtracts nothing at R₀ (the body stays at rest); at another orientation R it subtracts
    the closed form ``[Δm g, (R Δh) × g] − [Δm g, (R₀ Δh) × g]``, Δ = NEW − OLD. Without ``first_body`` the whole
    weight difference is subtracted and the body sinks."""
    q, qd = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0], [0.0] * 6
    first = (NEW.mass, *NEW.com.tolist())
    told = AdmittanceController(OLD, P, POSE0)
    told.change_payload(NEW, first_body=first)
    untold = AdmittanceController(OLD, P, POSE0)
    untold.change_payload(NEW)
    zero = [0.0] * 6
    for _ in range(125):
        r_told = told.step(zero, q, qd)
        r_untold = untold.step(zero, q, qd)
    assert max(abs(x) for x in r_told.unbiased) < 1e-12 and max(abs(x) for x in r_told.velocity) < 1e-12
    assert r_untold.velocity[2] > 0.05  # m/s up: the extra 19.6 N subtracted from a reading that never had it

    tilted = AdmittanceController(OLD, P, POSE0)  # the bias taken at R₀ …
    rot0 = pin.exp3(np.array(POSE0[3:]))
    tilt = pin.exp3(np.array([0.3, -0.2, 0.1]))
    tilted.model.reset(POSE0[:3] + pin.log3(tilt @ rot0).tolist())  # … the body now at R
    tilted.change_payload(NEW, first_body=first)
    r = tilted.step(zero, q, qd)
    rot = tilt @ rot0
    dm, dh = NEW.mass - OLD.mass, NEW.mass * NEW.com - OLD.mass * OLD.com
    g = np.asarray(GRAVITY)
    expected = -(np.concatenate([dm * g, np.cross(rot @ dh, g)]) - np.concatenate([dm * g, np.cross(rot0 @ dh, g)]))
    assert np.allclose(r.unbiased, expected, rtol=0, atol=1e-12)
