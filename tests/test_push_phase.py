"""Push-phase measurement and the improved mode on the simulator, against independent physics.

Expected values come from Newton's law worked by hand (geometric series of Eqs. 10–11 and 15; the share of an
impulse a body of virtual mass m_v takes up when a physical mass m_p rides on the sensor, m_v/(m_v + m_p)), never
from the code under test.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from configs import SCENARIO_DIR
from control.law.body import FloatingBodyModel
from control.law.brake import brake_factor
from control.law.conditioner import WrenchConditioner
from control.law.controller import AdmittanceController
from control.law.step import StepResult
from control.law.controller import replay_controller, replay_model
from control.robot.sim.backend import SimRobot
from control.config import ControllerParams, MockupConfig, load_mockup, load_robot_limits, load_scenario
from control.logs import LogData, read_log
from control.payload import InertialParams
from control.analysis.push_fidelity import NO_GROUND_TRUTH, detect_pushes, push_phase_section, received_impulse, target_dynamics
from control.runner import RunOptions, run_session
from trajectories.frames import rotvec_to_matrix

P = ControllerParams()
DT = 1.0 / 125.0
M = 7.148
BODY = InertialParams(M, np.array([0.1228, -0.0145, -0.0142]), np.diag([0.384, 0.505, 0.290]))
RATE = 500.0  # the simulator's 125 Hz held targets add a ~3 N·s/m ripple to the reading; 500 Hz has none


# ------------------------------------------------------------------------------------------ pure parts


def test_target_translation_is_the_geometric_series_of_eqs_10_11():
    n = 50
    f = np.zeros((n, 6))
    f[:, 1] = 4.0
    tgt = target_dynamics(f, BODY, P, np.eye(3))
    rho = 0.9998 * (1.0 - 3.0 * DT / M)  # v_{k+1} = ρ v_k + λ dt F/m
    c = 0.9998 * DT * 4.0 / M
    for k in (0, 9, 49):
        assert tgt.velocity[k, 1] == pytest.approx(c * (1.0 - rho ** (k + 1)) / (1.0 - rho), rel=1e-12)
    assert np.all(tgt.velocity[:, [0, 2]] == 0.0)


def test_target_rotation_about_a_principal_axis():
    # Pure torque about z through a body with its CoM on the TCP: ω_{k+1} = λ_r (ω_k + dt τ/I_zz), R = Rz(Σ ω dt).
    body = InertialParams(M, np.zeros(3), np.diag([0.384, 0.505, 0.290]))
    n = 40
    w = np.zeros((n, 6))
    w[:, 5] = 0.5
    tgt = target_dynamics(w, body, P, np.eye(3))
    om, angle = 0.0, 0.0
    for k in range(n):
        om = 0.97 * (om + DT * 0.5 / 0.290)
        angle += om * DT
        assert tgt.angular_velocity[k, 2] == pytest.approx(om, rel=1e-12)
    np.testing.assert_allclose(tgt.rotation[-1], rotvec_to_matrix([0.0, 0.0, angle]), atol=1e-12)


def test_target_eq13_moves_a_push_at_the_tcp_to_the_com():
    # A force through the TCP (no torque about it) turns the body about its CoM: τ_CoM = −c × F.
    w = np.zeros((1, 6))
    w[0, 2] = 10.0
    tgt = target_dynamics(w, BODY, P, np.eye(3))
    tau_com = -np.cross(BODY.com, [0.0, 0.0, 10.0])
    np.testing.assert_allclose(tgt.angular_velocity[0], 0.97 * DT * np.linalg.solve(BODY.inertia, tau_com), rtol=1e-12)


def test_received_impulse_is_the_sum_of_the_forces_through_eqs_10_11():
    rng = np.random.default_rng(2)
    forces = rng.normal(size=(300, 3)) * 5.0
    model = FloatingBodyModel(BODY, P, (0.5, -0.2, 0.6, 0.0, 0.0, 0.0))
    v = []
    for f in forces:
        model.step((*f, 0.0, 0.0, 0.0), 1.0)
        v.append(model.velocity)
    # (the speed stays far below the 0.2 m/s cap: no clipping)
    assert np.max(np.linalg.norm(v, axis=1)) < 0.2
    np.testing.assert_allclose(received_impulse(np.array(v), np.zeros(3), M, P), forces.sum(axis=0) * DT, atol=1e-12)


def test_received_impulse_and_target_count_the_periods_a_late_row_stood_for():
    """Rows that each stood for n steps of one held force (late periods caught up): the received impulse is
    Σ n·F·dt, and the target driven by the rows with their periods is the target of the rows expanded step by step."""
    rng = np.random.default_rng(4)
    forces = rng.normal(size=(120, 3)) * 2.0
    periods = rng.integers(1, 4, size=120)
    model = FloatingBodyModel(BODY, P, (0.5, -0.2, 0.6, 0.0, 0.0, 0.0))
    v = []
    for f, n in zip(forces, periods):
        for _ in range(int(n)):
            model.step((*f, 0.0, 0.0, 0.0), 1.0)
        v.append(model.velocity)
    assert np.max(np.linalg.norm(v, axis=1)) < 0.2  # no clipping
    expected = (forces * periods[:, None]).sum(axis=0) * DT
    np.testing.assert_allclose(received_impulse(np.array(v), np.zeros(3), M, P, periods), expected, atol=1e-10)
    # Counting one step per row instead gets it wrong (what the periods column is for).
    assert np.linalg.norm(received_impulse(np.array(v), np.zeros(3), M, P) - expected) > 0.01
    wrench = np.hstack([forces, rng.normal(size=(120, 3)) * 0.3])
    rows = target_dynamics(wrench, BODY, P, np.eye(3), periods=periods)
    expanded = target_dynamics(np.repeat(wrench, periods, axis=0), BODY, P, np.eye(3))
    last = np.cumsum(periods) - 1
    np.testing.assert_allclose(rows.velocity, expanded.velocity[last], atol=1e-14)
    np.testing.assert_allclose(rows.rotation, expanded.rotation[last], atol=1e-13)


def test_pushes_are_found_in_the_true_wrench():
    t = np.arange(2000) * DT
    w = np.zeros((2000, 6))
    w[100:130, 0] = 5.0
    w[133:140, 0] = 2.0  # a 24 ms gap: the same push
    w[300:340, 3] = 0.3  # a pure couple 1.3 s later
    pushes = detect_pushes(t, w, settle_s=2.0)
    assert [(p.start, p.contact_stop) for p in pushes] == [(100, 140), (300, 340)]
    assert pushes[0].stop == 300  # cut at the next push, before its 2 s
    # 2 s = 250 rows after the last contact row 339; the window holds rows 300 … 589.
    assert pushes[1].stop == 590 and pushes[1].window_s == pytest.approx(290 * DT)


def test_a_real_robot_log_says_it_cannot_be_computed():
    n = 100
    log = LogData.from_arrays({"timestamp": np.arange(n) * DT, "model_velocity": np.zeros((n, 3)),
                               "model_pose": np.zeros((n, 6))})
    out = push_phase_section(log, BODY, P)
    assert out == {"available": False, "reason": NO_GROUND_TRUTH, "pushes": []}
    assert "cannot be computed without ground truth" in out["reason"]


# ------------------------------------------------------------------------------------------ on the simulator


def _scenario(mass: float = M, noise: bool = True, force: float = -6.0):
    sc = load_scenario(SCENARIO_DIR / "push_x.yaml")
    sensor = dataclasses.replace(sc.sensor, velocity_drag=0.0, spike_rate_hz=0.0)  # inertia only: no drag artefact
    if not noise:  # (a trace of noise: a live sensor never repeats itself, the loop stops on a frozen one)
        sensor = dataclasses.replace(sensor, force_noise_std=1e-4, torque_noise_std=1e-5, drift_std=(0.0, 0.0))
    push = dataclasses.replace(sc.pushes[0], start_s=1.2, force=np.array([force, 0.0, 0.0]))
    payload = InertialParams(mass, sc.payload.com, sc.payload.inertia * (mass / M))
    return dataclasses.replace(sc, sensor=sensor, pushes=(push,), payload=payload)


def _run(tmp_path, name: str, params: ControllerParams, scenario, duration: float = 2.8):
    cfg = load_mockup()
    cfg = MockupConfig(cfg.payload, dataclasses.replace(params, bias_samples=60), cfg.path, cfg.extra)
    path = tmp_path / f"{name}.csv"
    result = run_session(SimRobot(scenario, rate_hz=RATE),
                         RunOptions(config=cfg, limits=load_robot_limits(), rate_hz=RATE, duration_s=duration,
                                    log_path=path, status=False))
    assert result.ok, result
    return cfg, read_log(path)


def _free_body(**kw: object) -> ControllerParams:
    """Table 1 without what is not inertia: no damping or decay, a small deadband, no confirmation wait, one EMA."""
    return dataclasses.replace(P, translational_damping=0.0, translational_decay=1.0, force_deadband=0.05,
                               torque_deadband=10.0, confirmation_steps=1, ema_high_speed_gain=1.5, **kw)


def _taken_up(log, cfg) -> float:
    """Share of the impulse in the emulated body's momentum at the end (free body: m_v v is conserved)."""
    j = float(np.sum(log.vector("true_external_wrench")[:, 0])) / RATE
    return M * float(log.vector("model_velocity")[-1, 0]) / j


@pytest.mark.slow
def test_paper_mode_takes_up_the_share_the_physics_predicts(tmp_path):
    # The sensor reads F_ext − m_p a; with the robot tracking the model, (m_v + m_p) a = F_ext: the emulated body
    # ends with m_v/(m_v + m_p) of the impulse, half of it when the virtual and the physical mass match.
    # (±0.02: the 0.05 N deadband still cuts the tail of the reaction, ≈ 1 % of the impulse.)
    # A 5 N shove for 0.25 s: 1.25 N·s, 175 mm/s for the whole impulse on 7.148 kg, below the 200 mm/s cap.
    cfg, log = _run(tmp_path, "paper_free", _free_body(), _scenario(M, noise=False, force=-5.0))
    assert _taken_up(log, cfg) == pytest.approx(M / (M + M), abs=0.02)
    # The improved mode gives the whole impulse to the body.
    cfg, log = _run(tmp_path, "improved_free", _free_body(inertial_compensation=True),
                    _scenario(M, noise=False, force=-5.0))
    assert _taken_up(log, cfg) == pytest.approx(1.0, abs=0.02)


@pytest.mark.slow
def test_improved_mode_takes_up_the_impulse_within_2_percent_and_replays_exactly(tmp_path):
    params = dataclasses.replace(P, inertial_compensation=True)
    cfg, log = _run(tmp_path, "improved", params, _scenario())
    section = push_phase_section(log, cfg.payload, params.at_rate(RATE))
    assert section["available"] and len(section["pushes"]) == 1
    push = section["pushes"][0]
    assert push["impulse_n_s"][0] == pytest.approx(-6.0 * 0.25, rel=0.01)  # the shove: 6 N for 0.25 s
    assert push["momentum_error_pct"] <= 2.0
    assert push["rotation_rms_deg"] <= 0.5  # a push through the CoM: the target does not turn
    # The coast after it is the free rigid body of Simulation B (Table 2's correlation), as in the paper's mode.
    from control.analysis.validation import validate

    coasts = validate(log, cfg.payload, params.at_rate(RATE), log.meta["initial_pose"], RATE).coasts
    assert len(coasts) == 1 and coasts[0].duration_s > 1.5
    assert coasts[0].correlation >= 0.999
    # The replica check (Simulation A) holds in the improved mode: the model is the paper's, fed the logged input.
    p = params.at_rate(RATE)
    poses, _, _ = replay_model(cfg.payload, p, log.meta["initial_pose"], log.vector("wrench_filtered"),
                               log.scalar("brake_factor"))
    assert np.array_equal(poses, log.vector("model_pose"))
    # And the whole improved pipeline is deterministic: its raw inputs replay to the same commands bit for bit.
    bias = log.meta["bias"]["wrench"]
    full = replay_controller(cfg.payload, p, log.meta["initial_pose"], bias, log.vector("actual_TCP_force"),
                             log.vector("actual_q"), log.vector("actual_qd"))
    assert np.array_equal(np.array([s.pose for s in full]), log.vector("model_pose"))


@pytest.mark.slow
def test_improved_mode_systematic_momentum_error_is_below_a_tenth_of_a_percent(tmp_path):
    """Table 1 parameters, a sensor without noise: what the improved mode itself loses of a known impulse (the
    compensation lead, the gate, the filter) is well under the 2 % goal; with the paper's 0.3 N noise the rest of the
    error is the noise integrated over the contact (benchmarks/push_phase.py --seeds: ≈ 1 % at 125 Hz)."""
    params = dataclasses.replace(P, inertial_compensation=True)
    cfg, log = _run(tmp_path, "improved_quiet", params, _scenario(noise=False, force=-4.0))
    push = push_phase_section(log, cfg.payload, params.at_rate(RATE))["pushes"][0]
    assert push["impulse_n_s"][0] == pytest.approx(-4.0 * 0.25, rel=0.03)
    assert push["momentum_error_pct"] <= 0.1
    # The paper's mode on the same push loses about half (the reaction of an equal physical mass) and more.
    cfg, log = _run(tmp_path, "paper_quiet", P, _scenario(noise=False, force=-4.0))
    assert push_phase_section(log, cfg.payload, P.at_rate(RATE))["pushes"][0]["momentum_error_pct"] > 40.0


def _paper_step(cond: WrenchConditioner, model: FloatingBodyModel, bias, w, q, qd, params) -> StepResult:
    """The paper's step composed by hand from its stages (the pipeline without the improved push phase's hook)."""
    u = tuple(a - b for a, b in zip(w, bias))
    rej, dead, cf, ct, conf, filt, f_ok, t_ok = cond.step(u, model.speed)
    beta = brake_factor(q, qd, params)
    model.step(filt, beta)
    return StepResult(u, rej, dead, cf, ct, conf, filt, model.velocity, model.angular_velocity, model.pose(), beta,
                      f_ok, t_ok)


@pytest.mark.slow
def test_compensation_off_is_the_paper_bit_for_bit(tmp_path):
    cfg, log = _run(tmp_path, "paper", P, _scenario(), duration=2.2)
    p = P.at_rate(RATE)
    bias = log.meta["bias"]["wrench"]
    pose0 = log.meta["initial_pose"]
    ctrl = AdmittanceController(cfg.payload, p, pose0, bias)
    assert ctrl.push_phase is None
    # The contact mode is off unless configured (the shipped config says nothing of it), and never built then.
    assert not load_mockup().controller.contact_emulation and ctrl.contact is None
    cond, model = WrenchConditioner(p), FloatingBodyModel(cfg.payload, p, pose0)
    for w, q, qd, logged in zip(log.vector("actual_TCP_force").tolist(), log.vector("actual_q").tolist(),
                                log.vector("actual_qd").tolist(), log.vector("model_pose")):
        r = ctrl.step(w, q, qd)
        assert r == _paper_step(cond, model, bias, w, q, qd, p)
        assert np.array_equal(np.array(r.pose), logged)
    # The paper's mode loses most of the push: the mass effect (½), the first 64 ms and the deadband.
    section = push_phase_section(log, cfg.payload, p)
    assert section["pushes"][0]["momentum_error_pct"] > 40.0
    assert math.isfinite(section["pushes"][0]["velocity_rms_mm_s"])
