"""Sweep trajectories (Eqs. 1 and 4) against finite differences and closed-form geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix
from trajectories.sweeps import (
    RotationSweep,
    TranslationSweep,
    control_times,
    paper_protocol,
)

# A start orientation near a half-turn (like the home pose, flange down) where adding rotation-vector components
# would be visibly wrong, plus a generic one.
START_POSES = [
    np.array([-0.49, -0.17, 0.64, 2.2214, 2.2214, 0.0]),
    np.array([-0.60, 0.10, 0.50, 0.3, -1.1, 0.4]),
]


def _sweeps(start: np.ndarray) -> list:
    return [
        TranslationSweep(start, "x", amplitude=0.1, frequency=0.5, cycles=4),
        TranslationSweep(start, [1.0, 1.0, 0.5], amplitude=0.05, frequency=0.8, duration=3.3),
        RotationSweep(start, "z", amplitude=math.radians(12), frequency=0.5, duration=12.0),
        RotationSweep(start, [0.2, -1.0, 0.3], amplitude=0.3, frequency=1.0, cycles=3),
    ]


def _test_times(sweep) -> np.ndarray:
    d, r = sweep.duration, sweep.ramp
    # Inside the ramps, at the ramp junctions (where the envelope's pieces meet) and in the middle.
    return np.array([0.137 * r, 0.5 * r, r, r + 0.01, 0.5 * d + 0.03, d - r, d - r - 0.013, d - 0.3 * r])


def _rotation(pose: np.ndarray) -> np.ndarray:
    return rotvec_to_matrix(pose[3:])


@pytest.mark.parametrize("start", START_POSES)
def test_twist_matches_finite_differences_of_pose(start: np.ndarray) -> None:
    h = 1e-5
    for sweep in _sweeps(start):
        t = _test_times(sweep)
        mid, plus, minus = sweep.sample(t), sweep.sample(t + h), sweep.sample(t - h)
        v_fd = (plus.pose[:, :3] - minus.pose[:, :3]) / (2 * h)
        # ω from the world-frame rotation between the neighbouring samples: log(R(t+h)·R(t−h)ᵀ) / 2h.
        w_fd = np.array([matrix_to_rotvec(_rotation(p) @ _rotation(m).T) / (2 * h)
                         for p, m in zip(plus.pose, minus.pose)])
        np.testing.assert_allclose(mid.twist[:, :3], v_fd, atol=1e-7)
        np.testing.assert_allclose(mid.twist[:, 3:], w_fd, atol=1e-7)


@pytest.mark.parametrize("start", START_POSES)
def test_acceleration_matches_second_differences_of_pose(start: np.ndarray) -> None:
    h = 1e-4
    for sweep in _sweeps(start):
        t = _test_times(sweep)
        mid, plus, minus = sweep.sample(t), sweep.sample(t + h), sweep.sample(t - h)
        a_fd = (plus.pose[:, :3] - 2 * mid.pose[:, :3] + minus.pose[:, :3]) / h**2
        np.testing.assert_allclose(mid.accel[:, :3], a_fd, atol=1e-5)
        # α = dω/dt with ω itself taken from rotations: ω(t±h/2) from the rotation between t±h and t.
        w_plus = np.array([matrix_to_rotvec(_rotation(p) @ _rotation(m).T) / h for p, m in zip(plus.pose, mid.pose)])
        w_minus = np.array([matrix_to_rotvec(_rotation(m) @ _rotation(q).T) / h for m, q in zip(mid.pose, minus.pose)])
        np.testing.assert_allclose(mid.accel[:, 3:], (w_plus - w_minus) / h, atol=1e-5)


@pytest.mark.parametrize("start", START_POSES)
def test_every_sweep_starts_and_ends_at_rest_at_its_start_pose(start: np.ndarray) -> None:
    for sweep in _sweeps(start):
        ends = sweep.sample([0.0, sweep.duration])
        for pose in ends.pose:
            np.testing.assert_allclose(pose[:3], start[:3], atol=1e-12)
            np.testing.assert_allclose(_rotation(pose), _rotation(start), atol=1e-12)
        np.testing.assert_allclose(ends.twist, 0.0, atol=1e-12)
        np.testing.assert_allclose(ends.accel, 0.0, atol=1e-12)
        # Continuity into rest: a C³ envelope makes the acceleration grow like t² (jerk → 0 at the ends too).
        eps = 1e-3
        near = sweep.sample([eps, sweep.duration - eps])
        assert np.max(np.abs(near.accel)) < 1e-2 * sweep.amplitude * (2 * math.pi * sweep.frequency) ** 2


def test_velocity_and_acceleration_are_continuous_on_a_dense_grid() -> None:
    sweep = TranslationSweep(START_POSES[0], "y", amplitude=0.1, frequency=0.5, cycles=4)
    t = np.linspace(-0.5, sweep.duration + 0.5, 200001)
    s = sweep.sample(t)
    dt = t[1] - t[0]
    w = 2 * math.pi * sweep.frequency
    # Bounded jerk: each step changes a by at most |jerk|·dt with |jerk| ≤ A·(ω³ + 3ω²·max|ė| + 3ω·max|ë| + max|e⃛|).
    jerk_bound = sweep.amplitude * (w**3 + 3 * w**2 * 2.19 / sweep.ramp + 3 * w * 7.52 / sweep.ramp**2
                                    + 53.0 / sweep.ramp**3)
    assert np.max(np.abs(np.diff(s.accel[:, 1]))) <= jerk_bound * dt
    assert np.max(np.abs(np.diff(s.twist[:, 1]))) <= np.max(np.abs(s.accel[:, 1])) * dt * 1.0001


def test_translation_amplitude_and_axis() -> None:
    start = START_POSES[1]
    f = 0.5
    sweep = TranslationSweep(start, "z", amplitude=0.04, frequency=f, cycles=4)
    # In the full-amplitude part (between the ramp cycles) p(t) = p0 + A sin(2πft) exactly (Eq. 1).
    t = np.array([1.0 / f + 0.25 / f, 1.0 / f + 0.75 / f, 2.1 / f, 2.9 / f])
    s = sweep.sample(t)
    expected = start[2] + 0.04 * np.sin(2 * math.pi * f * t)
    np.testing.assert_allclose(s.pose[:, 2], expected, atol=1e-12)
    np.testing.assert_allclose(s.pose[:, [0, 1]], np.tile(start[:2], (4, 1)), atol=1e-15)
    np.testing.assert_allclose(s.pose[:, 3:], np.tile(start[3:], (4, 1)), atol=1e-15)
    np.testing.assert_allclose(s.pose[0, 2] - start[2], 0.04, atol=1e-12)
    # Peak speed and acceleration there: Aω and Aω².
    w = 2 * math.pi * f
    middle = sweep.sample(np.array([1.0 / f, 1.0 / f + 0.25 / f]))
    assert middle.twist[0, 2] == pytest.approx(0.04 * w, rel=1e-12)
    assert middle.accel[1, 2] == pytest.approx(-0.04 * w**2, rel=1e-12)


@pytest.mark.parametrize("axis", ["x", "y", "z", [0.3, -0.4, 0.866]])
@pytest.mark.parametrize("start", START_POSES)
def test_rotation_is_a_world_rotation_about_the_sweep_axis_through_the_tcp(start: np.ndarray, axis) -> None:
    amplitude, f = math.radians(12.0), 0.5
    sweep = RotationSweep(start, axis, amplitude=amplitude, frequency=f, duration=12.0)
    n = np.asarray(sweep.axis)
    if isinstance(axis, list):
        np.testing.assert_allclose(n, np.asarray(axis) / np.linalg.norm(axis), atol=1e-12)
    t = np.array([2.5, 3.1, 4.75, 5.5, 7.77, 9.5])
    s = sweep.sample(t)
    r_start = _rotation(start)
    for k, tk in enumerate(t):
        # R(t)·R_startᵀ is a rotation about the world sweep axis by θ(t) = Θ sin(2πft) (Eq. 4, full amplitude).
        rotvec = matrix_to_rotvec(_rotation(s.pose[k]) @ r_start.T)
        np.testing.assert_allclose(rotvec, n * amplitude * math.sin(2 * math.pi * f * tk), atol=1e-12)
        np.testing.assert_allclose(s.pose[k, :3], start[:3], atol=1e-15)
    # Peak angle Θ at t = 2.5 s (sin = 1): the world-frame angle between start and sample orientations.
    angle = np.linalg.norm(matrix_to_rotvec(_rotation(s.pose[0]) @ r_start.T))
    assert angle == pytest.approx(amplitude, abs=1e-12)


def test_rotation_poses_stay_continuous_through_a_half_turn() -> None:
    # The home orientation is a half-turn; rotation vectors must not flip sign between control samples.
    sweep = RotationSweep(START_POSES[0], "x")
    s = sweep.sample_at_rate(125.0)
    step = np.linalg.norm(np.diff(s.pose[:, 3:], axis=0), axis=1)
    assert np.max(step) < 0.02


def test_paper_defaults_and_protocol() -> None:
    start = START_POSES[0]
    x, y, z = (TranslationSweep(start, a) for a in "xyz")
    assert (x.amplitude, y.amplitude, z.amplitude) == (0.1, 0.1, 0.04)
    assert x.frequency == 0.5 and x.cycles == pytest.approx(4.0) and x.duration == pytest.approx(8.0)
    rot = RotationSweep(start, "y")
    assert rot.amplitude == pytest.approx(math.radians(12.0))
    assert rot.frequency == 0.5 and rot.duration == pytest.approx(12.0) and rot.cycles == pytest.approx(6.0)
    protocol = paper_protocol(start)
    assert [(p.kind, p.axis_name) for p in protocol] == [
        ("translation", "x"), ("translation", "y"), ("translation", "z"),
        ("rotation", "x"), ("rotation", "y"), ("rotation", "z")]
    meta = protocol[0].describe()
    assert meta["kind"] == "translation" and meta["amplitude"] == 0.1 and meta["amplitude_unit"] == "m"


def test_bad_parameters_are_refused() -> None:
    start = START_POSES[0]
    with pytest.raises(ValueError, match="cycles or duration"):
        TranslationSweep(start, "x", cycles=2, duration=3.0)
    with pytest.raises(ValueError, match="axis"):
        TranslationSweep(start, "w")
    with pytest.raises(ValueError, match="amplitude"):
        RotationSweep(start, "x", amplitude=-0.1)
    with pytest.raises(ValueError, match="frequency"):
        RotationSweep(start, "x", frequency=0.0)
    with pytest.raises(ValueError, match="axis"):
        RotationSweep(start, [0.0, 0.0, 0.0])


def test_control_times_cover_the_whole_path_at_the_rate() -> None:
    t = control_times(8.0, 125.0)
    assert t[0] == 0.0 and t[-1] == 8.0 and len(t) == 1001
    np.testing.assert_allclose(np.diff(t), 1.0 / 125.0, rtol=1e-9)
    t = control_times(1.003, 500.0)
    assert t[-1] == 1.003 and np.all(np.diff(t) > 0) and np.max(np.diff(t)) <= 1.0 / 500.0 + 1e-15
