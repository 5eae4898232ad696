"""The wrench regressor against the project's forward model (control.payload.sensor_wrench) and closed forms."""

from __future__ import annotations

import numpy as np

from control.payload import InertialParams, sensor_wrench
from ident.regressor import (N_PARAMS, NormalEquations, information_matrix, regressor_channels, tcp_regressor_rows,
                             wrench_regressor)
from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix, wrench_world_to_tcp


def _random_params(rng: np.random.Generator) -> InertialParams:
    a = rng.normal(size=(3, 3))
    inertia = a @ a.T * 0.1 + 0.05 * np.eye(3)
    return InertialParams(rng.uniform(1, 10), rng.normal(scale=0.1, size=3), inertia)


def test_regressor_matches_forward_model_on_random_states() -> None:
    rng = np.random.default_rng(1)
    n = 200
    rots = np.array([rotvec_to_matrix(rng.normal(size=3)) for _ in range(n)])
    acc, om, al = rng.normal(size=(n, 3)) * 2, rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 3
    params = _random_params(rng)
    bias_t = rng.normal(size=6)
    y = wrench_regressor(rots, acc, om, al)
    assert y.shape == (n, 6, N_PARAMS)
    theta = np.concatenate([params.to_vector(), bias_t])
    for k in range(n):
        expected = sensor_wrench(params, rots[k], acc[k], om[k], al[k])
        expected = expected + np.concatenate([rots[k] @ bias_t[:3], rots[k] @ bias_t[3:]])
        np.testing.assert_allclose(y[k] @ theta, expected, rtol=1e-12, atol=1e-10)


def test_static_payload_closed_form() -> None:
    """At rest with R = 1: F = [0, 0, −m·g], τ = c × F (conventions: a static payload reads F_z = −m·9.81)."""
    params = InertialParams(7.2, [0.118, -0.016, -0.012], np.diag([0.38, 0.51, 0.295]))
    y = wrench_regressor(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), bias=False)
    w = y[0] @ params.to_vector()
    force = np.array([0.0, 0.0, -7.2 * 9.81])
    np.testing.assert_allclose(w, np.concatenate([force, np.cross(params.com, force)]), atol=1e-12)


def test_pure_rotation_about_fixed_axis_matches_finite_difference_of_angular_momentum() -> None:
    """τ_inertial = −dL/dt about the flange origin for a rotation about a fixed world axis through it (no gravity)."""
    params = InertialParams(3.0, [0.05, 0.02, -0.03], [[0.2, 0.01, -0.02], [0.01, 0.3, 0.015], [-0.02, 0.015, 0.25]])
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    theta = lambda t: 0.4 * np.sin(2.0 * t)  # noqa: E731
    dtheta = lambda t: 0.8 * np.cos(2.0 * t)  # noqa: E731
    ddtheta = lambda t: -1.6 * np.sin(2.0 * t)  # noqa: E731
    io = params.inertia_origin()

    def momentum(t: float) -> np.ndarray:
        r = rotvec_to_matrix(axis * theta(t))
        return r @ io @ r.T @ (axis * dtheta(t))

    t0, h = 0.37, 1e-5
    dl = (momentum(t0 + h) - momentum(t0 - h)) / (2 * h)
    r0 = rotvec_to_matrix(axis * theta(t0))
    y = wrench_regressor(r0, np.zeros(3), axis * dtheta(t0), axis * ddtheta(t0), gravity=np.zeros(3), bias=False)
    np.testing.assert_allclose(y[0, 3:] @ params.to_vector(), -dl, rtol=1e-6, atol=1e-9)


def test_normal_equations_reproduce_direct_weighted_least_squares() -> None:
    rng = np.random.default_rng(2)
    n = 500
    rots = np.array([rotvec_to_matrix(rng.normal(size=3)) for _ in range(n)])
    acc, om, al = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    y = wrench_regressor(rots, acc, om, al)
    w = rng.normal(size=(n, 6))
    sig = np.array([0.3, 0.3, 0.3, 0.02, 0.02, 0.02])
    ne = NormalEquations()
    for s in range(0, n, 128):  # chunked accumulation
        ne.add(y[s:s + 128], w[s:s + 128])
    q = 1 / sig**2
    ne_c = NormalEquations()
    ne_c.add_channels(regressor_channels(rots, acc, om, al), w)  # channel-major path
    np.testing.assert_allclose(ne_c.a, ne.a, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(ne_c.b, ne.b, rtol=1e-10, atol=1e-9)
    theta = np.linalg.solve(ne.information(q), ne.rhs(q))
    ys = (y / sig[None, :, None]).reshape(-1, N_PARAMS)
    ref, *_ = np.linalg.lstsq(ys, (w / sig).reshape(-1), rcond=None)
    np.testing.assert_allclose(theta, ref, rtol=1e-8, atol=1e-10)
    resid = w - np.einsum("nkp,p->nk", y, theta)
    np.testing.assert_allclose(ne.rss(theta), np.sum(resid**2, axis=0), rtol=1e-8)
    # Sensor-frame path (what ident fit accumulates): the same fit when the noise is isotropic per block.
    ne_t = NormalEquations()
    ne_t.add_rows(tcp_regressor_rows(rots, acc, om, al), wrench_world_to_tcp(rots, w))
    theta_t = np.linalg.solve(ne_t.information(q), ne_t.rhs(q))
    np.testing.assert_allclose(theta_t, ref, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(information_matrix(rots, acc, om, al, sig, chunk=77), ys.T @ ys, rtol=1e-10, atol=1e-8)


# ------------------------------------------------------------------------------------------ motion (trajectories.numerics.motion)


def test_batch_rotations_match_frames() -> None:
    from trajectories.frames import rotvec_to_matrix_batch

    rng = np.random.default_rng(4)
    r = np.vstack([rng.normal(size=(50, 3)) * 2, rng.normal(size=(3, 3)) * 1e-11, np.zeros((1, 3))])
    batch = rotvec_to_matrix_batch(r)
    for k in range(len(r)):
        np.testing.assert_allclose(batch[k], rotvec_to_matrix(r[k]), atol=1e-14)


def test_batch_rotation_log_matches_frames() -> None:
    """The fit's vectorised logarithm of sample-to-sample rotations against the one readable definition."""
    from trajectories.frames import small_rotation_log

    rng = np.random.default_rng(5)
    r = np.vstack([rng.normal(size=(50, 3)) * 0.5, rng.normal(size=(3, 3)) * 1e-11, np.zeros((1, 3))])
    rotations = np.stack([rotvec_to_matrix(v) for v in r])
    logs = small_rotation_log(rotations)
    for k in range(len(r)):
        np.testing.assert_allclose(logs[k], matrix_to_rotvec(rotations[k]), atol=1e-14)


def test_motion_from_pose_only_matches_analytic_derivatives() -> None:
    """A combined sinusoidal translation and rotation about a tilted axis: filtered derivatives vs closed forms."""
    from trajectories.numerics.motion import estimate_motion

    rate, f = 500.0, 0.5
    t = np.arange(0, 8.0, 1 / rate)
    w = 2 * np.pi * f
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    r0 = rotvec_to_matrix([0.3, -0.2, 2.0])
    th, dth, ddth = 0.2 * np.sin(w * t), 0.2 * w * np.cos(w * t), -0.2 * w * w * np.sin(w * t)
    pose = np.zeros((len(t), 6))
    from trajectories.frames import matrix_to_rotvec

    for k in range(len(t)):
        pose[k, :3] = [0.1 * np.sin(w * t[k]), 0.0, 0.04 * np.cos(w * t[k])]
        pose[k, 3:] = matrix_to_rotvec(rotvec_to_matrix(axis * th[k]) @ r0)
    m = estimate_motion(t, pose, None, rate, cutoff_hz=8.0)
    v = m.valid
    acc = np.column_stack([-0.1 * w * w * np.sin(w * t), 0 * t, -0.04 * w * w * np.cos(w * t)])
    np.testing.assert_allclose(m.accel[v], acc[v], atol=2e-3)
    np.testing.assert_allclose(m.omega[v], np.outer(dth, axis)[v], atol=1e-4)
    np.testing.assert_allclose(m.alpha[v], np.outer(ddth, axis)[v], atol=2e-3)


def test_lowpass_is_zero_phase() -> None:
    from trajectories.numerics.filters import lowpass

    t = np.arange(0, 10, 1 / 500)
    x = np.sin(2 * np.pi * 0.5 * t)
    y = lowpass(x + 0.1 * np.sin(2 * np.pi * 60 * t), 500.0, 8.0)
    np.testing.assert_allclose(y[500:-500], x[500:-500], atol=2e-3)  # no delay, unit gain in the pass band


def test_offsets_concentrated_out_per_log_equal_the_joint_fit_with_one_bias_per_log() -> None:
    """Two data sets with different offsets: solving the merged without_offsets() equations gives the same inertial
    parameters as ordinary least squares on the stacked regressor with six bias columns per data set, and
    offsets() gives back each set's bias columns of that joint solution."""
    rng = np.random.default_rng(8)
    blocks, wrenches, sets = [], [], []
    for _ in range(2):
        n = 300
        rot = np.array([rotvec_to_matrix(v) for v in rng.normal(scale=0.5, size=(n, 3))])
        rows = tcp_regressor_rows(rot, rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=(n, 3)))
        w = rng.normal(size=(n, 6))  # any data: the identity is algebraic
        ne = NormalEquations()
        ne.add_rows(rows, w)
        sets.append(ne)
        blocks.append(rows)
        wrenches.append(w)
    merged = NormalEquations()
    for ne in sets:
        merged.merge(ne.without_offsets())
    info, rhs = merged.information(np.ones(6)), merged.rhs(np.ones(6))
    theta_c = np.linalg.lstsq(info[:10, :10], rhs[:10], rcond=None)[0]
    # Explicit: 10 shared columns + 6 per set, all channels stacked.
    x_rows, y = [], []
    for s, (rows, w) in enumerate(zip(blocks, wrenches)):
        for j in range(6):
            x = np.zeros((rows.shape[2], 10 + 12))
            x[:, :10] = rows[j, :10].T
            x[:, 10 + 6 * s + j] = 1.0
            x_rows.append(x)
            y.append(w[:, j])
    joint = np.linalg.lstsq(np.vstack(x_rows), np.concatenate(y), rcond=None)[0]
    np.testing.assert_allclose(theta_c, joint[:10], rtol=1e-9, atol=1e-12)
    for s, ne in enumerate(sets):
        beta, _ = ne.offsets(np.concatenate([theta_c, np.zeros(6)]))
        np.testing.assert_allclose(beta, joint[10 + 6 * s:16 + 6 * s], rtol=1e-9, atol=1e-12)
    assert np.allclose(info[10:, :], 0.0, atol=1e-9)  # no information left on the shared bias columns
