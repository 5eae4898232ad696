"""The sensor and servo terms that bring the simulator closer to the UR10e, against closed forms.

* Resonance bursts ``A·u·exp(−t/τ)·sin(2π f t)`` start on a tick and are sampled every ``h``: on one axis the
  largest sample is ``A·|u_i|·c`` with ``c = max_k exp(−k h/τ)·|sin(2π f k h)|``; over many bursts ``|u_i|`` comes
  close to 1. The preset's ``A·c + 3σ`` is sized so the 125 Hz log swings about ±5 N, the paper's raw swing.
* Joint-borne artefacts (crosstalk, gravity offset, ripple) read as forces acting at ``lever_arm``: their torque
  is ``r × f`` exactly; the ripple is ``A·sin(2π n q_j)``, constant while the joint is still.
* The plant's link masses against the nominal ones the servo's feed-forward uses: held at ``q_r``, the joints sag
  by ``k⁻¹ (g_true(q) − g_nominal(q))`` (gravity torques by pinocchio on two models, k the joint stiffness).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from configs import SCENARIO_DIR
from control.config import ArmModel, SensorArtefactParams, load_scenario
from control.payload import InertialParams
from control.robot.sim.mujoco_arm import MujocoArm
from control.robot.sim.sensor_artefacts import SensorArtefacts
from trajectories.ur10e import build_model

H = 0.002
PRESET = load_scenario(SCENARIO_DIR / "paper_hardware_push_y.yaml")


def _burst_peak_factor(p: SensorArtefactParams) -> float:
    k = np.arange(int(10 * p.resonance_decay_s / H) + 1)
    return float(np.max(np.exp(-k * H / p.resonance_decay_s) * np.abs(np.sin(2 * math.pi * p.resonance_frequency_hz * k * H))))


def test_burst_swing_reaches_its_closed_form_and_never_exceeds_it() -> None:
    a = PRESET.sensor.artefacts
    only_bursts = SensorArtefactParams(resonance_force=a.resonance_force, resonance_torque=a.resonance_torque,
                                       resonance_rate_hz=a.resonance_rate_hz, resonance_frequency_hz=a.resonance_frequency_hz,
                                       resonance_decay_s=a.resonance_decay_s)
    art = SensorArtefacts(only_bursts, H, np.random.default_rng(4))
    peak = np.zeros(6)
    n = int(60.0 / H)
    for k in range(n):
        art.advance(k * H, np.zeros(6))
        peak = np.maximum(peak, np.abs(art.error(np.zeros(6), np.array([0.0, 0.0, -1.0]))))
    bound = _burst_peak_factor(only_bursts) * np.array([a.resonance_force] * 3 + [a.resonance_torque] * 3)
    # overlapping bursts may add; none overlap enough to pass 1.5× at this rate
    assert np.all(peak <= 1.5 * bound) and np.all(peak >= 0.8 * bound), (peak, bound)
    # the paper's ±5 N raw swing is of its 125 Hz log, which samples a burst below its sensor-rate peak c·A
    assert 5.0 <= bound[0] + 3.0 * PRESET.sensor.force_noise_std <= 6.5


def test_joint_borne_artefacts_carry_the_torque_of_their_lever_arm() -> None:
    coulomb = np.zeros((6, 6))
    coulomb[0, 0], coulomb[1, 1] = 1.6, -0.9  # Fx from joint 1, Fy from joint 2
    gravity = np.zeros((6, 3))
    gravity[2, 2] = 0.4
    lever = np.array([0.02, -0.05, -0.2])
    params = SensorArtefactParams(crosstalk_coulomb=coulomb, crosstalk_velocity_tolerance=0.0, gravity_offset=gravity,
                                  ripple_terms=((0, 0, 0.8, 16.0),), lever_arm=lever)
    art = SensorArtefacts(params, H, np.random.default_rng(0))
    art.advance(0.0, np.zeros(6))
    q = np.array([0.3, -1.0, 1.8, -4.2, -1.5, -2.9])
    qd = np.array([0.05, -0.02, 0.0, 0.0, 0.0, 0.0])
    e = art.error(qd, np.array([0.0, 0.0, -1.0]), q=q)
    force = np.array([1.6 + 0.8 * math.sin(2 * math.pi * 16.0 * 0.3), 0.9, -0.4])
    np.testing.assert_allclose(e[:3], force, atol=1e-12)
    np.testing.assert_allclose(e[3:], np.cross(lever, force), atol=1e-12)
    # a still joint: the ripple is a constant offset (the zeroing takes it); turning, it changes with q
    assert art.error(np.zeros(6), np.array([0.0, 0.0, -1.0]), q=q)[0] == pytest.approx(0.8 * math.sin(2 * math.pi * 4.8))


def test_the_plants_link_masses_against_the_nominal_feed_forward_sag_as_the_closed_form_says() -> None:
    truth = PRESET.arm.link_masses
    assert truth is not None
    joints = replace(ArmModel(), link_masses=truth)
    payload = InertialParams(7.148, np.array([0.1228, -0.0145, -0.0142]), np.diag([0.384, 0.505, 0.290]))
    q_r = PRESET.initial_q
    arm = MujocoArm(payload, joints, q_r)
    arm.set_configured_payload(payload.mass, payload.com, payload.inertia)
    for _ in range(1500):
        arm.step(q_r, np.zeros(6), np.zeros(6))
    nominal = build_model(payload.mass, payload.com, payload.inertia)
    plant = build_model(payload.mass, payload.com, payload.inertia)
    base = build_model()
    for j in range(1, 7):  # scale the arm's own link (the payload sits on link 6 of both models)
        link = base.inertias[j]
        scale = float(truth[j - 1]) / link.mass
        plant.inertias[j] = plant.inertias[j] - link + pin.Inertia(link.mass * scale, link.lever, link.inertia * scale)
    g = lambda m, q: pin.computeGeneralizedGravity(m, m.createData(), q)  # noqa: E731
    sag = (g(nominal, q_r) - g(plant, q_r)) / joints.stiffness
    np.testing.assert_allclose(arm.q - q_r, sag, rtol=0.05, atol=1e-5)  # second order: g changes with the sag
    assert np.abs(sag).max() > 1e-4  # rad: the two published mass sets differ by a visible error
