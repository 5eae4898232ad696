"""Preflight refusals and the per-command pose check, against closed-form geometry of the UR10e and the sweeps."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from control.config import load_robot_limits
from trajectories.limits import PreflightError
from trajectories.preflight import check_pose, preflight
from trajectories.sweeps import RotationSweep, TranslationSweep
from trajectories.ur10e import DH_A, DH_D, UR10eModel

MODEL = UR10eModel()
LIMITS = load_robot_limits()
RATE = 125.0


def _home_pose(limits=LIMITS) -> np.ndarray:
    return MODEL.fk_pose(limits.home_q)


def _relaxed(**changes):
    """Shipped limits with a huge workspace and high Cartesian limits, then ``changes``."""
    base = dict(workspace_min=np.full(3, -5.0), workspace_max=np.full(3, 5.0), max_tcp_speed=10.0,
                max_tcp_acceleration=100.0, max_tcp_angular_speed=10.0, max_tcp_angular_acceleration=100.0)
    base.update(changes)
    return dataclasses.replace(LIMITS, **base)


def _reported_time(message: str) -> float:
    match = re.search(r"at t = ([0-9.]+) s", message)
    assert match, message
    return float(match.group(1))


def test_the_paper_protocol_passes_with_the_shipped_limits() -> None:
    start = _home_pose()
    for sweep in (TranslationSweep(start, "x"), RotationSweep(start, "x")):
        report = preflight(sweep, LIMITS, RATE, model=MODEL)
        assert report.q.shape == (int(sweep.duration * RATE) + 1, 6)
        np.testing.assert_allclose(report.q[0], LIMITS.home_q, atol=1e-9)
        assert np.min(report.elbow_margin) >= LIMITS.singularity_margin
        assert np.min(report.wrist_margin) >= LIMITS.singularity_margin
        # The joint path reaches every commanded pose.
        for k in range(0, len(report.time), 97):
            rotation, position = MODEL.fk(report.q[k])
            np.testing.assert_allclose(position, report.pose[k, :3], atol=1e-8)
        assert report.summary()["samples"] == len(report.time)


def test_workspace_refusal_names_the_axis_the_point_and_the_excess() -> None:
    start = _home_pose()
    sweep = TranslationSweep(start, "z", amplitude=0.5, frequency=0.25, cycles=4)
    with pytest.raises(PreflightError) as info:
        preflight(sweep, LIMITS, 500.0, model=MODEL)
    message = str(info.value)
    assert "workspace box" in message and "flange z" in message and "above the maximum 1.0500" in message
    # The highest point: z0 + A at t = 1/f + 1/(4f) (full-amplitude sine peak), 500 Hz puts a sample on it.
    excess_mm = (start[2] + 0.5 - LIMITS.workspace_max[2]) * 1e3
    assert f"{excess_mm:.1f} mm" in message
    assert _reported_time(message) == pytest.approx(5.0, abs=1e-9)


def test_tcp_speed_refusal_gives_the_excess_over_the_limit() -> None:
    start = _home_pose()
    sweep = TranslationSweep(start, "x", amplitude=0.1, frequency=1.0, cycles=4)
    with pytest.raises(PreflightError) as info:
        preflight(sweep, LIMITS, RATE, model=MODEL)
    message = str(info.value)
    # Peak speed A·2πf in the full-amplitude cycles, against max_tcp_speed = 0.5 m/s.
    peak = 0.1 * 2 * math.pi * 1.0
    assert message.index("TCP speed") < message.index("also failed")
    assert "max_tcp_speed" in message and "TCP acceleration" in message
    reported = float(re.search(r"TCP speed: ([0-9.]+) m/s", message).group(1))
    assert reported == pytest.approx(peak, rel=2e-3)
    assert f"{peak - 0.5:.3f}"[:4] in message


def test_unreachable_path_is_refused_where_it_leaves_the_arms_reach() -> None:
    # Outward along −X from home, far beyond the arm: |p − shoulder| can never exceed
    # sqrt((|a2| + |a3|)² + d4²) + d5 + d6 for a UR10e, whatever the joints.
    reach = math.hypot(abs(DH_A[1]) + abs(DH_A[2]), DH_D[3]) + DH_D[4] + DH_D[5]
    # No singularity margin, so that IK itself is what refuses (see the next test for the usual order).
    limits = _relaxed(singularity_margin=0.0)
    start = _home_pose(limits)
    sweep = TranslationSweep(start, "x", amplitude=1.2, frequency=0.05, cycles=2)
    with pytest.raises(PreflightError) as info:
        preflight(sweep, limits, RATE, model=MODEL)
    message = str(info.value)
    assert "IK reachability" in message and "nothing moved" in message
    t_fail = _reported_time(message)
    t = np.arange(0.0, sweep.duration, 1.0 / RATE)
    distance = np.linalg.norm(sweep.sample(t).pose[:, :3] - [0.0, 0.0, DH_D[0]], axis=1)
    first_beyond = t[np.argmax(distance > reach)]
    assert 0.0 < t_fail <= first_beyond + 1e-9


def test_running_out_of_reach_is_refused_first_for_the_straightening_elbow() -> None:
    # The edge of the reachable workspace is the stretched-elbow singularity: with the shipped margin the path is
    # refused where q3 comes within singularity_margin of 0, and the IK failure further out is listed after it.
    limits = _relaxed()
    sweep = TranslationSweep(_home_pose(limits), "x", amplitude=1.2, frequency=0.05, cycles=2)
    with pytest.raises(PreflightError) as info:
        preflight(sweep, limits, RATE, model=MODEL)
    message = str(info.value)
    assert message.startswith("preflight refused the path: elbow singularity margin: q3")
    assert "also failed: " in message and "IK reachability" in message


def test_joint_position_limit_refusal() -> None:
    # Rotating about world Z through the TCP with the flange pointing straight down (z_T = −Z) turns only
    # wrist 3, by Δq6 = −θ; with q6 ≤ 0.1 rad the sweep's −Θ swing overshoots by Θ − 0.1.
    amplitude = math.radians(12.0)
    qmax = LIMITS.joint_position_max.copy()
    qmax[5] = 0.1
    limits = dataclasses.replace(LIMITS, joint_position_max=qmax)
    sweep = RotationSweep(_home_pose(limits), "z", amplitude=amplitude, frequency=0.5, duration=8.0)
    with pytest.raises(PreflightError) as info:
        preflight(sweep, limits, 500.0, model=MODEL)
    message = str(info.value)
    assert "joint position limit: joint 6" in message and "above its maximum 0.1000 rad" in message
    assert f"{amplitude - 0.1:.4f} rad" in message
    # Worst at θ = −Θ: t = 1/f + 3/(4f) = 3.5 s (or a later trough at full amplitude).
    assert _reported_time(message) in (pytest.approx(3.5), pytest.approx(5.5))


def test_joint_speed_refusal() -> None:
    # The same wrist-3-only motion: q̇6 = −θ̇, peak Θ·2πf, against a 0.5 rad/s limit.
    amplitude, f = math.radians(12.0), 0.5
    speed_max = LIMITS.joint_speed_max.copy()
    speed_max[5] = 0.5
    limits = dataclasses.replace(LIMITS, joint_speed_max=speed_max)
    sweep = RotationSweep(_home_pose(limits), "z", amplitude=amplitude, frequency=f, duration=8.0)
    with pytest.raises(PreflightError) as info:
        preflight(sweep, limits, 500.0, model=MODEL)
    message = str(info.value)
    assert "joint speed limit: joint 6" in message and "joint_speed_max" in message
    needed = float(re.search(r"needs ([0-9.]+) rad/s", message).group(1))
    assert needed == pytest.approx(amplitude * 2 * math.pi * f, rel=2e-3)
    assert "at t = " in message and "pose [" in message


def test_elbow_singularity_refusal_matches_the_law_of_cosines() -> None:
    # An arm nearly stretched (q3 = 0.25 rad), flange down; sweeping along X straightens the elbow further.
    q_home = np.array([0.0, -1.2, 0.25, -math.pi / 2 + 0.95, -math.pi / 2, 0.0])
    limits = _relaxed(home_q=q_home)
    start = MODEL.fk_pose(q_home)
    sweep = TranslationSweep(start, "x", amplitude=0.05, frequency=0.25, cycles=3)
    with pytest.raises(PreflightError) as info:
        preflight(sweep, limits, RATE, model=MODEL)
    message = str(info.value)
    assert "elbow singularity margin: q3" in message and "singularity at 0" in message
    margin = float(re.search(r"is ([0-9.]+) rad from its singularity", message).group(1))
    # Independent: with the flange down, the elbow's far end (DH frame 3) is at x + d5, z + d6 in the arm plane;
    # the planar two-link law of cosines gives |q3| from its distance to the shoulder.
    pose = sweep.sample([_reported_time(message)]).pose[0]
    x3, z3 = pose[0] + DH_D[4], pose[2] + DH_D[5] - DH_D[0]
    cos_q3 = (x3**2 + z3**2 - DH_A[1] ** 2 - DH_A[2] ** 2) / (2 * DH_A[1] * DH_A[2])
    assert margin == pytest.approx(math.acos(cos_q3), abs=2e-4)
    assert margin < limits.singularity_margin


def test_wrist_singularity_refusal() -> None:
    # Home with wrist 2 turned to q5 = −0.3 rad: its axis is world X (arm in the XZ plane, q2 + q3 + q4 = −π/2), so
    # rotating the flange about world X swings q5 by the sweep angle and brings it to |q5| = 0.3 − Θ from the
    # singularity at 0, inside the shipped 0.12 rad margin by 0.12 − (0.3 − Θ).
    amplitude = math.radians(12.0)
    q_home = np.array([0.0, -1.9, 1.9, -math.pi / 2, -0.3, 0.0])
    limits = _relaxed(home_q=q_home)
    sweep = RotationSweep(MODEL.fk_pose(q_home), "x", amplitude=amplitude, frequency=0.5, duration=8.0)
    with pytest.raises(PreflightError) as info:
        preflight(sweep, limits, RATE, model=MODEL)
    message = str(info.value)
    assert message.startswith("preflight refused the path: wrist singularity margin: q5")
    assert "singularity at 0" in message and "(singularity_margin)" in message
    margin = float(re.search(r"is ([0-9.]+) rad from its singularity", message).group(1))
    assert margin == pytest.approx(0.3 - amplitude, abs=2e-3)
    inside = float(re.search(r"([0-9.]+) rad inside the margin", message).group(1))
    assert inside == pytest.approx(limits.singularity_margin - (0.3 - amplitude), abs=2e-3)
    assert "at t = " in message and "pose [" in message


def test_a_path_that_does_not_start_at_the_start_joints_is_refused() -> None:
    start = _home_pose() + np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(PreflightError, match=r"start pose: .* 50\.0 mm"):
        preflight(TranslationSweep(start, "y", frequency=0.5, cycles=2), LIMITS, RATE, model=MODEL)


def test_check_pose() -> None:
    inside = _home_pose()
    check_pose(inside, LIMITS)
    outside = inside.copy()
    outside[1] = LIMITS.workspace_min[1] - 0.0123
    with pytest.raises(PreflightError, match=r"flange y = .* 12\.3 mm below the minimum"):
        check_pose(outside, LIMITS)
    bad = inside.copy()
    bad[4] = float("nan")
    with pytest.raises(PreflightError, match="non-finite"):
        check_pose(bad, LIMITS)
    with pytest.raises(PreflightError, match="6 components"):
        check_pose(inside[:5], LIMITS)


# ------------------------------------------------------------------------------------------------ joint moves


def test_a_joint_move_that_swings_out_of_the_box_is_refused_where_the_arc_leaves_it() -> None:
    """A base rotation only (q1) moves the flange on a horizontal circle about the base axis: from a start that is
    home's flange turned by 2π − 0.2 rad, the moveJ back to home sweeps the long way round. The box (y ≤ 0.45 m,
    x ≤ −0.10 m at this radius) is left where the circle crosses y = 0.45 m + the tolerance: the closed form
    gives that point's s, and the message names y and the box's maximum."""
    from trajectories.preflight import JOINT_MOVE_BOX_TOLERANCE_M, check_joint_move

    limits = load_robot_limits()
    home = np.asarray(limits.home_q, dtype=float)
    x0, y0 = UR10eModel().fk_pose(home)[:2]
    r, phi0 = math.hypot(x0, y0), math.atan2(y0, x0)
    turn = 2.0 * math.pi - 0.2
    start = home.copy()
    start[0] += turn
    y_edge = limits.workspace_max[1] + JOINT_MOVE_BOX_TOLERANCE_M
    # φ(s) = φ0 + turn·(1 − s) falls from φ0 + turn (≈ 188°) to φ0 (≈ −160°); it first meets y = y_edge on the
    # circle at φ = π − asin(y_edge/r) (≈ 116°).
    phi_edge = math.pi - math.asin(y_edge / r)
    s_edge = 1.0 - (phi_edge - phi0) / turn
    with pytest.raises(PreflightError) as err:
        check_joint_move(start, home, limits)
    msg = str(err.value)
    s_reported = float(re.search(r"at s = ([0-9.]+)", msg).group(1))
    assert s_reported == pytest.approx(s_edge, abs=0.01)
    assert "flange y" in msg and "above the maximum 0.4500 m" in msg and "not sent" in msg
    # The short way (the same start, one turn less) stays on the arc inside the box: allowed.
    start_short = home.copy()
    start_short[0] += turn - 2.0 * math.pi
    report = check_joint_move(start_short, home, limits)
    assert report.max_joint_displacement_rad == pytest.approx(0.2) and not report.starts_outside_box


def test_a_joint_move_from_a_parked_pose_outside_the_box_may_enter_it() -> None:
    """UR's upright parking pose (flange far above the box): the path only enters the box, so it is allowed and
    reported as starting outside; targets beyond the joint limits are refused before any path is looked at."""
    from trajectories.preflight import check_joint_move

    limits = load_robot_limits()
    upright = np.array([0.0, -math.pi / 2, 0.0, -math.pi / 2, 0.0, 0.0])
    assert UR10eModel().fk_pose(upright)[2] > limits.workspace_max[2]
    report = check_joint_move(upright, limits.home_q, limits)
    assert report.starts_outside_box and report.max_joint_displacement_rad == pytest.approx(1.9)
    beyond = np.array(limits.home_q, dtype=float)
    beyond[2] = limits.joint_position_max[2] + 0.1
    with pytest.raises(PreflightError, match=r"q3 = .* beyond its limit"):
        check_joint_move(upright, beyond, limits)
    with pytest.raises(PreflightError, match="not 6 finite"):
        check_joint_move([0.0, math.nan, 0, 0, 0, 0], limits.home_q, limits)


def test_joint_acceleration_refusal_matches_the_wrist_turning_with_the_sweep() -> None:
    """At home the tool axis is vertical, so the rotation sweep about world Z is the last joint alone: q6 = q6₀ + θ(t)
    and q̈6 = θ̈(t), the sweep's analytic angular acceleration (peak 2.38 rad/s² for the paper's 12°, 0.5 Hz). A limit
    just below that peak is refused on joint 6 by the excess; just above, the path passes."""
    sweep = RotationSweep(_home_pose(), "z", amplitude=math.radians(12.0), frequency=0.5, duration=12.0)
    t = np.arange(0.0, 12.0 + 1e-9, 1.0 / 500.0)
    peak = float(np.max(np.abs(sweep.sample(t).accel[:, 5])))
    assert peak == pytest.approx(2.38, abs=0.01)
    tight = _relaxed(joint_acceleration_max=np.array([20.0] * 5 + [0.98 * peak]))
    with pytest.raises(PreflightError) as err:
        preflight(sweep, tight, 500.0)
    msg = str(err.value)
    needs = float(re.search(r"joint 6 needs ([0-9.]+) rad/s²", msg).group(1))
    assert needs == pytest.approx(peak, rel=2e-3) and "joint_acceleration_max" in msg
    report = preflight(sweep, _relaxed(joint_acceleration_max=np.array([20.0] * 5 + [1.02 * peak])), 500.0)
    assert report.peaks["max_joint_acceleration_rad_s2"] == pytest.approx(peak, rel=2e-3)
