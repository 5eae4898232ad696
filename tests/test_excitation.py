"""Optimal excitation: Fourier trajectory kinematics, the symbolic regressor, the optimised design's constraints and
information, saving/loading, and ``ident excite`` → ``ident fit`` on the simulator.

Checks are against independent math: finite differences, scipy's rotations, the payload's Newton–Euler wrench
(:func:`control.payload.sensor_wrench`), the fit's own regressor (:mod:`ident.regressor`) and the shared preflight.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from control.config import load_robot_limits, load_scenario
from control.payload import InertialParams, sensor_wrench
from ident.cli import main
from ident import design as ex
from ident.excitation_file import load_excitation, save_excitation
from ident.regressor import information_matrix as ident_information
from ident.regressor import wrench_regressor
from trajectories.fourier import FORMAT_NAME, ExcitationTrajectory, rest_constraint_matrix
from trajectories.preflight import preflight
from trajectories.sweeps import Trajectory
from trajectories.ur10e import UR10eModel

DURATION = 6.0  # s: one period, short enough for the suite


def _rotation_log(r: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(r).as_rotvec()


# ------------------------------------------------------------------------------------------------ kinematics


def _random_trajectory(seed: int = 1, harmonics: int = 4, period: float = 5.0, periods: int = 2,
                       symmetric: bool = False) -> ExcitationTrajectory:
    rng = np.random.default_rng(seed)
    c = rng.normal(0.0, 0.05, (6, 2 * harmonics))
    c[3:] *= 3.0
    if symmetric:
        c[:, :harmonics] = 0.0
    e = rest_constraint_matrix(period, harmonics)
    c = c - (c @ e.T) @ np.linalg.solve(e @ e.T, e)
    start = UR10eModel().fk_pose(load_robot_limits().home_q)
    return ExcitationTrajectory(start, period, periods, c)


def test_is_a_trajectory_and_rests_at_both_ends() -> None:
    traj = _random_trajectory()
    assert isinstance(traj, Trajectory)
    assert traj.duration == pytest.approx(10.0)
    s = traj.sample([0.0, traj.period, traj.duration, traj.duration + 1.0])
    for k in range(4):
        np.testing.assert_allclose(s.twist[k], 0.0, atol=1e-12)
        np.testing.assert_allclose(s.accel[k], 0.0, atol=1e-12)
        np.testing.assert_allclose(s.pose[k][:3], traj.start_pose[:3], atol=1e-12)
        r = Rotation.from_rotvec(s.pose[k][3:]) * Rotation.from_rotvec(traj.start_pose[3:]).inv()
        assert r.magnitude() < 1e-12


def test_derivatives_match_finite_differences() -> None:
    traj = _random_trajectory()
    h = 1e-5
    t = np.linspace(0.3, 9.7, 23)
    s0, sp, sm = traj.sample(t), traj.sample(t + h), traj.sample(t - h)
    # Linear velocity and acceleration.
    np.testing.assert_allclose((sp.pose[:, :3] - sm.pose[:, :3]) / (2 * h), s0.twist[:, :3], atol=1e-7)
    np.testing.assert_allclose((sp.twist[:, :3] - sm.twist[:, :3]) / (2 * h), s0.accel[:, :3], atol=1e-6)
    # Angular velocity from the rotations themselves: ω ≈ log(R(t+h) R(t−h)ᵀ) / 2h (world axes).
    for k in range(len(t)):
        rp = Rotation.from_rotvec(sp.pose[k, 3:]).as_matrix()
        rm = Rotation.from_rotvec(sm.pose[k, 3:]).as_matrix()
        np.testing.assert_allclose(_rotation_log(rp @ rm.T) / (2 * h), s0.twist[k, 3:], atol=1e-7)
    np.testing.assert_allclose((sp.twist[:, 3:] - sm.twist[:, 3:]) / (2 * h), s0.accel[:, 3:], atol=1e-6)


def test_rotation_is_composed_about_world_axes() -> None:
    traj = _random_trajectory()
    t = np.linspace(0.0, traj.duration, 17)
    theta = traj.axes(t)[0][:, 3:]
    r_start = Rotation.from_rotvec(traj.start_pose[3:])
    s = traj.sample(t)
    for k in range(len(t)):
        expected = Rotation.from_rotvec(theta[k]) * r_start  # R = exp(θ)·R_start
        got = Rotation.from_rotvec(s.pose[k, 3:])
        assert (got * expected.inv()).magnitude() < 1e-12


def test_symmetric_trajectory_is_even_in_time() -> None:
    traj = _random_trajectory(symmetric=True)
    t = np.linspace(0.0, traj.duration, 41)
    a, b = traj.sample(t), traj.sample(traj.duration - t)
    np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)
    np.testing.assert_allclose(a.twist, -b.twist, atol=1e-12)
    np.testing.assert_allclose(a.accel, b.accel, atol=1e-12)


# ------------------------------------------------------------------------------------------------ regressor


def _random_case(rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    r = Rotation.random(random_state=rng).as_matrix()
    return r, rng.normal(0, 2, 3), rng.normal(0, 1, 3), rng.normal(0, 4, 3)


def test_symbolic_regressor_matches_newton_euler_wrench() -> None:
    rng = np.random.default_rng(4)
    params = InertialParams(6.3, [0.11, -0.03, 0.05], [[0.31, 0.02, -0.01], [0.02, 0.42, 0.03], [-0.01, 0.03, 0.27]])
    bias = rng.normal(0, 1, 6)
    theta = np.concatenate([params.to_vector(), bias])
    cases = [_random_case(rng) for _ in range(8)]
    y = ex.casadi_regressor([c[0] for c in cases], [c[1] for c in cases], [c[2] for c in cases], [c[3] for c in cases])
    assert y.shape == (8, 6, 16)
    for k, (r, a, w, al) in enumerate(cases):
        expected = sensor_wrench(params, r, a, w, al)
        expected[:3] += r @ bias[:3]
        expected[3:] += r @ bias[3:]
        np.testing.assert_allclose(y[k] @ theta, expected, atol=1e-10)


def test_symbolic_regressor_matches_ident_regressor() -> None:
    rng = np.random.default_rng(5)
    cases = [_random_case(rng) for _ in range(6)]
    args = [np.array([c[i] for c in cases]) for i in range(4)]
    np.testing.assert_allclose(ex.casadi_regressor(*args), wrench_regressor(*args), atol=1e-12)
    samples = _random_trajectory().sample(np.linspace(0, 10, 200))
    # The optimiser's objective (the symbolic regressor, world axes, W = diag(σ_F⁻², σ_τ⁻²)) is the fit's information.
    rs = Rotation.from_rotvec(samples.pose[:, 3:]).as_matrix()
    y = ex.casadi_regressor(rs, samples.accel[:, :3], samples.twist[:, 3:], samples.accel[:, 3:])
    mine = np.einsum("nip,i,niq->pq", y, ex.noise_weights(0.3, 0.02), y)
    theirs = ident_information(rs, samples.accel[:, :3], samples.twist[:, 3:], samples.accel[:, 3:])
    np.testing.assert_allclose(mine, theirs, rtol=1e-9, atol=1e-9 * np.abs(theirs).max())


def test_predicted_std_is_the_inverse_information() -> None:
    a = np.random.default_rng(2).normal(size=(40, 16))
    m = a.T @ a
    np.testing.assert_allclose(ex.predicted_std(m), np.sqrt(np.diag(np.linalg.inv(m))), rtol=1e-8)


# ------------------------------------------------------------------------------------------------ design


@pytest.fixture(scope="module")
def design() -> ex.DesignResult:
    limits = ex.ExcitationLimits.from_robot(load_robot_limits())
    options = ex.DesignOptions(harmonics=4, grid_per_second=20.0, relinearisations=1, max_iter=60, tol=1e-4)
    return ex.optimise_excitation(DURATION, limits, 0.3, 0.02, rate_hz=500.0, options=options)


def test_design_satisfies_every_constraint_on_a_dense_grid(design: ex.DesignResult) -> None:
    robot = load_robot_limits()
    traj = design.trajectory
    # The shared preflight (IK, joint limits and speeds, singularity margins, box, TCP limits) at 500 Hz.
    report = preflight(traj, robot, 500.0)
    assert report.elbow_margin.min() >= robot.singularity_margin
    assert report.wrist_margin.min() >= robot.singularity_margin
    # And independently on a denser grid than the control rate.
    t = np.linspace(0.0, traj.duration, 12001)
    s = traj.sample(t)
    assert np.linalg.norm(s.twist[:, :3], axis=1).max() <= robot.max_tcp_speed
    assert np.linalg.norm(s.accel[:, :3], axis=1).max() <= robot.max_tcp_acceleration
    assert np.linalg.norm(s.twist[:, 3:], axis=1).max() <= robot.max_tcp_angular_speed
    assert np.linalg.norm(s.accel[:, 3:], axis=1).max() <= robot.max_tcp_angular_acceleration
    assert np.all(s.pose[:, :3] >= robot.workspace_min) and np.all(s.pose[:, :3] <= robot.workspace_max)
    r0 = Rotation.from_rotvec(traj.start_pose[3:])
    angles = (Rotation.from_rotvec(s.pose[:, 3:]) * r0.inv()).magnitude()
    assert angles.max() <= ex.ExcitationLimits.from_robot(robot).max_rotation + 1e-9
    model = UR10eModel()
    q = model.ik(s.pose[0], robot.home_q)
    for k in range(1, len(t), 4):
        q_next = model.ik(s.pose[k], q)
        qd = np.linalg.solve(model.jacobian(q_next), s.twist[k])
        assert np.all(np.abs(qd) <= robot.joint_speed_max)
        assert np.all(q_next >= robot.joint_position_min) and np.all(q_next <= robot.joint_position_max)
        q = q_next
    assert ex.check_trajectory(traj, ex.ExcitationLimits.from_robot(robot), rate_hz=1000.0) == []


def test_design_starts_and_ends_at_rest(design: ex.DesignResult) -> None:
    traj = design.trajectory
    s = traj.sample([0.0, traj.duration])
    np.testing.assert_allclose(s.twist, 0.0, atol=1e-12)
    np.testing.assert_allclose(s.accel, 0.0, atol=1e-12)
    np.testing.assert_allclose(s.pose[0], s.pose[1], atol=1e-12)
    np.testing.assert_allclose(s.pose[0][:3], UR10eModel().fk_pose(load_robot_limits().home_q)[:3], atol=1e-12)


def test_design_information_is_full_rank_and_improved(design: ex.DesignResult) -> None:
    traj = design.trajectory
    t = np.arange(int(traj.duration * 500)) / 500.0

    def info(tr: ExcitationTrajectory) -> np.ndarray:
        s = tr.sample(t)
        rs = Rotation.from_rotvec(s.pose[:, 3:]).as_matrix()
        return ident_information(rs, s.accel[:, :3], s.twist[:, 3:], s.accel[:, 3:])

    m = info(traj)
    d = np.sqrt(np.diag(m))
    assert np.linalg.matrix_rank(m / np.outer(d, d), tol=1e-8) == 16
    np.testing.assert_allclose(design.information, m, rtol=1e-8, atol=1e-10 * np.abs(m).max())
    # The initial guess the optimiser started from (same seed), evaluated independently.
    limits = ex.ExcitationLimits.from_robot(load_robot_limits())
    c0 = ex._initial_guess(traj.period, traj.harmonics, limits, 0, ex.DesignOptions().initial_fill)
    m0 = info(ExcitationTrajectory(traj.start_pose, traj.period, traj.periods, c0))
    improvement = np.linalg.slogdet(m)[1] - np.linalg.slogdet(m0)[1]
    assert improvement > 5.0  # log det: the design's confidence ellipsoid is e^2.5 ≈ 12× smaller in volume
    assert design.log_det == pytest.approx(np.linalg.slogdet(m)[1], abs=1e-6)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_save_and_load_round_trip(design: ex.DesignResult, tmp_path: Path, suffix: str) -> None:
    path = save_excitation(design.trajectory, tmp_path / f"traj{suffix}")
    text = path.read_text(encoding="utf-8")
    data = yaml.safe_load(text) if suffix == ".yaml" else json.loads(text)
    assert data["format"] == FORMAT_NAME and data["duration_s"] == pytest.approx(DURATION)
    loaded = load_excitation(path)
    t = np.linspace(0, DURATION, 301)
    a, b = design.trajectory.sample(t), loaded.sample(t)
    np.testing.assert_array_equal(a.pose, b.pose)
    np.testing.assert_array_equal(a.accel, b.accel)
    # A file whose coefficients do not start at rest is refused.
    data["coefficients"]["x"]["b"][0] += 0.01
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(ValueError, match="at rest"):
        load_excitation(bad)
    # An unknown key is refused at any depth, with the nearest known one as the fix.
    for where, key in (("", "period"), ("x", "bb")):
        typo = json.loads(text) if suffix == ".json" else yaml.safe_load(text)
        (typo["coefficients"][where] if where else typo)[key] = 1.0
        bad.write_text(json.dumps(typo), encoding="utf-8")
        with pytest.raises(ValueError, match=f"{'coefficients.x.' if where else ''}{key}: unknown key .did you mean"):
            load_excitation(bad)


# ------------------------------------------------------------------------------------------------ end to end


def test_excite_then_fit_recovers_products_of_inertia(design: ex.DesignResult, tmp_path: Path) -> None:
    traj_file = save_excitation(design.trajectory, tmp_path / "exc.yaml")
    log = tmp_path / "exc.csv"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["excite", "--trajectory", str(traj_file), "--out", str(log), "--settle", "0.3", "--quiet"]) == 0
    assert "predicted 1σ" in out.getvalue() and log.is_file()
    meta = yaml.safe_load(log.with_suffix(".meta.yaml").read_text(encoding="utf-8"))
    assert meta["produced_by"] == "ident excite" and meta["kind"] == "excitation"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["fit", str(log), "--method", "wls", "--json", "--dry-run", "--out", str(tmp_path / "m.yaml")]) == 0
    fit = json.loads(out.getvalue().strip().splitlines()[0])
    truth = load_scenario().payload
    predicted = ex.user_std(design.information, truth)
    inertia = np.array(fit["inertia"])
    for i, j in ((0, 1), (0, 2), (1, 2), (0, 0), (1, 1), (2, 2)):
        err = abs(inertia[i, j] - truth.inertia[i, j])
        assert err <= 4.0 * predicted.inertia_std[i, j], (i, j, err, predicted.inertia_std[i, j])
    assert abs(fit["mass"] - truth.mass) <= 4.0 * predicted.mass_std
    np.testing.assert_array_less(np.abs(np.array(fit["com"]) - truth.com), 4.0 * predicted.com_std)
    # The fit's own standard errors agree with the design's prediction (same noise model) within a factor 1.5.
    ratio = np.array(fit["inertia_std"]) / predicted.inertia_std
    assert np.all((ratio > 1 / 1.5) & (ratio < 1.5)), ratio


def test_excite_refuses_bad_input(tmp_path: Path) -> None:
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["excite", "--trajectory", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "a.csv")]) == 2
        assert main(["excite", "--robot", "10.0.0.1", "--scenario", "x.yaml"]) == 2
        assert main(["excite", "--out", str(tmp_path / "a.txt")]) == 2
    assert "missing.yaml" in err.getvalue()
    assert not (tmp_path / "a.csv").exists()


def test_noise_weights_need_positive_noise() -> None:
    np.testing.assert_allclose(ex.noise_weights(0.5, 0.01), [4, 4, 4, 1e4, 1e4, 1e4])
    with pytest.raises(ValueError, match="> 0"):
        ex.noise_weights(0.0, 0.02)


def test_excite_refuses_a_trajectory_of_another_duration(design: ex.DesignResult, tmp_path: Path) -> None:
    traj_file = save_excitation(design.trajectory, tmp_path / "exc.json")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["excite", "--trajectory", str(traj_file), "--duration", "7", "--out",
                     str(tmp_path / "a.csv")]) == 2
    assert "lasts 6 s" in err.getvalue() and not (tmp_path / "a.csv").exists()


def test_time_symmetric_design_cancels_first_order_latency_bias() -> None:
    """Least squares on a wrench delayed by δ is biased by δ·M⁻¹ Σ Yᵀ W Ẏ θ; that sum vanishes for an even trajectory."""
    theta = np.concatenate([load_scenario().payload.to_vector(), np.zeros(6)])
    w = np.array([1 / 0.09] * 3 + [1 / 0.0004] * 3)

    def latency_bias(traj: ExcitationTrajectory) -> np.ndarray:
        t = np.linspace(0.0, traj.duration, 2001)[:-1]  # whole periods, uniform: the sum over a period
        h = 1e-5

        def y_at(tt: np.ndarray) -> np.ndarray:
            s = traj.sample(tt)
            rs = Rotation.from_rotvec(s.pose[:, 3:]).as_matrix()
            return wrench_regressor(rs, s.accel[:, :3], s.twist[:, 3:], s.accel[:, 3:])

        y = y_at(t)
        y_dot = (y_at(t + h) - y_at(np.clip(t - h, 0, None))) / (2 * h)
        y_dot[0] = (y_at(t[:1] + h) - y_at(t[:1] + traj.duration - h))[0] / (2 * h)  # periodic at t = 0
        m = np.einsum("nip,i,niq->pq", y, w, y)
        return np.linalg.solve(m, np.einsum("nip,i,niq,q->p", y, w, y_dot, theta))[:10]

    even = latency_bias(_random_trajectory(seed=3, symmetric=True))
    general = latency_bias(_random_trajectory(seed=3, symmetric=False))
    assert np.abs(general).max() > 1e-3  # per second of delay: a 1 ms delay gives > 1e-6 in some parameter
    assert np.abs(even).max() < 1e-6 * np.abs(general).max() + 1e-12
