"""``engine: mujoco`` behind the simulator's one state machine: the independence check, faults, determinism.

The independence check: one commanded sweep on both engines, each engine's F/T reading compared with the rigid-body
wrench ``F = m(g − a_c)``, ``τ = c_w × F − (I_w α + ω × I_w ω)`` evaluated on that engine's own *actual* motion,
taken from its published poses alone (central differences of the CoM position and of the rotation). The kinematic
engine computes its reading with the project's Newton–Euler (:func:`control.payload.sensor_wrench`); the MuJoCo
engine's is MuJoCo's own sensor. Both must match the physics of their motion within 1 % RMS of the inertial signal.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from control.config import Fault, Push, Scenario, SensorArtefactParams, SensorModel, load_scenario
from control.robot.sim.engine import SimulatedUR10e
from trajectories.frames import GRAVITY

BASE = load_scenario()  # the default mock-up: 7.2 kg, CoM off every axis, full inertia
QUIET = SensorModel(force_noise_std=0.0, torque_noise_std=0.0, bias=np.zeros(6), drift_std=(0.0, 0.0),
                    spike_rate_hz=0.0)


def _scenario(engine: str, **changes) -> Scenario:
    return dataclasses.replace(BASE, engine=engine, **changes)


def _sweep(sim: SimulatedUR10e, seconds: float, axis_amplitude: np.ndarray, frequency_hz: float = 0.5
           ) -> list:
    """servoL every 2 ms tick along a sinusoid (position ``A sin(2π f t)`` per axis, rotation about the tool axes)
    ramped in over 1 s; returns the snapshots."""
    start = sim.tcp_pose()
    r0 = pin.exp3(start[3:])
    snaps = []
    for k in range(int(round(seconds / sim.tick_s))):
        t = (k + 1) * sim.tick_s
        s = math.sin(2.0 * math.pi * frequency_hz * t) * min(1.0, t)
        target = start.copy()
        target[:3] += s * axis_amplitude[:3]
        target[3:] = pin.log3(r0 @ pin.exp3(s * axis_amplitude[3:]))
        assert sim.servo_l(target, sim.tick_s, 0.05, 500.0), sim.stop_reason
        snaps.append(sim.tick())
    return snaps


def _physics_of_the_motion(snaps: list, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(reading, expected)`` at the inner samples: the rigid-body wrench of the true payload on the motion of the
    published poses (finite differences only)."""
    m, c, inertia = BASE.payload.mass, BASE.payload.com, BASE.payload.inertia
    pose = np.array([s.tcp_pose for s in snaps])
    rot = np.array([pin.exp3(r) for r in pose[:, 3:]])
    com = pose[:, :3] + rot @ c
    a_c = (com[2:] - 2.0 * com[1:-1] + com[:-2]) / h**2
    # ω at the midpoints between samples, from the rotation increments (world axes); ω and α at the samples.
    w_mid = np.array([pin.log3(rot[k + 1] @ rot[k].T) / h for k in range(len(rot) - 1)])
    omega = 0.5 * (w_mid[1:] + w_mid[:-1])
    alpha = (w_mid[1:] - w_mid[:-1]) / h
    force = m * (GRAVITY - a_c)
    torque = []
    for k in range(len(force)):
        r = rot[k + 1]
        i_w = r @ inertia @ r.T
        torque.append(np.cross(r @ c, force[k]) - (i_w @ alpha[k] + np.cross(omega[k], i_w @ omega[k])))
    expected = np.hstack([force, np.array(torque)])
    reading = np.array([s.ft_raw_wrench for s in snaps])[1:-1]
    return reading, expected


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_each_engine_reads_the_physics_of_its_own_motion(engine: str) -> None:
    sim = SimulatedUR10e(_scenario(engine, sensor=QUIET))  # not zeroed: the raw reading is the physics itself
    amplitude = np.array([0.10, -0.05, 0.04, 0.15, -0.1, 0.2])  # m, rad
    snaps = _sweep(sim, 3.0, amplitude, frequency_hz=0.7)
    reading, expected = _physics_of_the_motion(snaps, sim.tick_s)
    static = np.array([s.ft_raw_wrench for s in snaps])  # the weight rotates with the flange: keep it in
    inertial_f = expected[:, :3] - BASE.payload.mass * GRAVITY
    assert np.sqrt(np.mean(inertial_f**2)) > 1.0  # N: a real motion
    for part, sl in (("force", slice(0, 3)), ("torque", slice(3, 6))):
        err = np.sqrt(np.mean((reading[:, sl] - expected[:, sl]) ** 2))
        signal = np.sqrt(np.mean((expected[:, sl] - expected[:, sl].mean(axis=0)) ** 2))
        print(f"{engine} {part}: RMS error {err:.2e}, RMS signal {signal:.3f}, ratio {err / signal:.2e}")
        assert err < 0.01 * signal, (engine, part, err, signal)
    assert static.shape[0] == len(snaps)


def test_the_two_engines_move_differently_but_both_follow_the_command() -> None:
    """The dynamic arm is not the kinematic one (it trails by its stiffness and dynamics), yet tracks the stream."""
    amplitude = np.array([0.10, 0.0, 0.0, 0.0, 0.0, 0.0])
    poses = {}
    for engine in ("kinematic", "mujoco"):
        sim = SimulatedUR10e(_scenario(engine, sensor=QUIET))
        sim.set_payload(BASE.payload.mass, BASE.payload.com)
        for _ in range(250):  # the dynamic arm settles from its sag under the unconfigured payload (at start-up)
            sim.tick()
        poses[engine] = np.array([s.tcp_pose[:3] for s in _sweep(sim, 2.0, amplitude)])
    gap = np.abs(poses["mujoco"] - poses["kinematic"]).max()
    print(f"largest gap between the engines' flange positions: {gap * 1e3:.2f} mm")
    assert 1e-5 < gap < 5e-3, gap  # m: different arms, the same command


def _push_scenario(engine: str, seed: int) -> Scenario:
    return _scenario(engine, seed=seed, pushes=(Push(start_s=0.1, duration_s=0.2, force=np.array([20.0, 0, 0])),))


def test_mujoco_engine_is_deterministic_per_seed() -> None:
    runs = []
    for seed in (3, 3, 4):
        sim = SimulatedUR10e(_push_scenario("mujoco", seed))
        sim.set_payload(BASE.payload.mass, BASE.payload.com)
        runs.append(np.array([np.concatenate([s.q, s.ft_raw_wrench]) for s in (sim.tick() for _ in range(300))]))
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0][:, 6:], runs[2][:, 6:])  # another seed, other sensor noise
    np.testing.assert_allclose(runs[0][:, :6], runs[2][:, :6], atol=1e-12)  # the same physics


def test_a_push_moves_the_held_mujoco_arm_and_not_the_kinematic_one() -> None:
    moved = {}
    for engine in ("kinematic", "mujoco"):
        sim = SimulatedUR10e(_push_scenario(engine, 0))
        sim.set_payload(BASE.payload.mass, BASE.payload.com)
        p0 = sim.tcp_pose()[:3]
        snaps = [sim.tick() for _ in range(150)]  # until 0.3 s, the push's end
        moved[engine] = max(s.tcp_pose[0] - p0[0] for s in snaps)
    assert moved["kinematic"] == 0.0
    assert moved["mujoco"] > 1e-5  # m: it gives way along +X, the push's direction


def test_tz_crosstalk_tracks_the_actual_wrist3_speed_on_the_mujoco_arm() -> None:
    """Tz crosstalk ``V·q̇₆`` with ``q̇₆`` the MuJoCo arm's actual wrist-3 speed, not the servo reference's.

    The same moveJ twice, the term on and off (the sensor never moves the arm): in ``{T}`` the readings differ by
    exactly ``V`` times the published (actual) ``q̇₆``. The reference ``target_qd`` differs from it while the arm
    lags (the engine's ``arm.reference_qd``: RTDE publishes no such value), so a crosstalk fed with it misses by ``V·|q̇_ref − q̇|``."""
    viscous = np.zeros((6, 6))
    viscous[5, 5] = 0.5  # N·m per rad/s
    sims = [SimulatedUR10e(_scenario("mujoco", sensor=dataclasses.replace(
        QUIET, artefacts=SensorArtefactParams(crosstalk_viscous=v)))) for v in (viscous, np.zeros((6, 6)))]
    target = BASE.initial_q + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.8])
    for sim in sims:
        assert sim.move_j(target, speed=1.5, acceleration=8.0)
    worst_actual = worst_reference = 0.0
    for _ in range(400):
        on, off = (sim.tick() for sim in sims)
        np.testing.assert_array_equal(on.q, off.q)
        rot = pin.exp3(on.tcp_pose[3:])
        tz = (rot.T @ (on.ft_raw_wrench[3:] - off.ft_raw_wrench[3:]))[2]
        worst_actual = max(worst_actual, abs(tz - 0.5 * on.qd[5]))
        worst_reference = max(worst_reference, abs(tz - 0.5 * sims[0].arm.reference_qd[5]))
    assert worst_actual < 1e-9
    assert worst_reference > 1e-4  # N·m: the arm's speed is not the reference's (the check can tell them apart)


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_faults_work_the_same_on_both_engines(engine: str) -> None:
    sim = SimulatedUR10e(_scenario(engine, faults=(Fault("protective_stop", 0.5), Fault("nan_wrench", 0.2, 0.01))))
    sim.set_payload(BASE.payload.mass, BASE.payload.com)
    snaps = _sweep_until_refused(sim, 1.5)
    nan_rows = [s for s in snaps if 0.2 - 1e-9 <= s.time < 0.21 - 1e-9]
    assert nan_rows and all(np.isnan(s.ft_raw_wrench).all() for s in nan_rows)
    assert sim.protective_stopped and "scenario fault" in sim.stop_reason
    assert not sim.servo_l(sim.tcp_pose(), 0.002, 0.05, 500.0)  # motion refused while stopped
    for _ in range(500):
        sim.tick()
    assert np.abs(sim.qd).max() < 1e-3  # brought to rest (the dynamic arm settles on its servo)
    # A target beyond a joint limit stops the robot on either engine.
    fresh = SimulatedUR10e(_scenario(engine))
    q = fresh.q
    q[5] = 7.0
    assert not fresh.servo_j(q, 0.002, 0.05, 500.0)
    assert fresh.protective_stopped


def _sweep_until_refused(sim: SimulatedUR10e, seconds: float) -> list:
    start = sim.tcp_pose()
    snaps = []
    for k in range(int(round(seconds / sim.tick_s))):
        target = start.copy()
        target[0] += 0.05 * math.sin(2.0 * math.pi * k * sim.tick_s)
        sim.servo_l(target, sim.tick_s, 0.05, 500.0)
        snaps.append(sim.tick())
    return snaps


def test_fake_ur_serves_the_mujoco_engine(tmp_path) -> None:
    """``control fake-ur --scenario`` with ``engine: mujoco``: the real ur_rtde client reads the dynamic arm, which
    starts sagged under the unconfigured 7.2 kg mock-up (setPayload 0), not at the scenario's initial joints."""
    import os

    import yaml

    from control.robot.fake_ur.harness import FakeURProcess

    rtde_receive = pytest.importorskip("rtde_receive")  # ur-rtde is a hard dependency; this only names the module
    host = f"127.0.0.{2 + os.getpid() % 250}"
    path = tmp_path / "mujoco.yaml"
    truth = BASE.payload
    path.write_text(yaml.safe_dump({"name": "mujoco", "engine": "mujoco", "seed": 0, "payload": {
        "mass": truth.mass, "com": truth.com.tolist(), "inertia": truth.inertia.tolist()}}), encoding="utf-8")
    expected_q = SimulatedUR10e(load_scenario(path)).q
    with FakeURProcess(path, host=host):
        rx = rtde_receive.RTDEReceiveInterface(host, 500.0)
        try:
            q = np.array(rx.getActualQ())
        finally:
            rx.disconnect()
    assert np.abs(expected_q - BASE.initial_q).max() > 1e-3  # rad: the sag
    np.testing.assert_allclose(q, expected_q, atol=1e-6)


@pytest.mark.parametrize("block, where", [
    ({"engine": "mujocco"}, "engine"),
    ({"engine": "mujoco", "arm": {"stiffness": [5000.0] * 5}}, "arm.stiffness"),
    ({"engine": "mujoco", "arm": {"damping": [300.0, 400.0, 300.0, 100.0, 100.0, 1500.0]}}, "arm.damping"),
    ({"engine": "mujoco", "arm": {"timestep_s": 0.002}}, "arm.timestep_s"),
    ({"engine": "mujoco", "arm": {"stifness": [1.0] * 6}}, "arm.stifness"),
])
def test_a_bad_engine_or_arm_block_is_named(tmp_path, block: dict, where: str) -> None:
    """One clear line naming the key (an unstable explicit step, (d + b)·h ≥ 2·armature, included)."""
    import yaml

    from control.config import ConfigError

    truth = BASE.payload
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"payload": {"mass": truth.mass, "com": truth.com.tolist(),
                                                "inertia": truth.inertia.tolist()}, **block}), encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert f": {where}:" in str(err.value) and "\n" not in str(err.value)
