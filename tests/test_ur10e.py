"""trajectories.ur10e against a plain DH product and finite differences of its own forward kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix
from trajectories.ur10e import DH_A, DH_ALPHA, DH_D, HOME_Q, IKError, UR10eModel


@pytest.fixture(scope="module")
def model() -> UR10eModel:
    return UR10eModel()


def _dh_fk(q: np.ndarray) -> np.ndarray:
    """4×4 flange pose: Π_i Rz(q_i)·Tz(d_i)·Tx(a_i)·Rx(α_i), UR's standard DH convention, written out."""
    t = np.eye(4)
    for i in range(6):
        ct, st = math.cos(q[i]), math.sin(q[i])
        ca, sa = math.cos(DH_ALPHA[i]), math.sin(DH_ALPHA[i])
        t = t @ np.array([
            [ct, -st * ca, st * sa, DH_A[i] * ct],
            [st, ct * ca, -ct * sa, DH_A[i] * st],
            [0.0, sa, ca, DH_D[i]],
            [0.0, 0.0, 0.0, 1.0],
        ])
    return t


def _workspace_samples(n: int, seed: int = 0) -> np.ndarray:
    """Joint configurations around the home pose, away from the elbow and wrist singularities."""
    rng = np.random.default_rng(seed)
    qs = HOME_Q + rng.uniform(-0.8, 0.8, size=(n, 6))
    qs[:, 2] = np.sign(HOME_Q[2]) * rng.uniform(0.4, 2.6, size=n)  # elbow bent, same branch as home
    qs[:, 4] = -rng.uniform(0.4, 2.7, size=n)  # wrist 5 away from 0 and −π
    return qs


def test_published_dh_parameters() -> None:
    assert DH_D == (0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655)
    assert DH_A == (0.0, -0.6127, -0.57155, 0.0, 0.0, 0.0)


def test_fk_matches_dh_product(model: UR10eModel) -> None:
    for q in np.vstack([np.zeros(6), HOME_Q, _workspace_samples(50)]):
        r, p = model.fk(q)
        t = _dh_fk(q)
        assert np.allclose(r, t[:3, :3], atol=1e-12)
        assert np.allclose(p, t[:3, 3], atol=1e-12)
        pose = model.fk_pose(q)
        assert np.allclose(rotvec_to_matrix(pose[3:]), t[:3, :3], atol=1e-12)


def test_fk_zero_configuration_closed_form(model: UR10eModel) -> None:
    """At q = 0 the arm is stretched along −X: x = a2 + a3, y = −(d4 + d6), z = d1 − d5."""
    _r, p = model.fk(np.zeros(6))
    assert np.allclose(p, [DH_A[1] + DH_A[2], -(DH_D[3] + DH_D[5]), DH_D[0] - DH_D[4]], atol=1e-12)


def test_ik_round_trip_over_workspace(model: UR10eModel) -> None:
    rng = np.random.default_rng(7)
    for q in _workspace_samples(60, seed=2):
        pose = model.fk_pose(q)
        seed = q + rng.normal(0.0, 0.05, size=6)
        q_ik = model.ik(pose, seed)
        r_ik, p_ik = model.fk(q_ik)
        assert np.allclose(p_ik, pose[:3], atol=1e-9)
        assert np.linalg.norm(matrix_to_rotvec(r_ik @ rotvec_to_matrix(pose[3:]).T)) < 1e-9
        # The branch nearest the seed is the original configuration.
        assert np.allclose(q_ik, q, atol=1e-7)


def test_ik_streamed_targets_converge(model: UR10eModel) -> None:
    """Small target changes (a servoL stream) solve to full precision from the previous solution."""
    q = HOME_Q.copy()
    pose0 = model.fk_pose(q)
    for k in range(200):
        pose = pose0 + np.array([0.05 * math.sin(0.05 * k), 0.0002 * k, 0.0, 0.0, 0.0, 0.0])
        q = model.ik(pose, q, tolerance=1e-9)
        assert np.allclose(model.fk(q)[1], pose[:3], atol=1e-8)


def test_ik_unreachable_raises(model: UR10eModel) -> None:
    pose = model.fk_pose(HOME_Q)
    pose[:3] = [2.5, 0.0, 0.5]
    with pytest.raises(IKError, match="out of reach"):
        model.ik(pose, HOME_Q)


def test_jacobian_matches_finite_differences(model: UR10eModel) -> None:
    eps = 1e-6
    for q in _workspace_samples(10, seed=5):
        jac = model.jacobian(q)
        num = np.zeros((6, 6))
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = eps
            r_p, p_p = model.fk(q + dq)
            r_m, p_m = model.fk(q - dq)
            num[:3, i] = (p_p - p_m) / (2 * eps)
            num[3:, i] = matrix_to_rotvec(r_p @ r_m.T) / (2 * eps)
        assert np.allclose(jac, num, atol=1e-7)


def _omega_fd(model: UR10eModel, qfun, t: float, d: float) -> np.ndarray:
    """World angular velocity from rotations: S(ω) ≈ log(R(t+d)·R(t−d)ᵀ)/(2d)."""
    r_p, _ = model.fk(qfun(t + d))
    r_m, _ = model.fk(qfun(t - d))
    return matrix_to_rotvec(r_p @ r_m.T) / (2 * d)


def test_tcp_twist_and_acceleration_match_finite_differences(model: UR10eModel) -> None:
    """Along q(t) = q0 + v·t + ½·a·t², the classical acceleration is p̈ and α = ω̇ at t = 0."""
    rng = np.random.default_rng(11)
    for q0 in _workspace_samples(6, seed=9):
        v, a = rng.normal(0.0, 0.6, size=(2, 6))

        def qfun(t: float, q0=q0, v=v, a=a) -> np.ndarray:
            return q0 + v * t + 0.5 * a * t * t

        h = 1e-4
        p_p, p_0, p_m = (model.fk(qfun(t))[1] for t in (h, 0.0, -h))
        acc = model.tcp_acceleration(q0, v, a)
        twist = model.tcp_twist(q0, v)
        assert np.allclose(twist[:3], (p_p - p_m) / (2 * h), atol=1e-7)
        assert np.allclose(twist[3:], _omega_fd(model, qfun, 0.0, 1e-6), atol=1e-7)
        assert np.allclose(acc[:3], (p_p - 2 * p_0 + p_m) / h**2, atol=2e-5)
        alpha = (_omega_fd(model, qfun, h, 1e-6) - _omega_fd(model, qfun, -h, 1e-6)) / (2 * h)
        assert np.allclose(acc[3:], alpha, atol=5e-5)


def test_singularity_margins() -> None:
    q = HOME_Q.copy()
    q[2], q[4] = 0.05, -math.pi + 0.1
    assert math.isclose(UR10eModel.elbow_margin(q), 0.05, abs_tol=1e-12)
    assert math.isclose(UR10eModel.wrist_margin(q), 0.1, abs_tol=1e-12)
    assert math.isclose(UR10eModel.elbow_margin(HOME_Q), math.pi - 1.9, abs_tol=1e-12)
