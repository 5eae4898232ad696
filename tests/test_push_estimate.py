"""Push-phase fidelity against the external wrench estimated from the log (no ground truth needed)."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest

from configs import SCENARIO_DIR
from control.analysis.push_estimate import push_phase
from control.analysis.report import run_validation
from control.analysis.wrench_estimate import EstimateInputs
from control.config import ControllerParams, load_mockup, load_robot_limits, load_scenario
from control.logs import LogData, meta_path, read_header
from control.payload import InertialParams
from control.robot.sim.backend import SimRobot
from control.runner import RunOptions, run_session

P = ControllerParams()
DT = P.dt
BODY = InertialParams(7.148, np.array([0.1228, -0.0145, -0.0142]), np.diag([0.384, 0.505, 0.290]))


def _log_of(t: np.ndarray, force: np.ndarray, accel: np.ndarray, speed: np.ndarray, position: np.ndarray,
            noise: tuple[float, float] = (0.0, 0.0), rng: np.random.Generator | None = None) -> LogData:
    """A log of a push along +X through the TCP: the flange (tool down, R = diag(1, −1, −1)) moves along X with the
    given acceleration, speed and position; the reading is ``F − m a`` (UR payload = the mock-up's: gravity removed),
    the torque about the TCP ``−c_w × m a``; white noise of ``noise`` (N, N·m) 1σ per row and axis; no bias."""
    n = len(t)
    pose = np.zeros((n, 6))
    pose[:, 0] = 0.5 + position
    pose[:, 3] = np.pi
    twist = np.zeros((n, 6))
    twist[:, 0] = speed
    c_w = np.diag([1.0, -1.0, -1.0]) @ BODY.com
    reading = np.zeros((n, 6))
    reading[:, 0] = force - BODY.mass * accel
    reading[:, 3:] = -np.cross(c_w, BODY.mass * np.column_stack([accel, np.zeros(n), np.zeros(n)]))
    if rng is not None:
        reading += rng.standard_normal((n, 6)) * np.array([noise[0]] * 3 + [noise[1]] * 3)
    return LogData.from_arrays({"timestamp": t, "actual_TCP_pose": pose, "actual_TCP_speed": twist,
                                "wrench_unbiased": reading, "model_velocity": twist[:, :3], "model_pose": pose})


def _closed_form_log(force: float = 5.0, push_s: float = 0.32, share: float = 0.5,
                     noise: tuple[float, float] = (0.0, 0.0), rng: np.random.Generator | None = None,
                     rest_s: float = 2.0, after_s: float = 2.0) -> tuple[LogData, float]:
    """``rest_s`` at rest, a constant push ``force`` (N, +X) for ``push_s`` during which the flange accelerates
    uniformly at ``share·F/m``, then ``after_s`` at the reached speed (:func:`_log_of`). Returns the log and ``a``."""
    n0, n1, n2 = int(rest_s / DT), int(round(push_s / DT)), int(after_s / DT)
    n = n0 + n1 + n2
    t = np.arange(n) * DT
    a = share * force / BODY.mass
    tp = np.clip(t - t[n0], 0.0, push_s)  # time pushed so far
    x = 0.5 * a * tp**2 + a * push_s * np.clip(t - t[n0] - push_s, 0.0, None)
    pushing = (t >= t[n0]) & (t < t[n0] + push_s - 1e-9)
    acc = np.where(pushing, a, 0.0)
    return _log_of(t, np.where(pushing, force, 0.0), acc, a * tp, x, noise, rng), a


def test_a_closed_form_push_gives_back_its_impulse_exactly_without_noise():
    log, _ = _closed_form_log(force=5.0, push_s=0.32)
    free = dataclasses.replace(P, translational_damping=0.0, translational_decay=1.0)  # the model keeps m·Δv
    out = push_phase(log, BODY, free, EstimateInputs(BODY))
    assert out["available"] and out["reference"] == "estimated"
    assert len(out["pushes"]) == 1
    push = out["pushes"][0]
    assert push["reference"] == "estimated"
    # J = F·T = 1.6 N·s (40 rows of 5 N) along +X, nothing elsewhere; 5e-5 N·s is what the zero-phase filter leaves
    # of its transient 2.5/f_c after a step in acceleration (the window margin).
    np.testing.assert_allclose(push["impulse_n_s"], [1.6, 0.0, 0.0], atol=5e-5)
    assert push["impulse_std_n_s"] == [0.0, 0.0, 0.0]  # no noise: the log's rest phase says σ = 0
    # The body moved with half the push's acceleration: a free body that received m·Δv = J/2.
    assert push["momentum_error_pct"] == pytest.approx(50.0, abs=1e-2)


def test_a_wrong_payload_mass_moves_the_estimate_by_the_mass_error_times_the_velocity_change():
    log, a = _closed_form_log(force=5.0, push_s=0.32)
    right = push_phase(log, BODY, P, EstimateInputs(BODY))["pushes"][0]
    dm = 0.8
    heavier = dataclasses.replace(BODY, mass=BODY.mass + dm)
    # The UR still compensates the gravity of the configured 7.148 kg: only the inertial term changes, the
    # static difference (Δm·g) is in the reading at rest and the local baseline takes it out.
    wrong = push_phase(log, BODY, P, EstimateInputs(heavier, configured_mass=BODY.mass,
                                                    configured_com=BODY.com))["pushes"][0]
    dv = a * 0.32
    shift = np.array(wrong["impulse_n_s"]) - np.array(right["impulse_n_s"])
    np.testing.assert_allclose(shift, [dm * dv, 0.0, 0.0], atol=2e-5)


def test_the_payload_sigma_enters_the_impulse_sigma_as_sigma_m_times_delta_v():
    from control.analysis.wrench_estimate import PayloadStd

    log, a = _closed_form_log(force=5.0, push_s=0.32)
    push = push_phase(log, BODY, P, EstimateInputs(BODY, PayloadStd(mass=0.05)))["pushes"][0]
    assert push["impulse_std_n_s"][0] == pytest.approx(0.05 * a * 0.32, rel=1e-3)


def test_the_contact_window_gives_the_closed_form_impulse_of_a_half_sine_push_while_the_arm_keeps_accelerating():
    """A soft push ``F₀ sin(π s/T)`` (T = 0.3 s) whose arm motion outlasts it: the flange's acceleration is the smooth
    bump ``a₀ sin²(π s/2T)`` over 2T, so at the contact's end the arm is still accelerating (as in paper mode, where
    the EMA lags the push). Only the contact is summed; the inertial part is m·Δv_c at its ends. Closed form:
    ``J = 2 F₀ T/π``, nothing off the push axis."""
    f0, big_t, a0 = 6.0, 0.3, 0.4
    t = np.arange(int(5.0 / DT)) * DT
    s = t - 2.0
    on = (s >= 0.0) & (s <= big_t)
    moving = (s >= 0.0) & (s <= 2 * big_t)
    u = np.clip(s, 0.0, 2 * big_t)
    accel = np.where(moving, a0 * np.sin(np.pi * u / (2 * big_t)) ** 2, 0.0)
    speed = a0 * (u / 2 - big_t / (2 * np.pi) * np.sin(np.pi * u / big_t))
    position = (a0 * (u**2 / 4 + big_t**2 / (2 * np.pi**2) * (np.cos(np.pi * u / big_t) - 1))
                + a0 * big_t * np.clip(s - 2 * big_t, 0.0, None))
    log = _log_of(t, np.where(on, f0 * np.sin(np.pi * np.clip(s, 0, big_t) / big_t), 0.0), accel, speed, position)
    push = push_phase(log, BODY, P, EstimateInputs(BODY))["pushes"][0]
    closed = 2 * f0 * big_t / np.pi  # 1.146 N·s
    # The rows sample the sine at 125 Hz: the midpoint rule's error (π dt/T)²/24 = 2.9e-4 of J bounds the difference.
    np.testing.assert_allclose(push["impulse_n_s"], [closed, 0.0, 0.0], atol=3e-4 * closed)
    # The whole contact and not much more is summed: it starts within 0.1 s before the push (the low-passed force's
    # zero crossing), not 2.5/f_c = 0.31 s.
    assert -0.1 <= push["start_s"] - 2.0 <= 0.0
    assert big_t <= push["contact_s"] <= big_t + 0.2


def test_an_electrical_spike_in_the_contact_is_removed_by_its_norm_even_when_every_component_is_under_the_threshold():
    """An 80 N spike (the simulator's size) along (1, 1, 1)/√3 has 46.2 N on each axis, under the 50 N ``force_spike``
    threshold that Eq. 7 applies to ``|F|``: kept, it would add 46.2·dt = 0.37 N·s to each axis of the impulse."""
    log, _ = _closed_form_log(force=5.0, push_s=0.32)
    clean = push_phase(log, BODY, P, EstimateInputs(BODY))["pushes"][0]["impulse_n_s"]
    reading = np.asarray(log.vector("wrench_unbiased", 6)).copy()
    reading[int(2.0 / DT) + 20, :3] += 80.0 / np.sqrt(3.0)  # mid-contact
    cols = {"timestamp": log.time, "wrench_unbiased": reading}
    for name in ("actual_TCP_pose", "actual_TCP_speed", "model_pose"):
        cols[name] = np.asarray(log.vector(name, 6))
    cols["model_velocity"] = np.asarray(log.vector("model_velocity", 3))
    spiked = push_phase(LogData.from_arrays(cols), BODY, P, EstimateInputs(BODY))["pushes"][0]["impulse_n_s"]
    # The spike sample becomes its ±2 neighbours' median, here the push's own 5 N − m·a: nothing changes.
    np.testing.assert_allclose(spiked, clean, atol=1e-9)


def test_the_impulse_sigma_matches_the_scatter_over_seeds_and_sits_near_the_noise_floor():
    """200 synthetic logs of one constant push (5 N for 0.32 s, 40 rows; 1.6 s at rest before it) with the paper's
    white noise (0.3 N, 0.02 N·m): ``z = (Ĵ − J)/σ_J`` must scatter as a unit normal on every axis, without bias
    (the window is chosen from the same noisy data), and σ_J must sit near the Cramér–Rao floor
    ``σ_n dt √(n_c (1 + n_c/N_b))`` of summing the 40 contact rows alone with the bias from the 125 baseline rows
    (0.0174 N·s; the old window's 2 × 0.31 s margins, about 128 rows, made σ_J 2.2× that)."""
    from control.analysis.push_estimate import estimated_impulses, log_estimate
    from control.analysis.wrench_estimate import impulse_noise_floor

    rng = np.random.default_rng(16)
    z, sig = [], []
    for _ in range(200):
        log, _ = _closed_form_log(force=5.0, push_s=0.32, noise=(0.3, 0.02), rng=rng, rest_s=1.6, after_s=0.8)
        est = log_estimate(log, EstimateInputs(BODY), P)
        assert est is not None
        found = estimated_impulses(est, P, EstimateInputs(BODY))
        assert len(found) == 1
        imp = found[0][1]
        z.append((imp.impulse - [1.6, 0.0, 0.0]) / imp.impulse_std)
        sig.append(imp.impulse_std[0])
    z_arr = np.array(z)
    # 200 draws: the sample σ of a unit normal is 1 ± 0.05, the mean 0 ± 0.071 (1σ); bounds at 3σ.
    assert np.all(np.abs(z_arr.std(axis=0, ddof=1) - 1.0) < 0.15), z_arr.std(axis=0, ddof=1)
    assert np.all(np.abs(z_arr.mean(axis=0)) < 0.21), z_arr.mean(axis=0)
    floor = impulse_noise_floor(0.3, DT, 40, 125)
    assert floor < np.mean(sig) < 1.3 * floor, np.mean(sig) / floor


def _sim_run(tmp_path, name: str) -> tuple[object, object]:
    """push_x without the velocity drag, spikes and drift, and a trace of white noise (the ideal world: the paper's
    0.3 N noise alone puts σ_J ≈ 2 % into the estimate, which benchmarks/push_phase.py --estimate measures over
    seeds; a live sensor never repeats itself, the loop stops on a frozen one), the default config, 125 Hz."""
    sc = load_scenario(SCENARIO_DIR / "push_x.yaml")
    sc = dataclasses.replace(sc, sensor=dataclasses.replace(sc.sensor, velocity_drag=0.0, spike_rate_hz=0.0,
                                                            force_noise_std=0.01, torque_noise_std=0.001,
                                                            drift_std=(0.0, 0.0)))
    cfg = load_mockup()
    cfg = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, bias_samples=250))
    path = tmp_path / f"{name}.csv"
    result = run_session(SimRobot(sc, rate_hz=125.0),
                         RunOptions(config=cfg, limits=load_robot_limits(), rate_hz=125.0, duration_s=5.0,
                                    log_path=path, status=False))
    assert result.ok, result
    return path


def _strip_truth(path, out):
    header = read_header(path)
    keep = [i for i, h in enumerate(header) if not h.startswith("true_external_wrench")]
    assert len(keep) == len(header) - 6
    with open(path, encoding="utf-8") as src, open(out, "w", encoding="utf-8") as dst:
        for line in src:
            if line.startswith("#"):
                dst.write(line)
                continue
            parts = line.rstrip("\n").split(",")
            dst.write(",".join(parts[i] for i in keep) + "\n")
    shutil.copy(meta_path(path), meta_path(out))


@pytest.mark.slow
def test_a_log_without_ground_truth_gives_the_push_phase_of_the_full_log(tmp_path):
    path = _sim_run(tmp_path, "full")
    stripped = tmp_path / "stripped.csv"
    _strip_truth(path, stripped)
    _, full = run_validation(path)
    _, blind = run_validation(stripped)
    true_push = full.push_phase["pushes"][0]
    assert full.push_phase["reference"] == "ground_truth" and true_push["reference"] == "ground_truth"
    assert blind.push_phase["available"] and blind.push_phase["reference"] == "estimated"
    assert len(blind.push_phase["pushes"]) == 1
    est = blind.push_phase["pushes"][0]
    assert est == true_push["estimated"]  # the side-by-side column of the full log is what a lab gets
    jt, je = np.array(true_push["impulse_n_s"]), np.array(est["impulse_n_s"])
    assert np.linalg.norm(je - jt) / np.linalg.norm(jt) < 0.02
    assert np.all(np.abs(je - jt) < 3.0 * np.array(est["impulse_std_n_s"]) + 1e-9)
    assert abs(est["momentum_error_pct"] - true_push["momentum_error_pct"]) < 2.0
    assert abs(est["rotation_rms_deg"] - true_push["rotation_rms_deg"]) < 0.3


def test_cli_payload_flag_changes_the_estimate_and_a_bad_file_is_one_line(tmp_path, capsys):
    from test_validation import write_synthetic

    from control.cli import main
    from control.config import write_yaml_atomic

    log = write_synthetic(tmp_path / "run.csv")
    bad = tmp_path / "bad.yaml"
    bad.write_text("payload: {mass: -1}\n", encoding="utf-8")
    report = tmp_path / "rep"
    assert main(["validate", str(log), "--payload", str(bad), "--report", str(report)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.yaml" in err[0] and "Traceback" not in err[0]
    assert not report.exists()  # nothing written
    good = tmp_path / "heavier.yaml"
    write_yaml_atomic(good, {"payload": {"mass": 8.0, "com": BODY.com.tolist(), "inertia": BODY.inertia.tolist()}},
                      backup=False)
    assert main(["validate", str(log), "--payload", str(good), "--json"]) == 0
    out, err = capsys.readouterr()
    assert "--payload" in err  # the note says which payload the estimate used
