"""The paper's figures named for what they are (control.analysis.paper_convention), against closed forms.

* Residual torque about the CoM on test_validation's synthetic coast: a constant reading ``[F, τ]`` while the
  robot turns about world Z from ``R0``, so ``τ_CoM(t) = τ − (Rz(ω t)·R0·c) × F`` worked out here with numpy.
* Rotation error in two conventions: a turn about one world axis from the identity, where the UR rotation
  vector is ``θ·e`` and its change is the integrated ``ω`` (they must agree), and the same turn from a 90° start,
  where the rotation vector's components follow the hand formula below while the model follows exactly (they
  must not).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from control.analysis.paper_convention import rotation_conventions
from control.analysis.validation import metrics, validate
from control.logs import read_log
from test_validation import OMEGA_Z, P125, PAYLOAD, R0, RESIDUAL, T_S, rotvec, rx, rz, write_synthetic


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory):
    path = write_synthetic(tmp_path_factory.mktemp("paper") / "run.csv")
    log = read_log(path)
    return log, validate(log, PAYLOAD, P125, log.meta["initial_pose"], 125.0)


def test_residual_torque_about_the_com_is_eq13_on_the_coast(synthetic) -> None:
    log, res = synthetic
    coast = res.coasts[0]
    t = T_S + np.arange(coast.stop_row - coast.start_row) / 125.0
    f, tau = RESIDUAL[:3], RESIDUAL[3:]
    expected = np.mean([np.linalg.norm(tau - np.cross(rz(OMEGA_Z * tk) @ R0 @ PAYLOAD.com, f)) for tk in t])
    assert coast.residual_torque_com_nm == pytest.approx(expected, rel=1e-9)
    assert coast.residual_torque_nm == pytest.approx(0.5, rel=1e-12)  # about the TCP, as before
    # r × F is not small here (|c| = 0.124 m, |F| = 2 N): the two figures differ by more than rounding
    assert abs(coast.residual_torque_com_nm - 0.5) > 0.01
    m = metrics(res)
    assert m["coasts"][0]["residual_torque_com_nm"] == pytest.approx(expected, rel=1e-6)


def test_geodesic_error_of_a_turning_robot_against_a_still_model(synthetic) -> None:
    log, res = synthetic
    conv = res.rotation.conventions
    t = np.arange(len(log)) / 125.0
    assert conv.geodesic_deg == pytest.approx(np.degrees(OMEGA_Z * t), abs=1e-9)
    m = metrics(res)["rotation"]
    assert m["geodesic_rms_deg"] == pytest.approx(math.degrees(OMEGA_Z) * math.sqrt(np.mean(t ** 2)), rel=1e-6)
    assert len(m["paper_convention_rms_deg"]) == 3 and m["paper_convention_total_rms_deg"] is not None


def _poses(rotations: list[np.ndarray]) -> np.ndarray:
    return np.array([np.concatenate([np.zeros(3), rotvec(r)]) for r in rotations])


def _rates(angles: np.ndarray, dt: float) -> np.ndarray:
    """Per-row ω (rad/s) whose rectangle sum Σ ω_k·dt returns ``angles`` exactly."""
    return np.diff(angles, prepend=angles[0]) / dt


def test_both_conventions_agree_for_a_turn_about_one_axis_from_the_identity() -> None:
    dt = 0.008
    t = np.arange(500) * dt
    robot_angle, model_angle = 0.3 * np.sin(t), 0.2 * np.sin(t)  # rad about world Y
    turn = rz(math.pi / 2)  # Rz(π/2)·Rx(a)·Rz(−π/2) turns by a about Rz(π/2)·e_x = e_y
    robot = _poses([turn @ rx(a) @ turn.T for a in robot_angle])
    model = _poses([turn @ rx(a) @ turn.T for a in model_angle])
    omega = np.zeros((len(t), 3))
    omega[:, 1] = _rates(model_angle, dt)
    conv = rotation_conventions(t, robot, model, omega)
    diff = np.degrees(np.abs(robot_angle - model_angle))
    assert conv.geodesic_deg == pytest.approx(diff, abs=1e-9)
    assert conv.paper_error_deg[:, 1] == pytest.approx(diff, abs=1e-9)
    assert conv.paper_rms_deg == pytest.approx([0.0, conv.geodesic_rms_deg, 0.0], abs=1e-9)
    assert conv.paper_total_rms_deg == pytest.approx(conv.geodesic_rms_deg / math.sqrt(3.0), rel=1e-9)


def test_conventions_disagree_from_a_start_far_from_the_identity() -> None:
    """Robot and model turn identically about world Z from Rx(90°): no geodesic error, yet the rotation vector of
    ``Rz(θ)·Rx(90°) = [[c, 0, s], [s, 0, −c], [0, 1, 0]]`` is ``φ·(1 + c, s, s)/‖·‖`` with ``cos φ = (c − 1)/2``,
    so its change from ``(π/2, 0, 0)`` is not ``(0, 0, θ)``."""
    dt = 0.008
    theta = np.linspace(0.0, math.radians(30.0), 200)
    start = rx(math.pi / 2)
    poses = _poses([rz(a) @ start for a in theta])
    omega = np.zeros((len(theta), 3))
    omega[:, 2] = _rates(theta, dt)
    conv = rotation_conventions(np.arange(len(theta)) * dt, poses, poses, omega)
    assert np.nanmax(conv.geodesic_deg) < 1e-9
    c, s = np.cos(theta), np.sin(theta)
    phi = np.arccos((c - 1.0) / 2.0)
    axis = np.stack([1.0 + c, s, s], axis=1)
    rv = phi[:, None] * axis / np.linalg.norm(axis, axis=1)[:, None]
    expected = np.degrees(np.abs(rv - [math.pi / 2, 0.0, 0.0] - np.stack([0 * theta, 0 * theta, theta], axis=1)))
    assert conv.paper_error_deg == pytest.approx(expected, abs=1e-7)
    # at 30°: the x and y components moved by −2.2° and +23.5°, z by +23.5° instead of +30°
    assert conv.paper_error_deg[-1] == pytest.approx([2.25, 23.52, 6.48], abs=0.05)
    assert conv.paper_total_rms_deg > 5.0
