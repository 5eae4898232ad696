"""The payload switch in plain floats (``change_payload`` inside one control period): on random bodies and
orientations it must keep what a body taking on mass keeps — the pose, ``m·v`` and ``I_W·ω`` about the CoM with
``I_W = R·I·Rᵀ`` — and the body it switched to must be the one the next step and the improved push phase use.

Every expectation is worked out here with numpy from the two bodies' numbers (``R`` from pinocchio's exponential of
the pose's rotation vector), not from the model's own arithmetic."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from control.config import ControllerParams
from control.law.body import inverse_sym3
from control.law.controller import AdmittanceController
from control.law.push_phase.pipeline import PushPhasePipeline
from control.law.push_phase.settings import CompensationSettings
from control.payload import InertialParams
from trajectories.frames import GRAVITY

P = dataclasses.replace(ControllerParams(), inertial_compensation=False)
Q, QD = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0], [0.0] * 6  # away from the brake's singularities
OLD = InertialParams(7.148, [0.1228, -0.0145, -0.0142], np.diag([0.384, 0.505, 0.290]))


def _rotation(rng: np.random.Generator, max_angle: float = np.pi) -> np.ndarray:
    axis = rng.normal(size=3)
    return axis / np.linalg.norm(axis) * rng.uniform(0.0, max_angle)


def _body(rng: np.random.Generator) -> InertialParams:
    """A random physically consistent body: principal moments ``(s_y + s_z, s_x + s_z, s_x + s_y)`` of positive
    second moments ``s`` (log-uniform over 300×, so rods and plates too: condition numbers up to ~300), turned by a
    random rotation."""
    s = np.exp(rng.uniform(np.log(1e-3), np.log(0.3), size=3))
    moments = np.array([s[1] + s[2], s[0] + s[2], s[0] + s[1]])
    turn = pin.exp3(_rotation(rng))
    return InertialParams(rng.uniform(0.5, 20.0), rng.uniform(-0.15, 0.15, size=3), turn @ np.diag(moments) @ turn.T)


def _pose(rng: np.random.Generator) -> list[float]:
    return [*rng.uniform([-0.6, -0.4, 0.3], [-0.3, 0.4, 0.8]).tolist(), *_rotation(rng).tolist()]


@pytest.mark.parametrize("seed", range(60))
@pytest.mark.parametrize("improved", [False, True])
def test_random_switches_keep_the_pose_and_both_momenta(seed: int, improved: bool) -> None:
    rng = np.random.default_rng(seed)
    old, new, pose0 = _body(rng), _body(rng), _pose(rng)
    v, w = rng.uniform(-0.1, 0.1, size=3), rng.uniform(-0.3, 0.3, size=3)
    ctrl = AdmittanceController(old, dataclasses.replace(P, inertial_compensation=improved), pose0)
    ctrl.model.set_velocity(v, w)
    pose = ctrl.model.pose()
    rot = pin.exp3(np.array(pose[3:]))
    # Twice: the second switch starts from the body the first one left (its inertia, not the constructor's).
    for body in (new, _body(rng)):
        ctrl.change_payload(body)
        assert ctrl.model.pose() == pose  # bit for bit
        v2, w2 = np.array(ctrl.model.velocity), np.array(ctrl.model.angular_velocity)
        np.testing.assert_allclose(body.mass * v2, old.mass * v, rtol=0, atol=1e-15 * np.linalg.norm(old.mass * v))
        h_old = rot @ old.inertia @ rot.T @ w
        h_new = rot @ body.inertia @ rot.T @ w2
        np.testing.assert_allclose(h_new, h_old, rtol=0, atol=1e-12 * np.linalg.norm(h_old))
        # The numpy formula the switch used to evaluate: ω' = (R I' Rᵀ)⁻¹ (R I Rᵀ) ω, by LU.
        w_lu = np.linalg.solve(rot @ body.inertia @ rot.T, h_old)
        np.testing.assert_allclose(w2, w_lu, rtol=0, atol=1e-12 * np.linalg.norm(w_lu))


@pytest.mark.parametrize("seed", range(20))
def test_the_next_step_runs_the_new_body(seed: int) -> None:
    """From rest a wrench ``[F, τ_TCP]`` gives, in one step (Eqs. 10–15 with ``v = ω = 0``, no brake):
    ``v = λ_t·dt·F/m'`` and ``ω = λ_r·dt·I_W'⁻¹·(τ − (R c') × F)``: the new mass, CoM and inverse inertia."""
    rng = np.random.default_rng(100 + seed)
    new, pose0 = _body(rng), _pose(rng)
    ctrl = AdmittanceController(_body(rng), P, pose0)
    ctrl.model.set_velocity(rng.uniform(-0.1, 0.1, size=3), rng.uniform(-0.3, 0.3, size=3))
    ctrl.change_payload(new)
    model = ctrl.model
    model.set_velocity([0.0] * 3, [0.0] * 3)
    rot = pin.exp3(np.array(model.pose()[3:]))
    force = rng.uniform(-5.0, 5.0, size=3)
    i_w = rot @ new.inertia @ rot.T
    # A torque about the CoM that turns the body by ~0.1 rad/s in a step (inside the 0.5 rad/s limit).
    tau_com = i_w @ _rotation(rng, 0.1) / (P.dt * P.rotational_decay)
    tau_tcp = tau_com + np.cross(rot @ new.com, force)
    model.step([*force.tolist(), *tau_tcp.tolist()])
    np.testing.assert_allclose(model.velocity, P.translational_decay * P.dt * force / new.mass, rtol=1e-13, atol=0)
    w_expected = P.rotational_decay * P.dt * np.linalg.solve(i_w, tau_com)
    np.testing.assert_allclose(model.angular_velocity, w_expected, rtol=0, atol=1e-12 * np.linalg.norm(w_expected))


@pytest.mark.parametrize("seed", range(10))
def test_the_improved_push_phases_compensator_sees_the_new_body(seed: int) -> None:
    """With the commanded source the compensator adds, two steps on, the new body's reaction to the model's motion
    between them (docs/how-it-works/push-phase.md): ``[m' a_c, (R c') × m' a_c + I_W' α + ω × I_W' ω]`` with
    ``a = Δv/dt``, ``α = Δω/dt``, ``ω`` the newer, ``a_c = a + α × c_w + ω × (ω × c_w)``, ``c_w = R c'``."""
    rng = np.random.default_rng(200 + seed)
    new, pose0 = _body(rng), _pose(rng)
    params = dataclasses.replace(P, inertial_compensation=True)
    settings = CompensationSettings.from_params(params, source="commanded", gain=1.0, residual_drag=0.0)
    # The commanded source at full gain is outside the stability region (docs/how-it-works/push-phase.md); two steps are not.
    pipeline = PushPhasePipeline(OLD, params, settings=settings, check=False)
    ctrl = AdmittanceController(OLD, params, pose0, push_phase=pipeline)
    ctrl.model.set_velocity(rng.uniform(-0.05, 0.05, size=3), rng.uniform(-0.2, 0.2, size=3))
    ctrl.change_payload(new)
    assert ctrl.push_phase.physical is new and ctrl.push_phase.compensator.physical is new
    reading = rng.uniform(-8.0, 8.0, size=6).tolist()  # a push: the model accelerates under it
    v0, w0 = np.array(ctrl.model.velocity), np.array(ctrl.model.angular_velocity)
    ctrl.step(reading, Q, QD)
    v1, w1 = np.array(ctrl.model.velocity), np.array(ctrl.model.angular_velocity)
    rot = pin.exp3(np.array(ctrl.model.pose()[3:]))
    ctrl.step(reading, Q, QD)
    a, alpha = (v1 - v0) / P.dt, (w1 - w0) / P.dt
    c_w = rot @ new.com
    a_c = a + np.cross(alpha, c_w) + np.cross(w1, np.cross(w1, c_w))
    i_w = rot @ new.inertia @ rot.T
    f = new.mass * a_c
    expected = np.concatenate([f, np.cross(c_w, f) + i_w @ alpha + np.cross(w1, i_w @ w1)])
    np.testing.assert_allclose(ctrl.push_phase.last_compensation, expected, rtol=0,
                               atol=1e-9 * np.linalg.norm(expected))


@pytest.mark.parametrize("seed", range(5))
def test_after_the_switch_a_push_through_the_new_com_turns_nothing(seed: int) -> None:
    """Improved mode conditions the torque about the CoM it was given: a force through the new CoM, on top of the
    new body's extra weight (which the switch takes out of the reading), leaves ``ω`` at zero."""
    rng = np.random.default_rng(300 + seed)
    shape = _body(rng)
    com = rng.choice([-1.0, 1.0], size=3) * rng.uniform(0.08, 0.15, size=3)
    part = InertialParams(3.0, com, shape.inertia)
    new = InertialParams.from_vector(OLD.to_vector() + part.to_vector())
    pose0 = _pose(rng)
    ctrl = AdmittanceController(OLD, dataclasses.replace(P, inertial_compensation=True), pose0)
    ctrl.change_payload(new)
    # Across the CoM's shift: about the old CoM this force has a torque well above the deadband, so the test sees
    # which CoM the torque is conditioned about.
    shift = pin.exp3(np.array(pose0[3:])) @ (new.com - OLD.com)
    direction = np.cross(shift, rng.normal(size=3))
    force = 15.0 * direction / np.linalg.norm(direction)
    assert np.abs(np.cross(shift, force)).max() > 2.0 * P.torque_deadband
    for _ in range(60):
        rot = pin.exp3(np.array(ctrl.model.pose()[3:]))
        weight = part.mass * np.asarray(GRAVITY)
        reading = np.concatenate([weight + force,
                                  np.cross(rot @ part.com, weight) + np.cross(rot @ new.com, force)])
        ctrl.step(reading.tolist(), Q, QD)
    assert np.linalg.norm(ctrl.model.velocity) > 0.01  # it was pushed
    assert np.linalg.norm(ctrl.model.angular_velocity) < 1e-9


def test_inverse_sym3_inverts_and_refuses_a_singular_matrix() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        m = _body(rng).inertia
        inv = np.array(inverse_sym3(m.ravel().tolist())).reshape(3, 3)
        np.testing.assert_allclose(m @ inv, np.eye(3), rtol=0, atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        inverse_sym3([1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0])
    with pytest.raises(np.linalg.LinAlgError):
        inverse_sym3([1.0, 0.0, 0.0, 0.0, float("nan"), 0.0, 0.0, 0.0, 1.0])


def test_a_singular_body_is_refused_and_changes_nothing() -> None:
    ctrl = AdmittanceController(OLD, P, _pose(np.random.default_rng(1)))
    ctrl.model.set_velocity([0.05, 0.0, 0.0], [0.0, 0.1, 0.0])
    state = (ctrl.model.pose(), ctrl.model.velocity, ctrl.model.angular_velocity)
    flat = InertialParams(3.0, [0.0, 0.0, 0.0], [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(ValueError):  # numpy.linalg.LinAlgError, as numpy's solve raised
        ctrl.change_payload(flat)
    assert (ctrl.model.pose(), ctrl.model.velocity, ctrl.model.angular_velocity) == state
    assert ctrl.model.payload is OLD and ctrl.payload is OLD


def test_a_body_given_as_plain_numbers_is_made_an_inertial_params() -> None:
    """Callers other than the online identification may pass anything with ``mass``, ``com``, ``inertia`` (here
    the three diagonal moments): it becomes an InertialParams, as before the switch was made cheap."""
    ctrl = AdmittanceController(OLD, P, _pose(np.random.default_rng(2)))
    ctrl.model.set_velocity([0.05, 0.0, 0.0], [0.0, 0.0, 0.0])
    plain = SimpleNamespace(mass=9.0, com=[0.1, 0.0, -0.01], inertia=[0.4, 0.5, 0.3])
    ctrl.change_payload(plain)  # type: ignore[arg-type]
    assert isinstance(ctrl.model.payload, InertialParams) and ctrl.payload is ctrl.model.payload
    np.testing.assert_array_equal(ctrl.payload.inertia, np.diag([0.4, 0.5, 0.3]))
    assert ctrl.model.velocity[0] == pytest.approx(0.05 * OLD.mass / 9.0, rel=1e-15)
