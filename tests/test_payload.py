"""control.payload against closed forms and a point-mass model of the same rigid body."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control.payload import (
    InertialParams,
    external_wrench_at_tcp,
    gravity_wrench,
    pseudo_inertia,
    sensor_wrench,
)
from trajectories.frames import GRAVITY, rotvec_to_matrix


def _cloud(seed: int, n: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Point masses (kg) at points of {T} (m): a rigid body whose parameters follow from their definitions."""
    rng = np.random.default_rng(seed)
    return rng.uniform(0.2, 1.0, size=n), rng.normal([0.1, -0.02, 0.03], 0.08, size=(n, 3))


def _params_of_cloud(masses: np.ndarray, points: np.ndarray) -> InertialParams:
    """m = Σm_i, c = Σm_i r_i / m, I_c = Σ m_i (|d_i|²·1 − d_i d_iᵀ), d_i = r_i − c."""
    m = float(masses.sum())
    c = (masses[:, None] * points).sum(axis=0) / m
    d = points - c
    inertia = sum(mi * (di @ di * np.eye(3) - np.outer(di, di)) for mi, di in zip(masses, d))
    return InertialParams(m, c, inertia)


def test_vector_round_trip_and_order() -> None:
    p = InertialParams(7.2, [0.118, -0.016, -0.012], [[0.38, 0.012, -0.008], [0.012, 0.51, 0.015], [-0.008, 0.015, 0.295]])
    v = p.to_vector()
    io = p.inertia_origin()
    assert np.allclose(v[:4], [7.2, 7.2 * 0.118, 7.2 * -0.016, 7.2 * -0.012])
    # pinocchio order: Ixx, Ixy, Iyy, Ixz, Iyz, Izz
    assert np.allclose(v[4:], [io[0, 0], io[0, 1], io[1, 1], io[0, 2], io[1, 2], io[2, 2]])
    back = InertialParams.from_vector(v)
    assert np.isclose(back.mass, p.mass) and np.allclose(back.com, p.com) and np.allclose(back.inertia, p.inertia)
    with pytest.raises(ValueError):
        InertialParams.from_vector(np.zeros(10))


def test_parallel_axis_theorem_against_point_masses() -> None:
    masses, points = _cloud(1)
    p = _params_of_cloud(masses, points)
    io_direct = sum(mi * (r @ r * np.eye(3) - np.outer(r, r)) for mi, r in zip(masses, points))
    assert np.allclose(p.inertia_origin(), io_direct, atol=1e-12)


def test_physical_consistency() -> None:
    masses, points = _cloud(2)
    assert _params_of_cloud(masses, points).is_physically_consistent()
    # Triangle inequality broken: 1 > 0.2 + 0.2.
    assert not InertialParams(1.0, [0, 0, 0], [1.0, 0.2, 0.2]).is_physically_consistent()
    assert not InertialParams(-1.0, [0, 0, 0], [0.1, 0.1, 0.1]).is_physically_consistent()
    # The fast test (Schur complement, leading minors) against the definition, the pseudo-inertia's eigenvalues,
    # on random bodies consistent or not (negative masses, broken triangle inequalities, products of inertia).
    rng = np.random.default_rng(4)
    agreed = {True: 0, False: 0}
    for _ in range(2000):
        m = rng.uniform(-1.0, 5.0)
        a = rng.normal(size=(3, 3)) * 0.05
        p = InertialParams(m, rng.normal(size=3) * 0.1, a + a.T + np.diag(rng.uniform(0.0, 0.6, 3)))
        lam = np.linalg.eigvalsh(p.pseudo_inertia())[0]
        if abs(lam) > 1e-9:
            assert p.is_physically_consistent() == (lam > 0.0)
            agreed[bool(lam > 0.0)] += 1
    assert min(agreed.values()) > 100  # both kinds drawn often
    moments, axes = InertialParams(1.0, [0, 0, 0], [0.3, 0.1, 0.2]).principal()
    assert np.allclose(moments, [0.1, 0.2, 0.3]) and np.isclose(np.linalg.det(axes), 1.0)


def test_static_reading_signs() -> None:
    """Conventions: a static payload reads F_z = −m·9.81 and τ = c_w × m·g."""
    p = InertialParams(5.0, [0.1, 0.0, 0.0], [0.02, 0.02, 0.02])
    w = sensor_wrench(p, np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))
    assert np.allclose(w[:3], [0.0, 0.0, -5.0 * 9.81])
    # CoM 0.1 m along +X, weight along −Z: τ = (0.1, 0, 0) × (0, 0, −49.05) = (0, 4.905, 0).
    assert np.allclose(w[3:], [0.0, 0.1 * 5.0 * 9.81, 0.0])
    assert np.allclose(gravity_wrench(5.0, [0.1, 0.0, 0.0], np.eye(3)), w)
    r = rotvec_to_matrix([0.3, -0.4, 1.1])
    g = gravity_wrench(5.0, [0.1, 0.02, -0.03], r)
    c_w = r @ np.array([0.1, 0.02, -0.03])
    assert np.allclose(g, np.concatenate([5.0 * GRAVITY, np.cross(c_w, 5.0 * GRAVITY)]))


def test_push_along_x_reads_positive_fx() -> None:
    """Eq. 2 sign: accelerating the payload along −X (F = −m·a) reads F_x > 0; so does pushing it along +X."""
    p = InertialParams(7.0, [0.0, 0.0, 0.05], [0.1, 0.1, 0.1])
    w = sensor_wrench(p, np.eye(3), [-1.0, 0.0, 0.0], np.zeros(3), np.zeros(3))
    assert np.isclose(w[0], 7.0)
    push = external_wrench_at_tcp([10.0, 0.0, 0.0], [0.0, 0.0, 0.05], np.eye(3))
    assert push[0] == 10.0 and np.allclose(push[3:], np.cross([0.0, 0.0, 0.05], [10.0, 0.0, 0.0]))


def test_sensor_wrench_equals_point_mass_sum() -> None:
    """Newton–Euler of the rigid body = Σ over its point masses of m_i(g − a_i), moments about the flange origin."""
    rng = np.random.default_rng(5)
    for seed in range(10):
        masses, points = _cloud(seed)
        params = _params_of_cloud(masses, points)
        r = rotvec_to_matrix(rng.normal(size=3))
        a_o, omega, alpha = rng.normal(0.0, 2.0, size=(3, 3))
        ext = rng.normal(size=6)
        expected = np.zeros(6)
        for mi, ri in zip(masses, points):
            rw = r @ ri
            ai = a_o + np.cross(alpha, rw) + np.cross(omega, np.cross(omega, rw))
            fi = mi * (GRAVITY - ai)
            expected[:3] += fi
            expected[3:] += np.cross(rw, fi)
        got = sensor_wrench(params, r, a_o, omega, alpha, ext)
        assert np.allclose(got, expected + ext, atol=1e-10)


def test_euler_torque_for_centred_body() -> None:
    """CoM at the TCP: τ = −(I_w α + ω × I_w ω), the Euler equation; no force beyond gravity."""
    inertia = np.diag([0.2, 0.3, 0.5])
    p = InertialParams(4.0, [0.0, 0.0, 0.0], inertia)
    omega = np.array([0.0, 0.0, 2.0])
    alpha = np.array([1.0, 0.0, 0.0])
    w = sensor_wrench(p, np.eye(3), np.zeros(3), omega, alpha)
    assert np.allclose(w[:3], 4.0 * GRAVITY)
    assert np.allclose(w[3:], [-0.2 * 1.0, 0.0, 0.0])  # ω ∥ principal axis: no gyroscopic term
    omega = np.array([1.0, 1.0, 0.0])
    w = sensor_wrench(p, np.eye(3), np.zeros(3), omega, np.zeros(3))
    # ω × Iω = (1,1,0) × (0.2,0.3,0) = (0, 0, 0.1)
    assert np.allclose(w[3:], [0.0, 0.0, -0.1])


def test_external_wrench_point() -> None:
    r = rotvec_to_matrix([0.0, 0.0, math.pi / 2])
    w = external_wrench_at_tcp([0.0, 0.0, 5.0], [0.2, 0.0, 0.0], r)
    # The point is at (0, 0.2, 0) in the world: τ = (0, 0.2, 0) × (0, 0, 5) = (1, 0, 0).
    assert np.allclose(w, [0, 0, 5, 1.0, 0, 0])


def test_pseudo_inertia_is_the_second_moment_of_the_mass() -> None:
    """``Σ = ∫ r rᵀ dm``: for a point mass ``m c cᵀ``; a body's own inertia adds ``½ tr(I_c)·1 − I_c`` (its
    second moment about the CoM), the same whether built from the body or from its π vector."""
    c = np.array([0.1, -0.2, 0.05])
    point = InertialParams(2.0, c, np.zeros((3, 3)))
    expected = np.zeros((4, 4))
    expected[:3, :3] = 2.0 * np.outer(c, c)
    expected[:3, 3] = expected[3, :3] = 2.0 * c
    expected[3, 3] = 2.0
    np.testing.assert_allclose(point.pseudo_inertia(), expected, atol=1e-15)
    i_c = np.array([[0.3, 0.01, 0.0], [0.01, 0.2, -0.02], [0.0, -0.02, 0.25]])
    body = InertialParams(2.0, c, i_c)
    expected[:3, :3] += 0.5 * np.trace(i_c) * np.eye(3) - i_c
    np.testing.assert_allclose(pseudo_inertia(body.to_vector()), expected, atol=1e-14)
