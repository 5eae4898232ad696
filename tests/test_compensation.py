"""Inertial-reaction compensation against closed forms and independent physics.

The reaction of the mock-up is checked against a body made of point masses (Newton's law per particle, nothing
shared with the code's rigid-body formula) and against ``control.payload.sensor_wrench``; the loop analysis against
the closed-form poles of its decoupled parts and the physical over-compensation bound.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from control.law.push_phase.compensator import InertialCompensator, wrench_about_com, wrench_about_tcp
from control.law.push_phase.gate import ImpulseGate
from control.law.push_phase.pipeline import PushPhasePipeline
from control.law.push_phase.settings import CompensationSettings, CompensationSettingsError
from control.law.push_phase.stability import (
    LoopChannel,
    ServoModel,
    check_compensation_settings,
    closed_loop_matrix,
    simulate_loop,
    spectral_radius,
)
from control.config import ConfigError, ControllerParams
from control.payload import InertialParams, gravity_wrench, inertial_reaction, sensor_wrench
from trajectories.frames import rotvec_to_matrix

P = ControllerParams()
DT = 1.0 / 125.0
TABLE1 = InertialParams(7.148, np.array([0.1228, -0.0145, -0.0142]), np.diag([0.384, 0.505, 0.290]))


def point_mass_body(mass: float, com: np.ndarray, arms: tuple[float, float, float]):
    """Six equal point masses at CoM ± arm along each {T} axis: a rigid body with a diagonal inertia.

    Inertia about the CoM of a pair of masses m/6 at ±d on x: Iyy, Izz += 2·(m/6)·d², Ixx += 0.
    """
    pts, ms = [], []
    for axis, d in enumerate(arms):
        for sign in (1.0, -1.0):
            p = com.copy()
            p[axis] += sign * d
            pts.append(p)
            ms.append(mass / 6.0)
    dx, dy, dz = arms
    k = 2.0 * mass / 6.0
    inertia = np.diag([k * (dy**2 + dz**2), k * (dx**2 + dz**2), k * (dx**2 + dy**2)])
    return np.array(pts), np.array(ms), InertialParams(mass, com, inertia)


def particle_reaction(pts_t, ms, rot, a_o, omega, alpha):
    """Σ over particles of [m_i a_i, r_i × m_i a_i], r_i = R p_i, a_i = a_o + α × r_i + ω × (ω × r_i)."""
    f = np.zeros(3)
    tau = np.zeros(3)
    for p, m in zip(pts_t, ms):
        r = rot @ p
        a = a_o + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))
        f += m * a
        tau += np.cross(r, m * a)
    return np.concatenate([f, tau])


def test_pure_translation_gives_back_the_external_force_exactly():
    # Sensor with the UR payload configured to the mock-up: F_read = F_ext − m a, τ_read = τ_ext − c_w × m a.
    rot = rotvec_to_matrix([0.3, -1.2, 2.0])
    a = np.array([0.7, -0.4, 1.1])
    ext = np.array([12.0, -3.0, 5.0, 0.4, 0.9, -0.3])
    c_w = rot @ TABLE1.com
    read = ext - np.concatenate([TABLE1.mass * a, np.cross(c_w, TABLE1.mass * a)])
    comp = inertial_reaction(TABLE1, rot, a, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(read + comp, ext, rtol=0, atol=1e-13)


def test_reaction_equals_the_sum_over_particles():
    pts, ms, body = point_mass_body(6.0, np.array([0.11, -0.02, 0.03]), (0.15, 0.08, 0.2))
    rng = np.random.default_rng(4)
    for _ in range(20):
        rot = rotvec_to_matrix(rng.normal(size=3))
        a_o, omega, alpha = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 3
        np.testing.assert_allclose(inertial_reaction(body, rot, a_o, omega, alpha),
                                   particle_reaction(pts, ms, rot, a_o, omega, alpha), rtol=0, atol=1e-12)


def test_compensated_reading_is_the_external_wrench_with_the_urs_gravity_removal():
    # The reading as the simulator forms it: sensor_wrench(...) − gravity_wrench(configured payload).
    rng = np.random.default_rng(5)
    for _ in range(10):
        rot = rotvec_to_matrix(rng.normal(size=3))
        a_o, omega, alpha = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        ext = rng.normal(size=6) * 5
        read = sensor_wrench(TABLE1, rot, a_o, omega, alpha, ext) - gravity_wrench(TABLE1.mass, TABLE1.com, rot)
        np.testing.assert_allclose(read + inertial_reaction(TABLE1, rot, a_o, omega, alpha), ext, atol=1e-12)


def test_eq13_with_the_compensated_wrench_is_the_external_torque_about_the_com():
    rot = rotvec_to_matrix([1.0, 0.2, -0.4])
    a_o, omega, alpha = np.array([0.5, 0.1, -0.3]), np.array([0.2, -0.3, 0.1]), np.array([1.0, 2.0, -1.5])
    c_w = rot @ TABLE1.com
    f_ext = np.array([10.0, 0.0, -4.0])
    tau_com_ext = np.array([0.3, -0.2, 0.5])
    ext = np.concatenate([f_ext, tau_com_ext + np.cross(c_w, f_ext)])  # about the TCP
    read = sensor_wrench(TABLE1, rot, a_o, omega, alpha, ext) - gravity_wrench(TABLE1.mass, TABLE1.com, rot)
    comp = inertial_reaction(TABLE1, rot, a_o, omega, alpha)
    full = read + comp
    np.testing.assert_allclose(full[3:] - np.cross(c_w, full[:3]), tau_com_ext, atol=1e-12)  # Eq. 13 right
    # Compensating the force alone makes Eq. 13 subtract c_w × m a_c once more (the trap the docs describe).
    force_only = read + np.concatenate([comp[:3], np.zeros(3)])
    a_c = a_o + np.cross(alpha, c_w) + np.cross(omega, np.cross(omega, c_w))
    i_w = rot @ TABLE1.inertia @ rot.T
    wrong = tau_com_ext - np.cross(c_w, TABLE1.mass * a_c) - (i_w @ alpha + np.cross(omega, i_w @ omega))
    np.testing.assert_allclose(force_only[3:] - np.cross(c_w, force_only[:3]), wrong, atol=1e-12)


def test_wrench_transfer_round_trip():
    c = (0.1, -0.2, 0.05)
    w = (3.0, -1.0, 2.0, 0.1, 0.2, -0.3)
    com = wrench_about_com(w, c)
    # τ_CoM = τ − c × F, by hand: c × F = (−0.2·2 − 0.05·(−1), 0.05·3 − 0.1·2, 0.1·(−1) − (−0.2)·3) = (−0.35, −0.05, 0.5)
    assert com == pytest.approx((3.0, -1.0, 2.0, 0.45, 0.25, -0.8), abs=1e-15)
    assert wrench_about_tcp(com, c) == pytest.approx(w, abs=1e-15)


def test_commanded_estimate_is_one_step_behind():
    comp = InertialCompensator(InertialParams(2.0, np.zeros(3), np.eye(3) * 0.1), DT, CompensationSettings(source="commanded"))
    comp.wrench(np.eye(3), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    w = comp.wrench(np.eye(3), (0.01, 0.0, 0.0), (0.0, 0.0, 0.0))  # v went 0 → 0.01 m/s in one step: a = 1.25 m/s²
    assert w[0] == pytest.approx(2.0 * 0.01 / DT, rel=1e-12)


# --------------------------------------------------------------------------------------------- the gate


def gate_feed(samples, n_conf=8, db=2.5):
    """Counters as Eq. 8 on the x force only; returns the gate's output."""
    gate = ImpulseGate(n_conf)
    c = 0
    out = []
    for x in samples:
        c = min(c + 1, n_conf) if abs(x) >= db else max(c - 2, 0)
        out.append(gate.update((x, 0, 0, 0, 0, 0), c, 0, c == n_conf, False)[0])
    return np.array(out)


def test_gate_passes_a_whole_push_and_no_spike():
    push = np.concatenate([np.zeros(20), np.linspace(0.5, 9.0, 6), np.full(30, 9.0), np.linspace(9.0, 3.0, 4), np.zeros(30)])
    out = gate_feed(push)
    rise = 8  # lookback window before the counter first rose: the sub-deadband 0.5 … 2.2 N ramp is in it
    # Everything from the lookback through the last confirmed sample passes; Eq. 8 would drop the first 8 samples.
    last_confirmed = 20 + 6 + 30 + 4 - 1
    assert out.sum() == pytest.approx(push[:last_confirmed + 1].sum(), abs=1e-12)
    assert rise > 0
    spike = np.concatenate([np.zeros(10), np.full(3, 40.0), np.zeros(20)])
    assert np.all(gate_feed(spike) == 0.0)


def test_pipeline_ema_preserves_the_impulse_through_the_speed_switch():
    params = ControllerParams(force_deadband=0.0, torque_deadband=0.0, confirmation_steps=1)
    pipe = PushPhasePipeline(TABLE1, params, settings=CompensationSettings(gain=0.0, source="commanded"), check=False)
    cond = pipe.conditioner
    total_in, total_out = 0.0, 0.0
    for k in range(2000):
        f = 5.0 if 10 <= k < 60 else 0.0
        speed = 0.0 if k < 30 else 0.1  # switch 1.5·α0 → 0.4·α0 in mid-push
        total_in += f
        total_out += cond.step((f, 0, 0, 0, 0, 0), speed)[5][0]
    assert total_out == pytest.approx(total_in, rel=1e-9)


# ------------------------------------------------------------------------------------------ the loop analysis


def test_uncoupled_loop_poles_are_the_ema_and_the_model():
    # With no physical mass on the sensor the loop falls apart into EMA, model and servo: poles 1 − α, λ(1 − b dt/m).
    alpha = 0.09
    ch = LoopChannel(7.148, 0.0, 0.0, 3.0, 0.9998, alpha)
    eig = np.linalg.eigvals(closed_loop_matrix(ch, CompensationSettings(gain=0.0), ServoModel.from_params(P), DT))
    for pole in (1.0 - alpha, 0.9998 * (1.0 - 3.0 * DT / 7.148)):
        assert np.min(np.abs(eig - pole)) < 1e-12


def test_linear_loop_steady_speed_closed_form():
    # Constant force: at steady state the robot does not accelerate, so the compensation drops out:
    # v = λ (v (1 − b dt/m) + dt F/m)  ⇒  v = λ dt F/m / (1 − λ (1 − b dt/m)).
    # (With the target ramped over the period: a held target makes the robot jerk within each period, and the
    # sampled reaction then has a velocity-proportional part, docs/how-it-works/push-phase.md.)
    ch = LoopChannel(7.148, 7.148, 7.148, 3.0, 0.9998, 0.09)
    v, _ = simulate_loop(ch, CompensationSettings(gain=1.0), ServoModel.from_params(P, hold=False), DT,
                         np.full(8000, 5.0))
    lam, k = 0.9998, 1.0 - 3.0 * DT / 7.148
    assert v[-1] == pytest.approx(lam * DT * 5.0 / 7.148 / (1.0 - lam * k), rel=1e-6)


def test_linear_loop_takes_up_the_predicted_share_of_a_push():
    # Free body (b = 0, λ = 1), virtual = physical mass, servo ramping the target: the paper's loop ends at
    # m_v v = J·m_v/(m_v + m_p) = J/2; full compensation gives m_v v = J.
    m = 7.148
    f = np.where(np.arange(400) < 30, 9.0, 0.0)
    impulse = f.sum() * DT
    servo = ServoModel.from_params(P, hold=False)
    ch = LoopChannel(m, m, m, 0.0, 1.0, 0.09)
    v_paper, _ = simulate_loop(ch, CompensationSettings(gain=0.0), servo, DT, f)
    v_comp, _ = simulate_loop(ch, CompensationSettings(gain=1.0, source="measured"), servo, DT, f)
    assert m * v_paper[-1] / impulse == pytest.approx(m / (m + m), abs=0.005)
    assert m * v_comp[-1] / impulse == pytest.approx(1.0, abs=0.005)


def test_over_compensation_beyond_the_total_mass_is_unstable():
    # g·m̂ > m_v + m_p: negative effective mass at DC, a pole outside the unit circle whatever the servo.
    ch = LoopChannel(3.0, 7.0, 7.0, 3.0, 0.9998, 0.09)  # m_v + m_p = 10 < 1.6·7 = 11.2
    assert spectral_radius(ch, CompensationSettings(gain=1.6, source="commanded"), ServoModel.from_params(P), DT) > 1.0


def test_the_check_accepts_the_defaults_and_refuses_outside_the_region():
    report = check_compensation_settings(P, TABLE1)
    assert report.stable
    check_compensation_settings(P.at_rate(500.0), TABLE1)
    light = InertialParams(TABLE1.mass * 0.1, TABLE1.com, TABLE1.inertia * 0.1)  # emulate a body 10× lighter
    with pytest.raises(CompensationSettingsError) as info:
        check_compensation_settings(P, light, TABLE1)
    assert isinstance(info.value, ConfigError) and "stability region" in str(info.value)
    check_compensation_settings(P, light, TABLE1, settings=CompensationSettings(gain=0.75))  # 3/4 of it: inside
    # The same refusal when the improved pipeline is built for such a body.
    with pytest.raises(CompensationSettingsError):
        PushPhasePipeline(light, ControllerParams(inertial_compensation=True), physical=TABLE1)
    # … and there the linear loop with the mass over-estimated by 25 % diverges; at the defaults it
    # settles.
    servo = ServoModel.from_params(P)
    f = np.where(np.arange(6000) < 30, 5.0, 0.0)
    bad = LoopChannel(light.mass, TABLE1.mass, TABLE1.mass, 3.0, 0.9998, 0.09)
    good = LoopChannel(TABLE1.mass, TABLE1.mass, TABLE1.mass, 3.0, 0.9998, 0.09)
    v_bad = np.abs(simulate_loop(bad, CompensationSettings(gain=1.25), servo, DT, f)[0])
    assert v_bad[-1] > 100.0 * v_bad[:200].max()  # growing, |z| ≈ 1.001 per step
    v_good = np.abs(simulate_loop(good, CompensationSettings(), servo, DT, f)[0])
    assert v_good[-1] < 1e-3 * v_good[:200].max()
    assert math.isfinite(report.worst)
