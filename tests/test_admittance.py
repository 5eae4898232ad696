"""The admittance pipeline (Section 2.3) against its equations, with numbers worked out by hand.

Every expected value here is computed from the paper's formulas (Table 1 parameters), not from the code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from control.law.body import FloatingBodyModel, quat_to_matrix, quat_to_rotvec, rotvec_to_quat
from control.law.brake import brake_factor
from control.law.conditioner import WrenchConditioner, calibrate_bias
from control.law.controller import AdmittanceController, replay_controller, replay_model
from control.law.errors import BiasCalibrationError
from control.law.step import StepResult
from control.config import ControllerParams
from control.logs import LogWriter, read_log
from control.payload import InertialParams
from trajectories import frames
from trajectories.ur10e import HOME_Q

P = ControllerParams()  # Table 1 at 125 Hz
DT = 1.0 / 125.0
M = 7.148
COM = (0.1228, -0.0145, -0.0142)
IB = (0.384, 0.505, 0.290)
PAYLOAD = InertialParams(M, np.array(COM), np.diag(IB))
IDENTITY_POSE = (0.5, -0.2, 0.6, 0.0, 0.0, 0.0)
HOME_POSE = (-0.4933204823827315, -0.17415, 0.6439480637260788, 2.221441469079183, 2.221441469079183, 0.0)


def model(pose=IDENTITY_POSE, params=P, payload=PAYLOAD) -> FloatingBodyModel:
    return FloatingBodyModel(payload, params, pose)


# ------------------------------------------------------------------------------------------------------- bias


def test_bias_is_the_mean_at_rest():
    rng = np.random.default_rng(1)
    true_bias = np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])
    samples = true_bias + rng.normal(size=(500, 6)) * [0.3, 0.3, 0.3, 0.02, 0.02, 0.02]
    est = calibrate_bias(samples, P)
    assert est.samples == 500 and est.rejected == 0
    np.testing.assert_allclose(est.bias, samples.mean(axis=0), rtol=0, atol=1e-12)
    # 500 samples of σ = 0.3 N: the mean is within 4σ/√500 = 0.054 N of the truth.
    np.testing.assert_allclose(est.bias[:3], true_bias[:3], atol=0.054)


def test_bias_refuses_a_push():
    samples = np.zeros((500, 6))
    samples[:, 0] = np.linspace(0.0, 10.0, 500)  # someone leaning on the mock-up: std 10/√12 = 2.9 N
    with pytest.raises(BiasCalibrationError, match="touching"):
        calibrate_bias(samples, P)
    samples = np.zeros((500, 6))
    samples[:, 5] = np.linspace(0.0, 0.5, 500)  # torque std 0.144 N·m > 0.05
    with pytest.raises(BiasCalibrationError, match="torque std"):
        WrenchConditioner(P).calibrate_bias(samples)


def test_bias_leaves_out_a_single_spike():
    samples = np.tile([1.0, 2.0, 3.0, 0.1, 0.2, 0.3], (500, 1))
    samples[100, 2] += 80.0  # one electrical spike of 80 N
    est = calibrate_bias(samples, P)
    assert est.rejected == 1 and est.samples == 499
    np.testing.assert_allclose(est.bias, [1.0, 2.0, 3.0, 0.1, 0.2, 0.3], atol=1e-12)
    samples[:, 0] = np.nan
    with pytest.raises(BiasCalibrationError, match="not finite"):
        calibrate_bias(samples, P)


# ---------------------------------------------------------------------------------------- conditioner stages


def test_spike_rejection_thresholds():
    c = WrenchConditioner(P)
    # ‖(30, 40, 0.1)‖ = 50.0001 N > 50 N: rejected; ‖(30, 40, 0)‖ = 50 N exactly: kept.
    assert c.step((30.0, 40.0, 0.1, 0, 0, 0), 0.0)[0] is True
    rejected, dead, *_ = c.step((30.0, 40.0, 0.0, 0, 0, 0), 0.0)
    assert rejected is False and dead[:3] == (30.0, 40.0, 0.0)
    # ‖τ‖ = ‖(4.8, 6.4, 0)‖ = 8 N·m kept, 8.01 rejected.
    assert c.step((0, 0, 0, 4.8, 6.4, 0.0), 0.0)[0] is False
    assert c.step((0, 0, 0, 4.8, 6.4, 0.4), 0.0)[0] is True
    # Non-finite samples are rejected like spikes, and come out as zeros.
    for bad in (math.nan, math.inf, -math.inf):
        rejected, dead, *_ = c.step((bad, 0, 0, 0, 0, 0), 0.0)
        assert rejected is True and dead == (0.0,) * 6


def test_deadband_per_axis_eq7():
    c = WrenchConditioner(P)
    _, dead, *_ = c.step((2.5, 2.49, -3.0, 0.20, 0.199, -0.25), 0.0)
    assert dead == (2.5, 0.0, -3.0, 0.20, 0.0, -0.25)  # |x| ≥ 2.5 N / 0.20 N·m passes unchanged


def test_counter_confirms_on_the_eighth_step_and_clears_by_two():
    c = WrenchConditioner(P)
    counters, confirmed = [], []
    for _ in range(10):
        _, _, cf, _, conf, _, ok, _ = c.step((5.0, 0, 0, 0, 0, 0), 0.0)
        counters.append(cf)
        confirmed.append(conf[0])
    assert counters == [1, 2, 3, 4, 5, 6, 7, 8, 8, 8]
    assert confirmed == [0.0] * 7 + [5.0] * 3  # 8 consecutive readings (64 ms) before anything passes
    for expected in (6, 4, 2, 0, 0):  # released: −2 per step
        _, _, cf, _, conf, _, ok, _ = c.step((0.0,) * 6, 0.0)
        assert cf == expected and conf[0] == 0.0 and not ok


def test_three_step_transient_never_passes():
    c = WrenchConditioner(P)
    trace = []
    for k in range(10):
        w = (20.0, 0, 0, 0, 0, 0) if k < 3 else (0.0,) * 6  # 20 N: below the spike threshold, above the deadband
        _, _, cf, _, conf, filt, _, _ = c.step(w, 0.0)
        trace.append(cf)
        assert conf == (0.0,) * 6 and filt == (0.0,) * 6
    assert trace == [1, 2, 3, 1, 0, 0, 0, 0, 0, 0]


def test_torque_gated_by_the_force():
    c = WrenchConditioner(P)
    for _ in range(12):  # torque alone: its counter saturates, nothing passes
        _, _, cf, ct, conf, _, f_ok, t_ok = c.step((0, 0, 0, 0.5, 0, 0), 0.0)
    assert (cf, ct, conf[3], f_ok, t_ok) == (0, 8, 0.0, False, False)
    for k in range(8):  # a force joins: the torque passes from the step the force counter saturates
        _, _, cf, ct, conf, _, f_ok, t_ok = c.step((3.0, 0, 0, 0.5, 0, 0), 0.0)
        assert conf[3] == (0.5 if k == 7 else 0.0) and t_ok == (k == 7)


def test_ema_coefficients_eq9():
    # α = 1.5·0.06 = 0.09 (force), 1.5·0.03 = 0.045 (torque) below 5 mm/s; 0.4·α0 = 0.024, 0.012 above.
    for speed, af, at in ((0.0049, 0.09, 0.045), (0.0051, 0.024, 0.012)):
        c = WrenchConditioner(P)
        for _ in range(7):
            c.step((10.0, 0, 0, 1.0, 0, 0), speed)
        filt = c.step((10.0, 0, 0, 1.0, 0, 0), speed)[5]  # first confirmed step
        assert filt[0] == pytest.approx(af * 10.0, rel=1e-15) and filt[3] == pytest.approx(at * 1.0, rel=1e-15)
        filt = c.step((10.0, 0, 0, 1.0, 0, 0), speed)[5]
        assert filt[0] == pytest.approx(af * 10 + (1 - af) * af * 10, rel=1e-15)
        assert filt[3] == pytest.approx(at + (1 - at) * at, rel=1e-15)
        filt = c.step((0.0,) * 6, speed)[5]  # released: the counter drops to 6, the output is zero at once
        assert filt == (0.0,) * 6
        filt = c.step((10.0, 0, 0, 1.0, 0, 0), speed)[5]  # counter 7: still zero
        assert filt == (0.0,) * 6
        filt = c.step((10.0, 0, 0, 1.0, 0, 0), speed)[5]  # counter 8: confirmed again, restarting from zero
        assert filt[0] == pytest.approx(af * 10.0, rel=1e-15) and filt[3] == pytest.approx(at * 1.0, rel=1e-15)


def test_ema_read_literally_decays_after_release():
    """ema_reset_unconfirmed off: Eq. 9 over the gated input, w_f ← (1 − α)·w_f once the counter drops."""
    c = WrenchConditioner(ControllerParams(ema_reset_unconfirmed=False))
    for _ in range(9):
        filt = c.step((10.0, 0, 0, 1.0, 0, 0), 0.01)[5]
    assert filt[0] == pytest.approx(0.024 * 10 + 0.976 * 0.024 * 10, rel=1e-15)
    after = c.step((0.0,) * 6, 0.01)[5]
    assert after[0] == pytest.approx(0.976 * filt[0], rel=1e-15) and after[3] == pytest.approx(0.988 * filt[3])


# ---------------------------------------------------------------------------------------------- brake (Eq. 16)


def test_brake_factor_eq16():
    q = HOME_Q.copy()  # q3 = 1.9, q5 = −π/2: far from singular
    assert brake_factor(q, [0.0] * 6, P) == 1.0
    assert brake_factor(q, [0.6, 0, 0, 0, 0, 0], P) == 1.0
    assert brake_factor(q, [0.0, 0.0, 0.63, 0.84, 0, 0], P) == pytest.approx(0.5)  # ‖q̇‖ = 1.05: (1.5 − 1.05)/0.9
    assert brake_factor(q, [1.5, 0, 0, 0, 0, 0], P) == 0.0
    for q3 in (0.085, -0.085, math.pi - 0.085, -math.pi + 0.085):  # 0.085 rad from singular: (0.085 − 0.05)/0.07
        qq = q.copy()
        qq[2] = q3
        assert brake_factor(qq, [0.0] * 6, P) == pytest.approx(0.5)
    qq = q.copy()
    qq[4] = -0.03  # wrist inside 0.05 rad: stop
    assert brake_factor(qq, [0.0] * 6, P) == 0.0
    qq = q.copy()
    qq[4] = 0.10  # (0.10 − 0.05)/0.07 = 0.714…, and ‖q̇‖ = 1.05 gives 0.5: the minimum
    assert brake_factor(qq, [0.0, 0.0, 0.63, 0.84, 0, 0], P) == pytest.approx(0.5)
    assert brake_factor(qq, [0.0] * 6, P) == pytest.approx(0.05 / 0.07)
    assert brake_factor(q, [math.nan] * 6, P) == 0.0


# ------------------------------------------------------------------------------------ translation (Eqs. 10–11)


def test_translation_one_step_by_hand():
    b = model()
    b.step((7.148, 0, 0, 0, 0, 0), 1.0)  # a = 7.148/7.148 = 1 m/s²
    v = (0 + 1.0 * DT) * 0.9998  # 0.0079984 m/s
    assert b.velocity == pytest.approx((v, 0, 0), abs=1e-16)
    assert b.pose()[:3] == pytest.approx((0.5 + v * DT, -0.2, 0.6), abs=1e-15)
    b = model()
    b.reset(IDENTITY_POSE, velocity=(0.1, 0, 0))
    b.step((0.0,) * 6, 1.0)  # a = −3·0.1/7.148
    assert b.velocity[0] == pytest.approx((0.1 - 3.0 * 0.1 / 7.148 * DT) * 0.9998, rel=1e-15)


def test_speed_cap():
    b = model()
    for _ in range(200):
        b.step((50.0, 0, 0, 0, 0, 0), 1.0)  # 50 N on 7 kg would reach 0.2 m/s in 29 ms
    assert math.hypot(*b.velocity) == pytest.approx(0.2, rel=1e-15)


def test_zero_input_follows_eq17():
    """Eq. 17 with the discrete damping factor: s_n = s0·λ_t^n·(1 − b_t·dt/m)^n (Eqs. 10–11 with F = 0).

    Its continuous form s0·λ_t^(f·t)·exp(−b_t·t/m) differs from it by the Euler step only, a relative
    n·(b_t·dt/m)²/2 at step n (7.0e-3 after 10 s at 125 Hz, 4 times less at 500 Hz)."""
    for rate in (125.0, 500.0):
        params = P.at_rate(rate)
        dt = 1.0 / rate
        v0 = (0.08, 0.05, -0.03)
        s0 = math.sqrt(sum(x * x for x in v0))
        b = model(params=params)
        b.reset(IDENTITY_POSE, velocity=v0)
        lam = 0.9998 ** (125.0 / rate)
        rho = lam * (1.0 - 3.0 * dt / 7.148)
        x_sum = 0.0
        for n in range(1, int(10 * rate) + 1):
            b.step((0.0,) * 6, 1.0)
            s = math.sqrt(sum(x * x for x in b.velocity))
            assert s == pytest.approx(s0 * rho**n, rel=1e-12)
            t = n * dt
            eq17 = s0 * 0.9998 ** (125.0 * t) * math.exp(-3.0 * t / 7.148)
            assert abs(s / eq17 - 1.0) <= 1.01 * n * (3.0 * dt / 7.148) ** 2 / 2 + 1e-12
            x_sum += rho**n
        # Position: the sum of the braked velocities times dt, p_n = p0 + v0·dt·Σ ρ^k.
        assert b.pose()[0] == pytest.approx(0.5 + v0[0] * dt * x_sum, abs=1e-12)
        assert s == pytest.approx(s0 * 0.9998 ** 1250 * math.exp(-30.0 / 7.148), rel=7.1e-3 * 125.0 / rate)


def test_brake_scales_and_the_state_keeps_it():
    b = model()
    b.reset(IDENTITY_POSE, velocity=(0.1, 0, 0), angular_velocity=(0.2, 0, 0))
    b.step((0.0,) * 6, 0.5)
    v1 = 0.5 * (0.1 - 3.0 * 0.1 / 7.148 * DT) * 0.9998
    assert b.velocity[0] == pytest.approx(v1, rel=1e-15)
    assert b.angular_velocity[0] == pytest.approx(0.5 * 0.2 * 0.97, rel=1e-15)
    assert b.pose()[0] == pytest.approx(0.5 + v1 * DT, rel=1e-15)
    b.step((0.0,) * 6, 1.0)  # the next step starts from the braked velocity
    assert b.velocity[0] == pytest.approx((v1 - 3.0 * v1 / 7.148 * DT) * 0.9998, rel=1e-15)
    b.step((0.0,) * 6, 0.0)
    assert b.velocity == (0.0, 0.0, 0.0) and b.angular_velocity == (0.0, 0.0, 0.0)


# -------------------------------------------------------------------------------------- rotation (Eqs. 12–15)


def test_torque_moved_to_the_com_eq13():
    b = model()
    b.step((0.0, 0.0, 10.0, 0.0, 0.0, 0.0), 1.0)
    # R = 1: r_com × F = (cy·Fz, −cx·Fz, 0) = (−0.145, −1.228, 0); τ_CoM = (0.145, 1.228, 0) N·m.
    # α = I_B⁻¹ τ_CoM = (0.145/0.384, 1.228/0.505, 0); ω = α·dt·λ_r.
    expected = (0.145 / 0.384 * DT * 0.97, 1.228 / 0.505 * DT * 0.97, 0.0)
    assert b.angular_velocity == pytest.approx(expected, rel=1e-13, abs=1e-18)


def test_world_inertia_follows_the_orientation_eq12():
    # {T} turned 90° about world z: x_W = y_T, so I_W,xx = I_B,yy = 0.505 and I_W,yy = I_B,xx = 0.384.
    pose = (0.5, -0.2, 0.6, 0.0, 0.0, math.pi / 2)
    b = model(pose=pose, payload=InertialParams(M, np.zeros(3), np.diag(IB)))
    b.step((0.0, 0.0, 0.0, 0.1, 0.0, 0.0), 1.0)
    assert b.angular_velocity == pytest.approx((0.1 / 0.505 * DT * 0.97, 0, 0), abs=1e-17)
    b = model(pose=pose, payload=InertialParams(M, np.zeros(3), np.diag(IB)))
    b.step((0.0, 0.0, 0.0, 0.0, 0.1, 0.0), 1.0)
    assert b.angular_velocity == pytest.approx((0, 0.1 / 0.384 * DT * 0.97, 0), abs=1e-17)


def test_gyroscopic_term_eq14():
    b = model()
    b.reset(IDENTITY_POSE, angular_velocity=(0.3, 0.4, 0.0))
    b.step((0.0,) * 6, 1.0)
    # I ω = (0.1152, 0.202, 0); ω × Iω = (0, 0, 0.3·0.202 − 0.4·0.1152) = (0, 0, 0.01452); α_z = −0.01452/0.290.
    expected = (0.3 * 0.97, 0.4 * 0.97, (-0.01452 / 0.290) * DT * 0.97)
    assert b.angular_velocity == pytest.approx(expected, rel=1e-13)


def test_full_inertia_matches_world_frame_eq12_to_15():
    """A full (non-diagonal) I_B and an arbitrary orientation against Eqs. 12–15 written literally in numpy."""
    inertia = np.array([[0.380, 0.012, -0.008], [0.012, 0.510, 0.015], [-0.008, 0.015, 0.295]])
    payload = InertialParams(7.2, np.array([0.118, -0.016, -0.012]), inertia)
    rotvec = np.array([0.4, -1.1, 2.3])
    pose = (0.1, 0.2, 0.3, *rotvec)
    omega = np.array([0.2, -0.1, 0.3])
    wrench = np.array([4.0, -6.0, 9.0, 0.3, -0.5, 0.2])
    b = FloatingBodyModel(payload, P, pose)
    b.reset(pose, angular_velocity=tuple(omega))
    b.step(tuple(wrench), 1.0)
    r = frames.rotvec_to_matrix(rotvec)
    i_w = r @ inertia @ r.T  # Eq. 12
    tau_com = wrench[3:] - np.cross(r @ payload.com, wrench[:3])  # Eq. 13
    alpha = np.linalg.solve(i_w, tau_com - np.cross(omega, i_w @ omega))  # Eq. 14
    w1 = (omega + alpha * DT) * 0.97  # Eq. 15
    np.testing.assert_allclose(b.angular_velocity, w1, rtol=0, atol=1e-15)
    r1 = frames.integrate_rotation(r, w1, DT)
    np.testing.assert_allclose(frames.rotvec_to_matrix(b.pose()[3:]), r1, atol=1e-14)


def test_orientation_integrated_on_so3():
    params = ControllerParams(rotational_decay=1.0)
    b = model(params=params, payload=InertialParams(M, np.zeros(3), np.diag(IB)))
    b.reset(IDENTITY_POSE, angular_velocity=(0.0, 0.4, 0.0))  # about a principal axis: no gyroscopic torque
    for _ in range(500):
        b.step((0.0,) * 6, 1.0)
    # 4 s at 0.4 rad/s = 1.6 rad about y, exactly.
    np.testing.assert_allclose(b.pose()[3:], (0.0, 1.6, 0.0), atol=1e-12)


def test_rotation_vector_is_continuous_through_pi():
    b = model(pose=HOME_POSE)  # the home orientation is a half-turn: θ = π
    b.reset(HOME_POSE, angular_velocity=(0.1, -0.05, 0.2))
    prev = np.array(HOME_POSE[3:])
    r0 = frames.rotvec_to_matrix(prev)
    for _ in range(400):
        b.step((0.0,) * 6, 1.0)
        rv = np.array(b.pose()[3:])
        assert np.linalg.norm(rv - prev) < 0.01  # no jump between θ·u and −(2π − θ)·u
        prev = rv
    assert not np.allclose(frames.rotvec_to_matrix(prev), r0)


def test_quaternion_helpers_match_frames():
    rng = np.random.default_rng(3)
    for _ in range(50):
        rv = rng.normal(size=3)
        rv *= rng.uniform(0, math.pi) / np.linalg.norm(rv)
        q = rotvec_to_quat(rv)
        np.testing.assert_allclose(np.reshape(quat_to_matrix(q), (3, 3)), frames.rotvec_to_matrix(rv), atol=1e-15)
        np.testing.assert_allclose(quat_to_rotvec(q), rv, atol=1e-14)
    np.testing.assert_allclose(quat_to_rotvec(rotvec_to_quat((1e-9, 0, 0))), (1e-9, 0, 0), rtol=1e-12)


# ------------------------------------------------------------------------------------------- the whole step


def test_controller_composes_the_stages():
    bias = (1.0, -1.0, 2.0, 0.1, 0.0, 0.0)
    c = AdmittanceController(PAYLOAD, P, IDENTITY_POSE, bias)
    r = None
    for _ in range(8):
        r = c.step((11.0, -1.0, 2.0, 0.1, 0.0, 0.0), HOME_Q, np.zeros(6))
    assert isinstance(r, StepResult)
    assert r.unbiased == (10.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert (r.force_counter, r.torque_counter, r.force_confirmed, r.spike_rejected) == (8, 0, True, False)
    assert r.filtered[0] == pytest.approx(0.9)  # α = 0.09 at rest
    assert r.velocity[0] == pytest.approx(0.9 / 7.148 * DT * 0.9998)
    assert r.brake_factor == 1.0 and r.pose == c.model.pose()


# ------------------------------------------------------------------------------------------------- properties

_component = st.one_of(
    st.floats(-80.0, 80.0),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 2.5, -2.5, 0.2, 49.0]),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(*[_component] * 6), min_size=1, max_size=120),
       st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6))
def test_any_wrench_sequence_is_capped_and_finite(wrenches, qd):
    c = AdmittanceController(PAYLOAD, P, HOME_POSE, (0.5, -0.5, 1.0, 0.01, 0.0, 0.0))
    for w in wrenches:
        r = c.step(w, HOME_Q, qd)
        assert math.sqrt(sum(x * x for x in r.velocity)) <= 0.2 * (1 + 1e-12)
        assert math.sqrt(sum(x * x for x in r.angular_velocity)) <= 0.5 * (1 + 1e-12)
        assert all(math.isfinite(x) for x in r.filtered + r.velocity + r.angular_velocity + r.pose)
        assert 0.0 <= r.brake_factor <= 1.0
        # the model moves at most v_max·dt per step
        assert math.dist(r.pose[:3], HOME_POSE[:3]) <= 0.2 * DT * c.model.steps * (1 + 1e-9) + 1e-15


# ------------------------------------------------------------------------------------------------------ replay


def test_replay_of_a_logged_run_is_bit_exact(tmp_path):
    rng = np.random.default_rng(7)
    n = 600
    wrench = rng.normal(size=(n, 6)) * [0.3, 0.3, 0.3, 0.02, 0.02, 0.02]
    wrench[50:150, 0] += 15.0 * np.sin(np.linspace(0, np.pi, 100))  # a push along x
    wrench[60:140, 4] += 0.6
    qd = rng.normal(size=(n, 6)) * 0.5  # sometimes braking
    pose0 = HOME_POSE
    ctrl = AdmittanceController(PAYLOAD, P, pose0)
    path = tmp_path / "run.csv"
    with LogWriter(path, [("timestamp", 1), ("wrench_filtered", 6), ("brake_factor", 1), ("model_pose", 6),
                          ("model_velocity", 3)], {"initial_pose": list(pose0)}) as log:
        for k in range(n):
            r = ctrl.step(wrench[k], HOME_Q, qd[k])
            log.write(k * DT, r.filtered, r.brake_factor, r.pose, r.velocity)
    data = read_log(path)
    assert float(np.max(np.abs(data.vector("model_velocity")))) > 0.01  # it moved
    assert float(np.min(data.scalar("brake_factor"))) < 1.0  # and braked
    poses, vels, _ = replay_model(PAYLOAD, P, data.meta["initial_pose"], data.vector("wrench_filtered"),
                                  data.scalar("brake_factor"))
    assert np.array_equal(poses, data.vector("model_pose"))  # RMS 0.0 mm: bit for bit
    assert np.array_equal(vels, data.vector("model_velocity"))
    full = replay_controller(PAYLOAD, P, pose0, (0.0,) * 6, wrench, np.tile(HOME_Q, (n, 1)), qd)
    assert np.array_equal(np.array([s.pose for s in full]), poses)


def test_set_velocity_keeps_the_pose_and_restarts_the_decay():
    b = model()
    b.step((7.148, 0, 0, 0, 0, 0), 1.0)
    pose = b.pose()
    b.set_velocity((0.05, 0.0, 0.0), (0.0, 0.0, 0.1))
    assert b.pose() == pose and b.velocity == (0.05, 0.0, 0.0) and b.angular_velocity == (0.0, 0.0, 0.1)
    b.step((0.0,) * 6, 1.0)
    assert b.velocity[0] == pytest.approx((0.05 - 3.0 * 0.05 / 7.148 * DT) * 0.9998, rel=1e-15)
    with pytest.raises(ValueError):
        b.set_velocity((math.nan, 0, 0), (0, 0, 0))


# ------------------------------------------------------------------------------------------- late periods


def _free_params() -> ControllerParams:
    """No damping, no decay, no caps: the body is a free mass, Δv = F·t/m exactly (Euler is exact for constant F)."""
    import dataclasses

    return dataclasses.replace(P, translational_damping=0.0, translational_decay=1.0, max_speed=1e9,
                               max_angular_speed=1e9)


def test_a_late_sample_keeps_the_impulse_f_times_elapsed_time():
    """A held push read at irregular instants: the body gains F·T/m over T of robot time however few samples were
    read (caught up), and only F·(samples·dt)/m when every sample is taken for one period (the bug)."""
    params, force = _free_params(), 20.0  # N: above the deadband, below the spike threshold
    rng = np.random.default_rng(3)
    gaps = rng.integers(1, 4, size=200).tolist()  # 1–3 periods between the samples read
    caught, naive = (AdmittanceController(PAYLOAD, params, HOME_POSE) for _ in range(2))
    push = (force, 0.0, 0.0, 0.0, 0.0, 0.0)
    for ctrl in (caught, naive):
        for _ in range(3000):  # confirmed, and the EMA settled to F within (1 − 0.024)^3000
            ctrl.step(push, HOME_Q, (0.0,) * 6)
    v0 = caught.model.velocity[0]
    assert naive.model.velocity[0] == v0
    for n in gaps:
        caught.step(push, HOME_Q, (0.0,) * 6, n)
        naive.step(push, HOME_Q, (0.0,) * 6)
    elapsed = sum(gaps) * DT
    assert caught.model.velocity[0] - v0 == pytest.approx(force * elapsed / M, rel=1e-9)
    assert naive.model.velocity[0] - v0 == pytest.approx(force * len(gaps) * DT / M, rel=1e-9)  # < F·T/m: lost
    assert caught.model.steps == 3000 + sum(gaps)


def test_the_confirmation_gate_opens_after_the_same_robot_time_when_samples_are_late():
    """Eq. 8 counts periods: a push read every other period confirms after N_conf periods (4 samples of 2), as on
    time after N_conf samples; and a release read late clears by 2 per period."""
    ctrl = AdmittanceController(PAYLOAD, P, HOME_POSE)
    push = (10.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    counters = [ctrl.step(push, HOME_Q, (0.0,) * 6, 2).force_counter for _ in range(4)]
    assert counters == [2, 4, 6, 8] and P.confirmation_steps == 8
    assert ctrl.step((0.0,) * 6, HOME_Q, (0.0,) * 6, 3).force_counter == 8 - 2 * 3


def test_replay_of_a_log_with_late_periods_is_bit_exact():
    """The pipeline replayed from the raw inputs and the periods reproduces the run (Simulation A of such a log)."""
    rng = np.random.default_rng(11)
    n = 400
    wrench = rng.normal(size=(n, 6)) * [0.3, 0.3, 0.3, 0.02, 0.02, 0.02]
    wrench[40:120, 1] += 12.0
    periods = rng.choice([1, 1, 1, 2, 3], size=n)
    ctrl = AdmittanceController(PAYLOAD, P, HOME_POSE)
    run = [ctrl.step(wrench[k], HOME_Q, (0.0,) * 6, int(periods[k])) for k in range(n)]
    again = replay_controller(PAYLOAD, P, HOME_POSE, (0.0,) * 6, wrench, np.tile(HOME_Q, (n, 1)),
                              np.zeros((n, 6)), periods)
    assert [r.pose for r in again] == [r.pose for r in run]
    assert max(abs(r.velocity[1]) for r in run) > 0.01
    with pytest.raises(ValueError, match="whole numbers"):
        replay_controller(PAYLOAD, P, HOME_POSE, (0.0,) * 6, wrench, np.tile(HOME_Q, (n, 1)), np.zeros((n, 6)),
                          np.full(n, 0.5))
