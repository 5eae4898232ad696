"""trajectories.frames against closed forms: Rodrigues, rotation-vector round trips (also near 0 and π), composition."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from trajectories import frames


def _rot_axis(axis: str, angle: float) -> np.ndarray:
    """Elementary rotation matrix, written out (independent of Rodrigues)."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=float)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def _random_rotvecs(n: int, seed: int = 0, max_angle: float = math.pi) -> np.ndarray:
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return axes * rng.uniform(0.0, max_angle, size=(n, 1))


def test_skew_is_cross_product() -> None:
    rng = np.random.default_rng(1)
    for _ in range(10):
        a, b = rng.normal(size=(2, 3))
        assert np.allclose(frames.skew(a) @ b, np.cross(a, b))


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_elementary_rotations(axis: str) -> None:
    unit = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}[axis]
    for angle in (0.3, -1.2, 2.9):
        assert np.allclose(frames.rotvec_to_matrix(np.array(unit) * angle), _rot_axis(axis, angle), atol=1e-14)


def test_rotvec_matrix_round_trip() -> None:
    for rv in _random_rotvecs(300):
        r = frames.rotvec_to_matrix(rv)
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-13) and np.isclose(np.linalg.det(r), 1.0)
        assert np.allclose(frames.matrix_to_rotvec(r), rv, atol=1e-9)


@pytest.mark.parametrize("delta", [0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3])
def test_round_trip_near_pi(delta: float) -> None:
    """Near π the rotation vector is ±θu; the matrix must round-trip exactly either way."""
    for rv in _random_rotvecs(50, seed=3):
        axis = rv / np.linalg.norm(rv)
        r = frames.rotvec_to_matrix(axis * (math.pi - delta))
        back = frames.matrix_to_rotvec(r)
        assert np.isclose(np.linalg.norm(back), math.pi - delta, atol=1e-9)
        assert np.allclose(frames.rotvec_to_matrix(back), r, atol=1e-9)
        if delta >= 1e-7:  # away from exactly π the sign of the axis is determined
            assert np.allclose(back, axis * (math.pi - delta), atol=1e-6)


def test_round_trip_near_zero() -> None:
    for scale in (0.0, 1e-14, 1e-10, 1e-8, 1e-6):
        rv = np.array([0.3, -0.5, 0.8]) * scale
        assert np.allclose(frames.matrix_to_rotvec(frames.rotvec_to_matrix(rv)), rv, atol=1e-15 + 1e-9 * scale)


def test_pinocchio_exp_log_match_frames() -> None:
    """The IK and the simulator use pin.exp3/log3 as cheaper equivalents of the frames functions."""
    for rv in _random_rotvecs(200, seed=4, max_angle=math.pi - 1e-6):
        assert np.allclose(pin.exp3(rv), frames.rotvec_to_matrix(rv), atol=1e-13)
        r = frames.rotvec_to_matrix(rv)
        assert np.allclose(pin.log3(r), frames.matrix_to_rotvec(r), atol=1e-8)


def test_composition_is_matrix_product_not_rotvec_sum() -> None:
    a = np.array([0.4, 0.0, 0.0])
    b = np.array([0.0, 0.7, 0.0])
    composed = frames.rotvec_to_matrix(a) @ frames.rotvec_to_matrix(b)
    assert np.allclose(composed, _rot_axis("x", 0.4) @ _rot_axis("y", 0.7))
    assert not np.allclose(composed, frames.rotvec_to_matrix(a + b), atol=1e-3)
    # Same-axis rotations do add.
    assert np.allclose(frames.rotvec_to_matrix(a) @ frames.rotvec_to_matrix(2 * a), frames.rotvec_to_matrix(3 * a))


def test_pose_helpers() -> None:
    pose = np.array([0.1, -0.2, 0.3, 0.5, -1.0, 2.0])
    r, p = frames.pose_to_rt(pose)
    assert np.allclose(frames.rt_to_pose(r, p), pose)
    rotated = frames.rotate_world(pose, [0.0, 0.0, 0.3])
    assert np.allclose(rotated[:3], pose[:3])
    assert np.allclose(frames.pose_to_rt(rotated)[0], _rot_axis("z", 0.3) @ r)
    err = frames.pose_error(rotated, pose)
    assert np.allclose(err, [0, 0, 0, 0, 0, 0.3], atol=1e-12)
    with pytest.raises(ValueError):
        frames.pose_to_rt([1.0, 2.0, 3.0])


def test_integrate_rotation_constant_omega() -> None:
    """Integrating Ṙ = S(ω)R in many small steps equals one exact step of exp(ω·T)."""
    r0 = frames.rotvec_to_matrix([0.2, 0.1, -0.3])
    omega = np.array([0.5, -0.2, 0.9])
    r = r0.copy()
    for _ in range(1000):
        r = frames.integrate_rotation(r, omega, 0.001)
    assert np.allclose(r, frames.rotvec_to_matrix(omega * 1.0) @ r0, atol=1e-12)
    # First-order check of the derivative: (R(dt) − R)/dt ≈ S(ω)R.
    dt = 1e-7
    deriv = (frames.integrate_rotation(r0, omega, dt) - r0) / dt
    assert np.allclose(deriv, frames.skew(omega) @ r0, atol=1e-6)


def test_world_to_tcp() -> None:
    r = _rot_axis("z", math.pi / 2)
    assert np.allclose(frames.world_to_tcp(r, [1.0, 0.0, 0.0]), [0.0, -1.0, 0.0])
    stacked = frames.world_to_tcp(r, np.array([[1.0, 0, 0], [0, 1.0, 0]]))
    assert np.allclose(stacked, [[0, -1, 0], [1, 0, 0]])


def test_gravity_points_down() -> None:
    assert np.allclose(frames.GRAVITY, [0.0, 0.0, -9.81])


@pytest.mark.parametrize("wrist_offset", [0.004, 0.008, 0.01, 0.012, 0.02])
def test_the_simulated_logged_pose_is_accurate_near_pi(wrist_offset: float) -> None:
    """The home orientation is a half-turn: the simulator's logged rotation vector a few mrad from it is the
    rotation's logarithm to the last digits, checked against scipy's quaternion route (pinocchio's log3 is about
    1e-11 rad off there, which finite differences of the poses turn into 1e-8 rad/s)."""
    import dataclasses

    from scipy.spatial.transform import Rotation

    from control.config import load_scenario
    from control.robot.sim.engine import SimulatedUR10e
    from trajectories.ur10e import HOME_Q, UR10eModel

    q = HOME_Q + np.array([0.0, 0.0, 0.0, wrist_offset, wrist_offset, 0.0])
    pose = SimulatedUR10e(dataclasses.replace(load_scenario(), initial_q=q)).tcp_pose()
    rotation, _ = UR10eModel().fk(q)
    reference = Rotation.from_matrix(rotation).as_rotvec()
    assert math.pi - np.linalg.norm(reference) < 0.05
    np.testing.assert_allclose(pose[3:], reference, rtol=0, atol=3e-15)
    np.testing.assert_allclose(frames.rotvec_to_matrix_batch(pose[None, 3:])[0], rotation, rtol=0, atol=3e-15)
