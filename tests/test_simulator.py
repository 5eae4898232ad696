"""The simulated UR10e and its F/T sensor against independently worked-out physics.

Expected wrenches are computed here from the logged motion (finite differences of the reported poses) and the
textbook rigid-body equations, never from the simulator's own intermediate values.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from control.robot.sim.backend import SimRobot
from control.config import Fault, Push, Scenario, SensorModel, load_scenario
from control.payload import InertialParams
from control.robot.interface import SAFETY_BIT_PROTECTIVE
from control.robot.sim.engine import SimulatedUR10e
from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix
from trajectories.ur10e import HOME_Q

G = np.array([0.0, 0.0, -9.81])
H = 0.002  # engine tick (s)


def quiet_sensor(**kw: object) -> SensorModel:
    """A perfect sensor unless told otherwise: no noise, bias, drift or spikes."""
    base = dict(force_noise_std=0.0, torque_noise_std=0.0, bias=np.zeros(6), drift_std=(0.0, 0.0),
                spike_rate_hz=0.0, spike_force=80.0, spike_torque=10.0, velocity_drag=0.0)
    base.update(kw)
    return SensorModel(**base)  # type: ignore[arg-type]


def make_scenario(sensor: SensorModel | None = None, **kw: object) -> Scenario:
    return replace(load_scenario(), sensor=sensor or quiet_sensor(), **kw)  # type: ignore[arg-type]


def static_wrench(p: InertialParams, rotation: np.ndarray) -> np.ndarray:
    """[m·g, (R c) × m·g]: what a resting payload exerts on the flange (conventions)."""
    f = p.mass * G
    return np.concatenate([f, np.cross(rotation @ p.com, f)])


def rot_of(pose: np.ndarray) -> np.ndarray:
    return rotvec_to_matrix(pose[3:])


def blockrot(rotation: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.concatenate([rotation @ v[:3], rotation @ v[3:]])


def run_servo(sim: SimulatedUR10e, targets: list[np.ndarray], lookahead: float = 0.05, gain: float = 500.0
              ) -> list:
    """One servoL and one tick per target (500 Hz); returns the snapshots."""
    snaps = []
    for target in targets:
        assert sim.servo_l(target, H, lookahead, gain), sim.stop_reason
        snaps.append(sim.tick())
    return snaps


def settle(sim: SimulatedUR10e, seconds: float) -> None:
    for _ in range(int(round(seconds / H))):
        sim.tick()


# ------------------------------------------------------------------------------------------------ sensor physics


def test_static_payload_reads_weight_and_moment() -> None:
    sc = make_scenario()
    sim = SimulatedUR10e(sc)
    for q in (HOME_Q, HOME_Q + np.array([0.3, 0.2, -0.3, 0.5, 0.4, 1.0])):
        assert sim.move_j(q, 1.0, 2.0)
        while not sim.motion_done:
            sim.tick()
        settle(sim, 0.05)
        r = rot_of(sim.tcp_pose())
        raw = sim.ft_raw_wrench()
        m, c = sc.payload.mass, sc.payload.com
        assert np.isclose(raw[2], -m * 9.81, atol=1e-9)
        assert np.allclose(raw[:2], 0.0, atol=1e-9)
        assert np.allclose(raw[3:], np.cross(r @ c, m * G), atol=1e-9)
        assert np.allclose(sim.tcp_force(), raw)  # no payload configured: nothing compensated


def _translation_targets(start: np.ndarray, seconds: float, amp: float = 0.1, freq: float = 0.5) -> list[np.ndarray]:
    """x(t) = x0 + A·(1 − cos 2πft)/2·2: a sinusoid starting at rest, orientation fixed."""
    out = []
    for k in range(1, int(round(seconds / H)) + 1):
        p = start.copy()
        p[0] += amp * (1.0 - math.cos(2.0 * math.pi * freq * k * H))
        out.append(p)
    return out


def test_pure_translation_reads_m_times_g_minus_a() -> None:
    sc = make_scenario()
    sim = SimulatedUR10e(sc)
    snaps = run_servo(sim, _translation_targets(sim.tcp_pose(), 3.0, amp=0.05))
    pos = np.array([s.tcp_pose[:3] for s in snaps])
    raw = np.array([s.ft_raw_wrench for s in snaps])
    omega = np.array([s.tcp_speed[3:] for s in snaps])
    acc = (pos[2:] - 2 * pos[1:-1] + pos[:-2]) / H**2  # at snaps[1:-1]
    assert np.abs(omega).max() < 2e-3  # it is (nearly) a pure translation
    assert np.abs(acc[:, 0]).max() > 0.4  # and a real one: ~0.5 m/s², ~3.5 N of inertial force
    m, c = sc.payload.mass, sc.payload.com
    expected_f = m * (G - acc)
    sl = slice(150, None)  # after the start-up transient of the servo follower
    assert np.abs(raw[1:-1, :3][sl] - expected_f[sl]).max() < 0.15
    r = rot_of(snaps[0].tcp_pose)
    expected_tau = np.cross(r @ c, raw[1:-1, :3])
    assert np.abs(raw[1:-1, 3:][sl] - expected_tau[sl]).max() < 0.02


def test_rotation_about_the_tcp_gives_the_euler_torque() -> None:
    inertia = np.array([[0.38, 0.012, -0.008], [0.012, 0.51, 0.015], [-0.008, 0.015, 0.295]])
    payload = InertialParams(7.2, [0.0, 0.0, 0.0], inertia)  # CoM at the TCP: τ is the Euler torque alone
    sc = make_scenario(payload=payload)
    sim = SimulatedUR10e(sc)
    start = sim.tcp_pose()
    r0 = rot_of(start)
    targets = []
    for k in range(1, 1501):
        theta = 0.15 * (1.0 - math.cos(2.0 * math.pi * 0.5 * k * H))
        targets.append(np.concatenate([start[:3], matrix_to_rotvec(rotvec_to_matrix([0.0, 0.0, theta]) @ r0)]))
    snaps = run_servo(sim, targets)
    rots = [rot_of(s.tcp_pose) for s in snaps]
    n = len(rots)
    omega = np.array([matrix_to_rotvec(rots[k + 1] @ rots[k - 1].T) / (2 * H) for k in range(1, n - 1)])
    alpha = (omega[2:] - omega[:-2]) / (2 * H)  # at snaps[2:-2]
    assert np.abs(alpha).max() > 0.5
    errs = []
    for j, k in enumerate(range(2, n - 2)):
        i_w = rots[k] @ inertia @ rots[k].T
        w = omega[j + 1]
        expected = -(i_w @ alpha[j] + np.cross(w, i_w @ w))
        errs.append(snaps[k].ft_raw_wrench[3:] - expected)
    errs = np.array(errs)[150:]
    assert np.abs(errs).max() < 0.01
    # The gyroscopic term matters here (products of inertia): it is part of what is matched.
    assert np.abs(np.array([s.ft_raw_wrench[3:] for s in snaps])).max() > 0.2


def test_compensation_removes_exactly_the_configured_gravity() -> None:
    sc = make_scenario(sensor=quiet_sensor(bias=np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])))
    sim = SimulatedUR10e(sc)
    m_cfg, c_cfg = 6.5, np.array([0.1, 0.01, -0.02])
    assert sim.set_payload(m_cfg, c_cfg)
    for q in (HOME_Q, HOME_Q + np.array([0.2, -0.3, 0.4, 0.6, -0.5, 0.9])):
        assert sim.move_j(q)
        while not sim.motion_done:
            sim.tick()
        settle(sim, 0.02)
        r = rot_of(sim.tcp_pose())
        diff = sim.ft_raw_wrench() - sim.tcp_force()
        f = m_cfg * G
        assert np.allclose(diff, np.concatenate([f, np.cross(r @ c_cfg, f)]), atol=1e-9)


def test_true_payload_configured_reads_zero_everywhere() -> None:
    sc = make_scenario(sensor=quiet_sensor(bias=np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])))
    sim = SimulatedUR10e(sc)
    assert sim.set_payload(sc.payload.mass, sc.payload.com)  # re-zeroes: the bias is gone
    for q in (HOME_Q + np.array([0.0, 0.1, -0.2, 0.3, 0.4, 0.5]), HOME_Q - 0.3):
        assert sim.move_j(q)
        while not sim.motion_done:
            sim.tick()
        settle(sim, 0.02)
        assert np.allclose(sim.tcp_force(), 0.0, atol=1e-9)


def test_zeroing_holds_the_offset_in_the_sensor_frame() -> None:
    bias = np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])
    sc = make_scenario(sensor=quiet_sensor(bias=bias))
    sim = SimulatedUR10e(sc)
    settle(sim, 0.01)
    r_a = rot_of(sim.tcp_pose())
    assert np.allclose(sim.ft_raw_wrench(), static_wrench(sc.payload, r_a) + blockrot(r_a, bias), atol=1e-9)
    assert sim.zero_ft_sensor()
    sim.tick()
    assert np.allclose(sim.ft_raw_wrench(), 0.0, atol=1e-9)
    assert np.allclose(sim.tcp_force(), 0.0, atol=1e-9)
    assert sim.move_j(HOME_Q + np.array([0.0, 0.2, -0.3, 0.5, 0.6, 0.7]))
    while not sim.motion_done:
        sim.tick()
    settle(sim, 0.02)
    r_b = rot_of(sim.tcp_pose())
    # reading_B = physics_B − B_B · B_Aᵀ · physics_A: the offset turned with the tool.
    expected = static_wrench(sc.payload, r_b) - blockrot(r_b @ r_a.T, static_wrench(sc.payload, r_a))
    assert np.allclose(sim.ft_raw_wrench(), expected, atol=1e-9)
    # set_payload zeroes too (the UR re-zeroes on a payload change).
    assert sim.set_payload(1.0, [0.0, 0.0, 0.05])
    sim.tick()
    assert np.allclose(sim.tcp_force(), 0.0, atol=1e-9)
    gt = sim.ground_truth()
    assert np.allclose(gt["sensor_bias_tcp"], np.array(gt["sensor_bias_configured_tcp"]) - gt["sensor_zero_offset_tcp"])


def test_noise_level_and_bias_at_rest() -> None:
    sc = make_scenario(sensor=quiet_sensor(force_noise_std=0.3, torque_noise_std=0.02,
                                           bias=np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])))
    sim = SimulatedUR10e(sc)
    raw = np.array([sim.tick().ft_raw_wrench for _ in range(4000)])
    r = rot_of(sim.tcp_pose())
    mean_expected = static_wrench(sc.payload, r) + blockrot(r, np.asarray(sc.sensor.bias))
    std = raw.std(axis=0)
    assert np.allclose(std[:3], 0.3, rtol=0.06) and np.allclose(std[3:], 0.02, rtol=0.06)
    assert np.all(np.abs(raw.mean(axis=0) - mean_expected) < 4 * std / math.sqrt(len(raw)))


def test_drift_is_a_random_walk_in_the_sensor_frame() -> None:
    sc = make_scenario(sensor=quiet_sensor(drift_std=(0.5, 0.05)))
    sims = [SimulatedUR10e(replace(sc, seed=s)) for s in range(30)]
    for sim in sims:
        settle(sim, 1.0)
    drift = np.array([sim.ground_truth()["sensor_drift_tcp"] for sim in sims])
    # After 1 s a random walk of 0.5 N/√s has σ = 0.5 N.
    assert 0.3 < drift[:, :3].std() < 0.7 and 0.03 < drift[:, 3:].std() < 0.07


def test_velocity_drag_artifact() -> None:
    k = 4.0
    a = SimulatedUR10e(make_scenario())
    b = SimulatedUR10e(make_scenario(sensor=quiet_sensor(velocity_drag=k)))
    targets = _translation_targets(a.tcp_pose(), 1.0, amp=0.03)
    for sa, sb in zip(run_servo(a, targets), run_servo(b, targets)):
        assert np.allclose(sb.ft_raw_wrench[:3] - sa.ft_raw_wrench[:3], -k * sa.tcp_speed[:3], atol=1e-9)


def test_spikes_rate_and_size() -> None:
    sc = make_scenario(sensor=quiet_sensor(spike_rate_hz=25.0, spike_force=80.0, spike_torque=10.0))
    sim = SimulatedUR10e(sc)
    base = sim.ft_raw_wrench()
    dev = np.array([sim.tick().ft_raw_wrench - base for _ in range(5000)])  # 10 s
    spiky = np.linalg.norm(dev[:, :3], axis=1) > 1e-6
    assert 250 - 4 * math.sqrt(250) < spiky.sum() < 250 + 4 * math.sqrt(250)
    assert np.allclose(np.linalg.norm(dev[spiky, :3], axis=1), 80.0)
    assert np.allclose(np.linalg.norm(dev[spiky, 3:], axis=1), 10.0)


# -------------------------------------------------------------------------------------------------- pushes


def test_constant_push_at_the_com() -> None:
    sc = make_scenario(pushes=(Push(start_s=0.1, duration_s=0.2, force=np.array([10.0, -4.0, 2.0]), profile="constant"),))
    sim = SimulatedUR10e(sc)
    rest = sim.ft_raw_wrench()
    r = rot_of(sim.tcp_pose())
    f = np.array([10.0, -4.0, 2.0])
    expected = np.concatenate([f, np.cross(r @ sc.payload.com, f)])
    for _ in range(200):
        s = sim.tick()
        inside = 0.1 - 1e-9 <= s.time < 0.3 - 1e-9
        assert np.allclose(s.true_external_wrench, expected if inside else 0.0, atol=1e-12)
        assert np.allclose(s.ft_raw_wrench - rest, s.true_external_wrench, atol=1e-9)


def test_half_sine_push_off_centre_with_couple() -> None:
    point = np.array([0.2, 0.1, 0.0])
    couple = np.array([0.0, 0.0, 1.5])
    sc = make_scenario(pushes=(Push(start_s=0.0, duration_s=0.4, force=np.array([0.0, 20.0, 0.0]), point=point,
                                    torque=couple),))
    sim = SimulatedUR10e(sc)
    r = rot_of(sim.tcp_pose())
    for _ in range(250):
        s = sim.tick()
        amp = math.sin(math.pi * s.time / 0.4) if s.time < 0.4 else 0.0
        f = amp * np.array([0.0, 20.0, 0.0])
        expected = np.concatenate([f, np.cross(r @ point, f) + amp * couple])
        assert np.allclose(s.true_external_wrench, expected, atol=1e-12)
        if abs(s.time - 0.2) < 1e-9:
            assert np.isclose(s.true_external_wrench[1], 20.0)


# ------------------------------------------------------------------------------------------------ servo and moves


def test_servo_l_lag_is_tens_of_ms() -> None:
    sim = SimulatedUR10e(make_scenario())
    start = sim.tcp_pose()
    speed = 0.05
    targets = []
    for k in range(1, 1001):
        p = start.copy()
        p[0] += speed * k * H
        targets.append(p)
    snaps = run_servo(sim, targets, lookahead=0.05, gain=500.0)
    # The actual x at time t equals the target of time t − lag: lag = Δx / v on the ramp.
    lag = (targets[-1][0] - snaps[-1].tcp_pose[0]) / speed
    assert 0.02 < lag < 0.1
    assert np.allclose(sim.commanded_pose, targets[-1])
    # target_TCP_pose is the controller's set-point: it trails the command, the joints track it closely.
    setpoint_lag = (targets[-1][0] - snaps[-1].target_tcp_pose[0]) / speed
    assert 0.02 < setpoint_lag < 0.1
    assert np.allclose(sim.kin.fk_pose(snaps[-1].target_q), snaps[-1].target_tcp_pose)
    tracking = np.array([np.linalg.norm(s.target_tcp_pose[:3] - s.tcp_pose[:3]) for s in snaps])
    assert tracking.max() < 1e-3 and tracking[-1] < 1.5 * speed * H  # one tick behind on the ramp
    # Tighter tracking with a shorter lookahead and a higher gain, looser with a longer one.
    sim2 = SimulatedUR10e(make_scenario())
    snaps2 = run_servo(sim2, targets, lookahead=0.03, gain=2000.0)
    lag2 = (targets[-1][0] - snaps2[-1].tcp_pose[0]) / speed
    sim3 = SimulatedUR10e(make_scenario())
    lag3 = (targets[-1][0] - run_servo(sim3, targets, lookahead=0.2, gain=100.0)[-1].tcp_pose[0]) / speed
    assert lag2 < lag < lag3


def test_bad_servo_targets_are_refused() -> None:
    sim = SimulatedUR10e(make_scenario())
    pose = sim.tcp_pose()
    assert not sim.servo_l(pose + np.nan, H, 0.05, 500.0)
    assert not sim.servo_l(pose[:3], H, 0.05, 500.0)
    far = pose.copy()
    far[:3] = [3.0, 0.0, 0.5]
    assert not sim.servo_l(far, H, 0.05, 500.0)  # out of reach: refused, nothing else happens
    assert not sim.protective_stopped and sim.servo_l(pose, H, 0.05, 500.0)


def test_servo_target_reached_at_rest() -> None:
    sim = SimulatedUR10e(make_scenario())
    target = sim.tcp_pose() + np.array([0.01, -0.02, 0.015, 0.0, 0.0, 0.0])
    for _ in range(500):
        assert sim.servo_l(target, H, 0.05, 500.0)
        sim.tick()
    assert np.allclose(sim.tcp_pose()[:3], target[:3], atol=1e-6)
    assert np.abs(sim.qd).max() < 1e-4


def test_servo_stop_decelerates_to_rest() -> None:
    sim = SimulatedUR10e(make_scenario())
    run_servo(sim, _translation_targets(sim.tcp_pose(), 0.6, amp=0.05))
    assert np.abs(sim.qd).max() > 0.05
    assert sim.servo_stop(5.0)
    settle(sim, 0.3)
    assert sim.at_rest and sim.motion_done


def test_move_j_and_move_l_reach_their_targets() -> None:
    robot = SimRobot(make_scenario(), rate_hz=125.0)
    q1 = HOME_Q + np.array([0.2, -0.1, 0.15, 0.1, -0.2, 0.3])
    t0 = robot.state().timestamp
    assert robot.move_j(q1, speed=1.0, acceleration=2.0)
    s = robot.state()
    assert np.allclose(s.q, q1, atol=1e-12) and np.allclose(s.qd, 0.0)
    # Trapezoid: 0.3 rad at 1 rad/s and 2 rad/s²: 0.5 s ramps … here triangular: 2·√(0.3/2) s.
    assert math.isclose(s.timestamp - t0, 2 * math.sqrt(0.3 / 2.0), abs_tol=2 * H)
    pose = s.tcp_pose + np.array([-0.05, 0.03, 0.02, 0.0, 0.0, 0.0])
    assert robot.move_l(pose, speed=0.1, acceleration=0.5)
    s = robot.state()
    assert np.allclose(s.tcp_pose, pose, atol=1e-8) and robot.sim.motion_done
    # Asynchronous: returns at once; the move finishes as time passes.
    assert robot.move_l(pose + np.array([0.0, 0.0, 0.02, 0, 0, 0]), 0.1, 0.5, asynchronous=True)
    assert not robot.sim.motion_done
    robot.advance(1.0)
    assert robot.sim.motion_done and np.isclose(robot.state().tcp_pose[2], pose[2] + 0.02, atol=1e-8)


def test_move_l_keeps_a_straight_line() -> None:
    sim = SimulatedUR10e(make_scenario())
    start = sim.tcp_pose()
    end = start + np.array([0.08, -0.05, 0.04, 0.0, 0.0, 0.0])
    assert sim.move_l(end, 0.2, 1.0)
    d = (end - start)[:3] / np.linalg.norm((end - start)[:3])
    while not sim.motion_done:
        s = sim.tick()
        off = s.tcp_pose[:3] - start[:3]
        assert np.linalg.norm(off - (off @ d) * d) < 1e-8


# ------------------------------------------------------------------------------------------------ safety and faults


def test_protective_stop_fault_and_unlock() -> None:
    sc = make_scenario(faults=(Fault("protective_stop", start_s=0.5),))
    sim = SimulatedUR10e(sc)
    start = sim.tcp_pose()
    results = []
    for k in range(1, 1001):
        p = start.copy()
        p[0] += 0.05 * k * H
        results.append((sim.time, sim.servo_l(p, H, 0.05, 500.0)))
        sim.tick()
    assert all(ok for t, ok in results if t < 0.5 - 1e-9)
    assert not any(ok for t, ok in results if t >= 0.5)
    assert sim.protective_stopped and sim.snapshot.protective_stopped
    assert sim.safety_status_bits & (1 << SAFETY_BIT_PROTECTIVE) and sim.safety_mode == 3
    assert sim.at_rest
    assert not sim.move_j(HOME_Q)
    stopped_at = 0.5  # the fault's time
    assert not sim.unlock_protective_stop()  # at rest, but as on a UR only 5 s after the stop
    while sim.time < stopped_at + 4.9:
        sim.tick()
    assert not sim.unlock_protective_stop()
    while sim.time < stopped_at + 5.0 + 1e-9:
        sim.tick()
    assert sim.unlock_protective_stop()
    assert not sim.protective_stopped and sim.move_j(HOME_Q)


def test_trigger_protective_stop_decelerates() -> None:
    sim = SimulatedUR10e(make_scenario())
    run_servo(sim, _translation_targets(sim.tcp_pose(), 0.6, amp=0.05))
    assert np.abs(sim.qd).max() > 0.05
    assert sim.trigger_protective_stop()
    assert not sim.servo_l(sim.tcp_pose(), H, 0.05, 500.0)
    assert not sim.unlock_protective_stop()  # still moving
    speeds = [np.abs(sim.tick().qd).max() for _ in range(100)]
    assert all(b <= a + 1e-12 for a, b in zip(speeds, speeds[1:]))
    assert speeds[-1] == 0.0


def test_joint_speed_limit_triggers_protective_stop() -> None:
    sim = SimulatedUR10e(make_scenario())
    q_far = sim.q + np.array([2.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(500):
        if not sim.servo_j(q_far, H, 0.03, 2000.0):
            break
        sim.tick()
    assert sim.protective_stopped
    assert "speed limit" in sim.stop_reason and "joint 1" in sim.stop_reason


def test_joint_position_limit_triggers_protective_stop() -> None:
    q0 = HOME_Q.copy()
    q0[5] = 2 * math.pi - 0.01
    sim = SimulatedUR10e(make_scenario(initial_q=q0))
    target = q0.copy()
    target[5] += 0.05
    assert not sim.servo_j(target, H, 0.05, 500.0)
    assert sim.protective_stopped and "position limit" in sim.stop_reason


def test_nan_wrench_fault() -> None:
    sim = SimulatedUR10e(make_scenario(faults=(Fault("nan_wrench", start_s=0.2, duration_s=0.1),)))
    for _ in range(250):
        s = sim.tick()
        inside = 0.2 - 1e-9 <= s.time < 0.3 - 1e-9
        assert np.all(np.isnan(s.ft_raw_wrench)) == inside and np.all(np.isnan(s.tcp_force)) == inside
        assert np.all(np.isfinite(s.tcp_pose))


def test_missing_wrench_fault_repeats_the_last_sample() -> None:
    sc = make_scenario(sensor=quiet_sensor(force_noise_std=0.3, torque_noise_std=0.02),
                       faults=(Fault("missing_wrench", start_s=0.2, duration_s=0.1),))
    sim = SimulatedUR10e(sc)
    snaps = [sim.tick() for _ in range(250)]
    before = [s for s in snaps if s.time < 0.2 - 1e-9][-1]
    inside = [s for s in snaps if 0.2 - 1e-9 <= s.time < 0.3 - 1e-9]
    after = [s for s in snaps if s.time >= 0.3 - 1e-9][:5]
    assert len(inside) == 50
    assert all(np.array_equal(s.ft_raw_wrench, before.ft_raw_wrench) for s in inside)
    assert all(np.array_equal(s.tcp_force, before.tcp_force) for s in inside)
    assert not any(np.array_equal(s.ft_raw_wrench, before.ft_raw_wrench) for s in after)


def test_spike_burst_fault() -> None:
    sim = SimulatedUR10e(make_scenario(faults=(Fault("spike_burst", start_s=0.1, duration_s=0.05, magnitude=60.0),)))
    rest = sim.ft_raw_wrench()
    for _ in range(100):
        s = sim.tick()
        dev = np.linalg.norm(s.ft_raw_wrench[:3] - rest[:3])
        assert np.isclose(dev, 60.0) if 0.1 - 1e-9 <= s.time < 0.15 - 1e-9 else dev < 1e-9


def test_disconnect_freezes_readouts_and_stops_the_robot() -> None:
    robot = SimRobot(make_scenario(faults=(Fault("disconnect", start_s=0.3),)), rate_hz=500.0)
    start = robot.state().tcp_pose
    last_ok = None
    for k in range(1, 301):
        t0 = robot.init_period()
        p = start.copy()
        p[1] += 0.05 * k * H
        ok = robot.servo_l(p, 0, 0, H, 0.05, 500.0)
        if ok:
            last_ok = robot.state()
        robot.wait_period(t0)
    s = robot.state()
    assert not robot.is_connected() and not s.connected
    assert math.isclose(s.timestamp, 0.298, abs_tol=1e-9)  # the last sample received
    assert last_ok is not None and last_ok.timestamp < 0.3
    assert robot.sim.time > 0.59  # the engine went on
    assert not robot.servo_l(start, 0, 0, H, 0.05, 500.0) and not robot.zero_ft_sensor()
    assert robot.sim.at_rest  # the robot stopped on its own


def test_disconnect_with_duration_comes_back() -> None:
    sim = SimulatedUR10e(make_scenario(faults=(Fault("disconnect", start_s=0.1, duration_s=0.1),)))
    seen = []
    for _ in range(150):
        sim.tick()
        seen.append((sim.time, sim.connected))
    assert all(c for t, c in seen if t < 0.1 - 1e-9)
    assert not any(c for t, c in seen if 0.1 - 1e-9 <= t < 0.2 - 1e-9)
    assert all(c for t, c in seen if t >= 0.2 - 1e-9)
    assert math.isclose(sim.snapshot.time, 0.3, abs_tol=1e-9)


def test_late_cycles_stretch_the_period() -> None:
    robot = SimRobot(make_scenario(faults=(Fault("late_cycles", start_s=0.2, duration_s=0.1, magnitude=0.004),)),
                     rate_hz=125.0)
    stamps = [robot.state().timestamp]
    for _ in range(60):
        t0 = robot.init_period()
        robot.wait_period(t0)
        stamps.append(robot.state().timestamp)
    periods = np.diff(stamps)
    starts = np.array(stamps[:-1])
    late = (starts >= 0.2 - 1e-9) & (starts < 0.3 - 1e-9)
    assert late.sum() > 5
    assert np.allclose(periods[late], 0.012) and np.allclose(periods[~late], 0.008)


def test_long_unpaced_runs_keep_whole_periods() -> None:
    """60 s of 125 Hz periods, unpaced, advance the engine by exactly 4 ticks each (from t ≈ 41 s on a
    float deadline summed period by period turned 35 of them into 5 ticks: late periods nobody had), and 200 Hz
    keeps the ideal schedule of 2.5 ticks (3, 2, 3, 2, … : period k ends at tick ceil(2.5 k))."""
    for rate, n, expected in ((125.0, 7500, lambda k: 4 * k), (200.0, 2000, lambda k: math.ceil(2.5 * k))):
        robot = SimRobot(make_scenario(), rate_hz=rate)
        ticks = []
        for _ in range(n):
            robot.wait_period(robot.init_period())
            ticks.append(robot.sim.time / robot.sim.tick_s)
        ticks_arr = np.array(ticks)
        assert np.allclose(ticks_arr, np.round(ticks_arr), atol=1e-6)
        assert np.round(ticks_arr).astype(int).tolist() == [expected(k) for k in range(1, n + 1)], rate


# ------------------------------------------------------------------------------------------------ backend


def _record(scenario: Scenario) -> np.ndarray:
    robot = SimRobot(scenario, rate_hz=125.0)
    robot.set_payload(0.0, [0.0, 0.0, 0.0])
    start = robot.state().tcp_pose
    rows = []
    for k in range(150):
        t0 = robot.init_period()
        p = start.copy()
        p[2] += 0.02 * math.sin(2 * math.pi * k / 125.0)
        robot.servo_l(p, 0, 0, 1 / 125.0, 0.05, 500.0)
        robot.wait_period(t0)
        s = robot.state()
        rows.append(np.concatenate([s.tcp_force, s.ft_raw_wrench, s.q, s.true_external_wrench]))
    return np.array(rows)


def test_deterministic_for_a_seed() -> None:
    sc = replace(load_scenario(), sensor=replace(load_scenario().sensor, spike_rate_hz=2.0),
                 pushes=(Push(start_s=0.3, duration_s=0.4, force=np.array([5.0, 0.0, 0.0])),))
    a, b = _record(sc), _record(sc)
    assert np.array_equal(a, b)
    c = _record(replace(sc, seed=sc.seed + 1))
    assert not np.array_equal(a[:, :12], c[:, :12])
    assert np.array_equal(a[:, 12:18], c[:, 12:18])  # the motion itself does not depend on the sensor noise


def test_sim_robot_interface() -> None:
    sc = load_scenario()
    robot = SimRobot(sc, rate_hz=125.0)
    t0 = robot.init_period()
    assert t0 == 0.0
    robot.wait_period(t0)
    assert math.isclose(robot.state().timestamp, 0.008)
    d = robot.describe()
    assert d["backend"] == "sim" and d["scenario"] == sc.name and d["seed"] == sc.seed
    gt = robot.ground_truth()
    assert gt["payload"]["mass"] == sc.payload.mass and len(gt["sensor_bias_tcp"]) == 6
    assert np.allclose(gt["payload"]["inertia"], sc.payload.inertia)
    s = robot.state()
    assert s.true_external_wrench is not None and s.connected and not s.protective_stopped
    assert robot.get_robot_mode() == 7 and robot.get_safety_mode() == 1
    with robot:
        pass


def test_watchdog_stops_the_robot_when_not_kicked() -> None:
    """ur_rtde's watchdog watches writes of input_int_register_0: a servoL (or a kick) feeds it; silence stops."""
    robot = SimRobot(make_scenario(), rate_hz=125.0)
    assert robot.set_watchdog(50.0)  # fed at least every 20 ms
    start = robot.state().tcp_pose
    for k in range(1, 20):  # servoL alone, 8 ms apart, keeps it fed
        t0 = robot.init_period()
        p = start.copy()
        p[0] += 0.05 * k / 125.0
        assert robot.servo_l(p, 0, 0, 1 / 125.0, 0.05, 500.0)
        robot.wait_period(t0)
    for _ in range(3):  # a kick alone also feeds it
        t0 = robot.init_period()
        assert robot.kick_watchdog()
        robot.wait_period(t0)
    assert not robot.watchdog_expired
    for _ in range(3):  # 24 ms of silence > 20 ms
        robot.wait_period(robot.init_period())
    assert robot.watchdog_expired
    assert not robot.servo_l(p, 0, 0, 1 / 125.0, 0.05, 500.0)
    robot.advance(0.5)
    assert robot.sim.at_rest


def test_realtime_pacing_follows_the_wall_clock() -> None:
    import time

    robot = SimRobot(make_scenario(), rate_hz=125.0, realtime=True)
    wall0 = time.perf_counter()
    stamps = []
    for k in range(10):
        t0 = robot.init_period()
        if k == 5:
            time.sleep(0.03)  # a slow cycle: the robot's clock does not wait
        robot.wait_period(t0)
        stamps.append(robot.state().timestamp)
    wall = time.perf_counter() - wall0
    assert wall >= stamps[-1] - 1e-3  # never ahead of the wall clock
    assert np.diff(stamps).max() > 0.02  # the slow cycle shows as a jump (a normal period is 0.008 s)


def test_open_robot_defaults_to_the_simulator() -> None:
    from control.robot.registry import open_robot

    robot = open_robot(None)
    assert isinstance(robot, SimRobot) and robot.describe()["backend"] == "sim"


def test_fault_scenario_file_end_to_end() -> None:
    """configs/scenarios/sim_faults.yaml through load_scenario and SimRobot at 125 Hz: each fault shows up."""
    from configs import SCENARIO_DIR

    sc = load_scenario(SCENARIO_DIR / "sim_faults.yaml")
    robot = SimRobot(sc, rate_hz=125.0)
    rows = []
    for _ in range(int(2.8 * 125)):
        t0 = robot.init_period()
        robot.wait_period(t0)
        s = robot.state()
        rows.append((robot.sim.time, s))
    def at(t0: float, t1: float) -> list:
        return [s for t, s in rows if t0 - 1e-9 <= t < t1 - 1e-9]
    assert any(np.linalg.norm(s.true_external_wrench) > 10.0 for s in at(0.1, 0.3))
    assert all(np.isnan(s.ft_raw_wrench).all() for s in at(0.5, 0.55))
    stale = at(0.7, 0.75)
    assert all(np.array_equal(s.ft_raw_wrench, stale[0].ft_raw_wrench) for s in stale)
    assert any(np.linalg.norm(s.ft_raw_wrench[:3] - rows[0][1].ft_raw_wrench[:3]) > 100.0 for s in at(0.9, 0.92))
    stamps = np.array([s.timestamp for t, s in rows if t < 1.9])
    assert np.isclose(np.diff(stamps).max(), 0.012) and np.isclose(np.diff(stamps).min(), 0.008)
    assert all(s.protective_stopped for s in at(1.5, 2.0)) and not any(s.protective_stopped for s in at(0.0, 1.49))
    frozen = at(2.0, 2.5)
    assert all(not s.connected for s in frozen) and len({s.timestamp for s in frozen}) == 1
    assert all(s.connected for s in at(2.5, 2.8))


def test_deferred_readings_equal_eager_ones() -> None:
    """SimRobot computes a tick's readings only when read; an engine publishing every tick gives the same values."""
    from configs import SCENARIO_DIR

    sc = load_scenario(SCENARIO_DIR / "sim_faults.yaml")
    sc = replace(sc, sensor=replace(sc.sensor, spike_rate_hz=20.0, velocity_drag=3.0))
    robot = SimRobot(sc, rate_hz=125.0)
    eager = SimulatedUR10e(sc)
    start = robot.state().tcp_pose
    for k in range(1, 330):
        p = start.copy()
        p[0] += 0.02 * math.sin(2 * math.pi * k / 125.0)
        t0 = robot.init_period()
        ok = robot.servo_l(p, 0, 0, 1 / 125.0, 0.05, 500.0)
        assert ok == eager.servo_l(p, 1 / 125.0, 0.05, 500.0)
        if k == 100:
            assert robot.zero_ft_sensor() and eager.zero_ft_sensor()
        robot.wait_period(t0)
        while eager.time < robot.sim.time - 1e-9:
            snap = eager.tick()
        lazy = robot.sim.snapshot
        assert lazy.time == snap.time and lazy.protective_stopped == snap.protective_stopped, k
        for name in ("q", "qd", "tcp_pose", "tcp_speed", "target_tcp_pose", "tcp_force", "ft_raw_wrench",
                     "true_external_wrench"):
            assert np.array_equal(getattr(lazy, name), getattr(snap, name), equal_nan=True), (k, name)


def test_rate_that_does_not_divide_500_hz_keeps_its_mean() -> None:
    robot = SimRobot(make_scenario(), rate_hz=200.0)
    stamps = [robot.state().timestamp]
    for _ in range(100):
        t0 = robot.init_period()
        robot.wait_period(t0)
        stamps.append(robot.state().timestamp)
    periods = np.round(np.diff(stamps), 9)
    assert set(periods.tolist()) == {0.004, 0.006}
    assert math.isclose(stamps[-1] - stamps[0], 100 / 200.0, abs_tol=0.002)
