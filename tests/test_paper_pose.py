"""The paper's start pose (configs/robot_paper_pose.yaml) against the paper's Table 3 and the preflight checks.

Table 3 gives the coast-entry velocity in {T} of a push along world Z, X and Y: (+22.3, +108.5, +42.5),
(+4.5, +1.0, −83.2) and (−61.5, +8.6, +13.9) mm/s. A push along world axis e moves the mock-up (at first) along e,
so in {T} it reads R(q)ᵀ·e, with R(q) the flange rotation by pinocchio's forward kinematics of the configured
joints. The travel checked by preflight is the paper's: about 450 mm up (Test 1), 250 mm along Y (Test 3), the X
test's coast (83 mm/s over 12 s with the controller's decay, ≈ 200 mm) and Test 1's 8.7° turn.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from configs import CONFIG_DIR, SCENARIO_DIR
from control.config import load_robot_limits, load_scenario
from control.runner import check_start_pose
from trajectories.preflight import check_joint_move, preflight
from trajectories.sweeps import TrajectorySamples
from trajectories.ur10e import HOME_Q, UR10eModel

LIMITS = load_robot_limits(CONFIG_DIR / "robot_paper_pose.yaml")
MODEL = UR10eModel()
TABLE3 = {"Z": (22.3, 108.5, 42.5), "X": (4.5, 1.0, -83.2), "Y": (-61.5, 8.6, 13.9)}  # mm/s in {T}
AXIS = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]), "Z": np.array([0.0, 0.0, 1.0])}


def _line(start: np.ndarray, shift: np.ndarray, turn: np.ndarray, duration_s: float = 4.0,
          rate_hz: float = 125.0) -> TrajectorySamples:
    """Minimum-jerk move of the flange by ``shift`` (m) while turning by ``turn`` (rotation vector, rad, world)."""
    from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix

    t = np.arange(int(duration_s * rate_hz) + 1) / rate_hz
    u = t / duration_s
    s, ds, dds = 10 * u**3 - 15 * u**4 + 6 * u**5, (30 * u**2 - 60 * u**3 + 30 * u**4) / duration_s, \
        (60 * u - 180 * u**2 + 120 * u**3) / duration_s**2
    r0 = rotvec_to_matrix(start[3:])
    pose = np.array([np.concatenate([start[:3] + si * shift, matrix_to_rotvec(rotvec_to_matrix(si * turn) @ r0)])
                     for si in s])
    twist = np.hstack([ds[:, None] * shift, ds[:, None] * turn])
    accel = np.hstack([dds[:, None] * shift, dds[:, None] * turn])
    return TrajectorySamples(t, pose, twist, accel)


def test_the_start_pose_passes_preflight_and_the_paper_travel_stays_in_reach() -> None:
    check_start_pose(LIMITS)
    start = MODEL.fk_pose(LIMITS.home_q)
    assert MODEL.elbow_margin(LIMITS.home_q) > 1.0 and MODEL.wrist_margin(LIMITS.home_q) > 1.0
    turn = math.radians(8.7) * np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)
    for shift in ([0.0, 0.0, 0.45], [0.20, 0.0, 0.0], [0.0, 0.25, 0.0], [-0.15, -0.2, -0.1]):
        report = preflight(_line(start, np.array(shift), turn), LIMITS, 125.0, model=MODEL)
        assert np.min(report.elbow_margin) > 0.3 and np.min(report.wrist_margin) > 0.3
        assert np.all(report.q >= LIMITS.joint_position_min) and np.all(report.q <= LIMITS.joint_position_max)
    # the moveJ there from the default home pose is a path preflight accepts
    check_joint_move(HOME_Q, LIMITS.home_q, LIMITS, MODEL)


def test_pushes_along_world_axes_decompose_in_tcp_with_table3s_signs() -> None:
    rot, _ = MODEL.fk(LIMITS.home_q)
    z_t = rot.T @ AXIS["Z"]
    assert np.sign(z_t).tolist() == np.sign(TABLE3["Z"]).tolist()  # all three signs of Test 1
    for axis, table in TABLE3.items():
        ours = rot.T @ AXIS[axis]
        paper = np.asarray(table) / np.linalg.norm(table)
        dominant = int(np.argmax(np.abs(paper)))
        assert np.sign(ours[dominant]) == np.sign(paper[dominant]) and int(np.argmax(np.abs(ours))) == dominant
        assert math.degrees(math.acos(float(ours @ paper))) < 25.0  # the least-squares fit's residual per test


@pytest.mark.parametrize("name", ["paper_hardware_push_x", "paper_hardware_push_y", "paper_hardware_push_z"])
def test_the_paper_presets_start_at_the_paper_pose(name: str) -> None:
    scenario = load_scenario(SCENARIO_DIR / f"{name}.yaml")
    assert scenario.robot_limits == (CONFIG_DIR / "robot_paper_pose.yaml").resolve()
    np.testing.assert_array_equal(scenario.initial_q, LIMITS.home_q)


def test_a_scenario_naming_a_missing_robot_config_is_refused_in_one_line(tmp_path, capsys) -> None:
    from control.cli import main

    text = (SCENARIO_DIR / "paper_hardware_push_x.yaml").read_text(encoding="utf-8")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("robot_limits: ../robot_paper_pose.yaml", "robot_limits: nowhere.yaml"))
    log = tmp_path / "run.csv"
    assert main(["run", "--scenario", str(bad), "--duration", "1", "--log", str(log), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot_limits" in err[0] and "nowhere.yaml" in err[0]
    assert not log.exists()
