"""control.analysis.validation against closed forms on small synthetic logs written with control.logs.LogWriter.

The synthetic run (125 Hz unless said): rest for 0.5 s (force counter 0), a push for 0.5 s (counter saturated),
then a 4 s coast whose robot velocity is ``v0·ρ_r^k`` along world X. The robot turns about world Z at a
constant rate from a tool-down start; the controller model never moves (zero filtered wrench), so every metric
has a closed form worked out below from the equations, not from the code.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from control.config import ControllerParams, controller_to_dict, load_mockup, mockup_to_dict
from control.logs import LogWriter, read_log
from control.analysis.validation import (
    brake_episodes,
    eq17_continuous_speed,
    moving_average,
    pearson,
    validate,
)

CFG = load_mockup()
PAYLOAD = CFG.payload
P125 = ControllerParams()  # Table 1 at 125 Hz
M = PAYLOAD.mass
V0 = 0.1  # m/s along world X at coast entry
OMEGA_Z = 0.05  # rad/s, the robot's constant turn about world Z
P0 = np.array([0.5, 0.2, 0.4])
TRACK_OFFSET = np.array([0.001, 0.002, 0.002])  # m: |offset| = 3 mm
TRACK_ROT_DEG = 0.5
RESIDUAL = np.array([1.2, 1.6, 0.0, 0.3, 0.0, 0.4])  # |F| = 2.0 N, |τ| = 0.5 N·m

FIELDS = [("timestamp", 1), ("actual_TCP_pose", 6), ("actual_TCP_speed", 6), ("actual_TCP_force", 6),
          ("ft_raw_wrench", 6), ("target_TCP_pose", 6), ("actual_q", 6), ("actual_qd", 6),
          ("wrench_unbiased", 6), ("force_counter", 1), ("torque_counter", 1), ("wrench_filtered", 6),
          ("model_velocity", 3), ("model_angular_velocity", 3), ("model_pose", 6), ("brake_factor", 1)]


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotvec(r: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix (angle < π here), written out independently of trajectories.frames."""
    angle = math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(r) - 1.0))))
    if angle < 1e-12:
        return np.zeros(3)
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / (2.0 * math.sin(angle))
    return axis * angle


R0 = rx(math.pi * 0.9)
T_S = 124 / 125.0  # coast entry at 125 Hz: 62 rows at rest + 62 rows of push  # tool (nearly) down, angle < π so the plain formula above holds


def rho(params: ControllerParams) -> float:
    """Per-step speed ratio of Eqs. 10–11 with zero force: (1 − b_t·dt/m)·λ_t."""
    return (1.0 - params.translational_damping * params.dt / M) * params.translational_decay


def write_synthetic(path: Path, rate: float = 125.0, coast_ratio: float | None = None, coast_s: float = 4.0,
                    counter_pattern: str = "coast", meta_config: ControllerParams = P125,
                    with_meta: bool = True) -> Path:
    """The synthetic run described in the module docstring; ``coast_ratio`` is ρ_r (default: the model's ρ)."""
    dt = 1.0 / rate
    n_rest, n_push, n_coast = int(0.5 * rate), int(0.5 * rate), int(round(coast_s * rate))
    n = n_rest + n_push + n_coast
    ratio = rho(meta_config.at_rate(rate)) if coast_ratio is None else coast_ratio
    cfg = {"payload": mockup_to_dict(CFG)["payload"], "controller": mockup_to_dict(CFG)["controller"]}
    cfg["controller"] = controller_to_dict(meta_config)
    pose0 = np.concatenate([P0, rotvec(R0)])
    meta = {"command": "synthetic test", "robot": "none", "rate_hz": rate, "config": cfg,
            "initial_pose": pose0.tolist()} if with_meta else {}
    n_conf = meta_config.at_rate(rate).confirmation_steps
    writer = LogWriter(path, FIELDS, meta)
    pos = P0.copy()
    counter = 0
    for k in range(n):
        t = k * dt
        if k < n_rest:
            phase, v = "rest", 0.0
        elif k < n_rest + n_push:
            phase, v = "push", V0 * (k - n_rest + 1) / n_push
        else:
            phase, v = "coast", V0 * ratio ** (k - n_rest - n_push)
        if counter_pattern == "none":
            counter = 0
        elif counter_pattern == "short" and phase == "coast" and k - n_rest - n_push >= int(0.5 * rate):
            counter = n_conf  # the operator touches again after 0.5 s
        else:
            counter = n_conf if phase == "push" else (max(counter - 2, 0) if phase == "coast" else 0)
        r = rz(OMEGA_Z * t) @ R0
        vel = np.array([v, 0.0, 0.0])
        actual = np.concatenate([pos, rotvec(r)])
        target = np.concatenate([pos + TRACK_OFFSET, rotvec(rx(math.radians(TRACK_ROT_DEG)) @ r)])
        unb = RESIDUAL if phase == "coast" else (np.array([20.0, 0, 0, 0, 0, 0]) if phase == "push" else np.zeros(6))
        beta = 0.9 if (10 <= k < 15 or 300 <= k < 303) else 1.0
        writer.write(t, actual, np.concatenate([vel, [0.0, 0.0, OMEGA_Z]]), unb, unb, target, np.zeros(6),
                     np.zeros(6), unb, counter, 0.0, np.zeros(6), np.zeros(3), np.zeros(3), pose0, beta)
        pos = pos + vel * dt
    writer.close()
    return path


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory):
    path = write_synthetic(tmp_path_factory.mktemp("syn") / "run.csv")
    log = read_log(path)
    return log, validate(log, PAYLOAD, P125, log.meta["initial_pose"], 125.0)


def test_exponential_coast_matches_exactly(synthetic):
    log, res = synthetic
    assert len(res.coasts) == 1 and not res.short_coasts
    c = res.coasts[0]
    assert c.start_s == pytest.approx(T_S, abs=1e-12)
    assert c.duration_s == pytest.approx(4.0, abs=1e-9)
    assert c.axis == "X"
    assert c.v0_mm_s == pytest.approx(100.0, rel=1e-12)
    assert c.correlation == pytest.approx(1.0, abs=1e-12)
    assert c.speed_rms_mm_s == pytest.approx(0.0, abs=1e-9)
    # Sim B from v0 = 0.1 m/s: s_k = 0.1·ρ^k exactly (Eqs. 10-11), so Eq. 17 (discrete damping factor) agrees to rounding.
    assert c.sim_b_speed == pytest.approx(V0 * rho(P125) ** np.arange(500), rel=1e-12)
    assert c.analytic_vs_sim_b_max_mm_s < 1e-9
    # The continuous Eq. 17: the Euler-step gap, max_k 0.1·λ^k·|exp(−xk) − (1 − x)^k|, x = b_t·dt/m.
    x, lam, k = 3.0 / 125.0 / M, 0.9998, np.arange(500)
    gap = np.max(np.abs(V0 * lam ** k * (np.exp(-x * k) - (1.0 - x) ** k))) * 1e3
    assert c.continuous_vs_sim_b_max_mm_s == pytest.approx(gap, rel=1e-6)
    assert 0.0 < c.continuous_vs_sim_b_max_mm_s < 0.1


def test_coast_entry_velocity_in_tcp_frame(synthetic):
    _, res = synthetic
    # v_T = R(t_s)ᵀ v_W with R = Rz(φ)·Rx(0.9π), φ = ω·t_s: Rz(−φ)·[0.1, 0, 0] = 0.1·[cos φ, −sin φ, 0], then Rx(−0.9π).
    phi = OMEGA_Z * T_S
    expected = rx(-0.9 * math.pi) @ (100.0 * np.array([math.cos(phi), -math.sin(phi), 0.0]))
    assert res.coasts[0].v0_tcp_mm_s == pytest.approx(expected, abs=1e-9)
    assert np.linalg.norm(res.coasts[0].v0_tcp_mm_s) == pytest.approx(100.0, rel=1e-12)


def test_residual_wrench_during_coast(synthetic):
    _, res = synthetic
    assert res.coasts[0].residual_force_n == pytest.approx(2.0, rel=1e-12)
    assert res.coasts[0].residual_torque_nm == pytest.approx(0.5, rel=1e-12)


def test_replica_is_exactly_zero_for_a_model_at_rest(synthetic):
    _, res = synthetic
    assert res.replica is not None and res.replica.rms_mm == 0.0
    assert res.coasts[0].replica_rms_mm == 0.0


def test_known_rotation(synthetic):
    log, res = synthetic
    rot = res.rotation
    t = np.arange(len(log)) / 125.0
    # Robot: rotation since the start Rz(ω t) → [0, 0, ω t]; model: none. Error z = ω t, RMS = ω·sqrt(mean t²).
    rms_z = math.degrees(OMEGA_Z) * math.sqrt(np.mean(t ** 2))
    assert rot.rms_deg == pytest.approx([0.0, 0.0, rms_z], abs=1e-9)
    assert rot.total_rms_deg == pytest.approx(rms_z / math.sqrt(3.0), rel=1e-9)
    assert rot.robot_deg[:, 2] == pytest.approx(np.degrees(OMEGA_Z * t), abs=1e-9)
    # Differentiated orientation of a constant turn is that rate, and the moving average keeps a constant.
    assert rot.robot_omega_deg_s == pytest.approx(np.tile([0.0, 0.0, math.degrees(OMEGA_Z)], (len(t), 1)), abs=1e-9)
    assert rot.omega_rms_deg_s == pytest.approx([0.0, 0.0, math.degrees(OMEGA_Z)], abs=1e-9)


def test_constant_tracking_offset(synthetic):
    _, res = synthetic
    trk = res.tracking
    assert trk.source == "target_TCP_pose"
    assert trk.pos_rms_mm == pytest.approx(3.0, rel=1e-9)
    assert trk.pos_peak_mm == pytest.approx(3.0, rel=1e-9)
    assert trk.rot_rms_deg == pytest.approx(TRACK_ROT_DEG, rel=1e-9)
    assert trk.rot_peak_deg == pytest.approx(TRACK_ROT_DEG, rel=1e-9)


def test_brake_episodes(synthetic):
    _, res = synthetic
    assert res.brake_activations == 2
    assert brake_episodes([0.5, 1.0, 1.0, 0.2, 0.3, 1.0, 0.9]) == 3
    assert brake_episodes([1.0, float("nan"), 1.0]) == 0


def test_slower_robot_decay_gives_the_closed_form_rms_and_correlation(tmp_path):
    ratio = rho(P125) * (1.0 - 4e-4)  # the robot loses speed a little faster than the model
    log = read_log(write_synthetic(tmp_path / "slow.csv", coast_ratio=ratio))
    c = validate(log, PAYLOAD, P125, log.meta["initial_pose"], 125.0).coasts[0]
    k = np.arange(500)
    robot, model = V0 * ratio ** k, V0 * rho(P125) ** k
    assert c.speed_rms_mm_s == pytest.approx(math.sqrt(np.mean((robot - model) ** 2)) * 1e3, rel=1e-9)
    r = np.sum((robot - robot.mean()) * (model - model.mean())) / math.sqrt(
        np.sum((robot - robot.mean()) ** 2) * np.sum((model - model.mean()) ** 2))
    assert c.correlation == pytest.approx(r, abs=1e-12)
    assert c.correlation < 1.0


def test_log_at_another_rate_rescales_the_parameters(tmp_path):
    """A 500 Hz log with the config at 125 Hz: λ and N_conf rescaled, so the coast still matches exactly."""
    log = read_log(write_synthetic(tmp_path / "r500.csv", rate=500.0))
    res = validate(log, PAYLOAD, P125, log.meta["initial_pose"], 500.0)
    assert res.params.rate_hz == 500.0 and res.params.confirmation_steps == 32
    assert res.params.translational_decay == pytest.approx(0.9998 ** 0.25, rel=1e-15)
    c = res.coasts[0]
    assert c.duration_s == pytest.approx(4.0, abs=1e-9)
    assert c.correlation == pytest.approx(1.0, abs=1e-12)
    assert c.speed_rms_mm_s == pytest.approx(0.0, abs=1e-9)
    assert any("rescaled" in n for n in res.notes)


def test_helpers_against_hand_values():
    assert pearson([1, 2, 3, 4], [2, 4, 6, 8]) == pytest.approx(1.0)
    assert pearson([1, 2, 3, 4], [8, 6, 4, 2]) == pytest.approx(-1.0)
    assert math.isnan(pearson([1, 1, 1], [1, 2, 3]))
    # centred 3-sample average, shrinking at the ends: [(1+2)/2, (1+2+3)/3, (2+3+4)/3, (3+4)/2]
    assert moving_average([1.0, 2.0, 3.0, 4.0], 3) == pytest.approx([1.5, 2.0, 3.0, 3.5])
    # Eq. 17 as printed, at t = 1 s (125 steps): s0·0.9998^125·exp(−3/7.148)
    assert eq17_continuous_speed(0.1, [125], P125, M)[0] == pytest.approx(0.1 * 0.9998 ** 125 * math.exp(-3.0 / M))


# ------------------------------------------------------------------------------------------------ bad input


def test_no_coast_still_gives_tracking(tmp_path):
    log = read_log(write_synthetic(tmp_path / "none.csv", counter_pattern="none"))
    res = validate(log, PAYLOAD, P125, log.meta["initial_pose"], 125.0)
    assert res.coasts == []
    assert any("no coast found" in n for n in res.notes)
    assert res.tracking is not None and res.tracking.pos_rms_mm == pytest.approx(3.0)


def test_short_coast_is_left_out_with_a_reason(tmp_path):
    log = read_log(write_synthetic(tmp_path / "short.csv", counter_pattern="short"))
    res = validate(log, PAYLOAD, P125, log.meta["initial_pose"], 125.0)
    assert res.coasts == [] and len(res.short_coasts) == 1
    assert res.short_coasts[0].duration_s == pytest.approx(62 / 125.0, abs=1e-9)  # 62 rows of 8 ms
    assert any("< 1 s" in n for n in res.notes)


def test_plain_ur_rtde_log_without_controller_columns(tmp_path):
    path = tmp_path / "ur.csv"
    fields = [("timestamp", 1), ("actual_TCP_pose", 6), ("actual_TCP_speed", 6), ("target_TCP_pose", 6)]
    with LogWriter(path, fields, {}) as w:
        for k in range(200):
            pose = np.concatenate([P0 + [0.0001 * k, 0, 0], rotvec(R0)])
            w.write(k / 125.0, pose, np.zeros(6), np.concatenate([pose[:3] + TRACK_OFFSET, pose[3:]]))
    log = read_log(path)
    res = validate(log, PAYLOAD, P125, None, 125.0)
    assert res.coasts == [] and res.replica is None and res.rotation is None and res.brake_activations is None
    assert res.tracking.pos_rms_mm == pytest.approx(3.0) and res.tracking.rot_peak_deg == pytest.approx(0.0, abs=1e-9)
    text = " ".join(res.notes)
    assert "force_counter" in text and "model_pose" in text and "brake_factor" in text
