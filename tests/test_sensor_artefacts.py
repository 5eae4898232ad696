"""The built-in sensor's artefacts, each checked statistically against its own parameters.

Expected figures are closed forms worked out here (a first-order low pass's −3 dB point, an AR(1) process's lag-1
correlation, a geometric series for a burst's energy, σ²·t for a random walk, Poisson counts), never the model's own
intermediate values. Simulator-level checks compare a run with a term on against the same run with it off: the
motion is the same (the sensor's random numbers never move the arm), so the difference is the term alone.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import curve_fit
from scipy.signal import welch

from control.config import ConfigError, SensorArtefactParams, SensorModel, load_scenario
from control.robot.sim.sensor_artefacts import SensorArtefacts, quantise
from control.robot.sim.engine import SimulatedUR10e
from trajectories.frames import rotvec_to_matrix
from trajectories.ur10e import HOME_Q

H = 0.002
FS = 1.0 / H
QUIET = dict(force_noise_std=0.0, torque_noise_std=0.0, bias=np.zeros(6), drift_std=(0.0, 0.0), spike_rate_hz=0.0)


def run_model(params: SensorArtefactParams, n: int, sigma: float = 1.0, seed: int = 0,
              qd: np.ndarray | None = None, errors: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """``n`` ticks of the model fed with white noise of 1σ ``sigma``: (noise, error) arrays of shape (n, 6)
    (the error left zero with ``errors=False``)."""
    model = SensorArtefacts(params, H, np.random.default_rng(seed))
    white = np.random.default_rng(seed + 1000).standard_normal((n, 6)) * sigma
    g_t = np.array([0.0, 0.0, -1.0])
    noise, error = np.empty((n, 6)), np.zeros((n, 6))
    for k in range(n):
        noise[k] = model.advance((k + 1) * H, white[k])
        if errors:
            error[k] = model.error(np.zeros(6) if qd is None else qd[k], g_t)
    return noise, error


def sensor(**artefacts: object) -> SensorModel:
    return SensorModel(**QUIET, artefacts=SensorArtefactParams(**artefacts))  # type: ignore[arg-type]


def sim_of(sensor_model: SensorModel, seed: int = 0) -> SimulatedUR10e:
    return SimulatedUR10e(replace(load_scenario(), sensor=sensor_model, seed=seed))


def in_sensor_frame(snap_pose: np.ndarray, wrench_w: np.ndarray) -> np.ndarray:
    rot = rotvec_to_matrix(snap_pose[3:])
    return np.concatenate([rot.T @ wrench_w[:3], rot.T @ wrench_w[3:]])


# ----------------------------------------------------------------------------------------------- coloured noise


def test_lowpass_noise_has_its_minus_3db_point_at_the_cutoff() -> None:
    cutoff = 20.0
    noise, _ = run_model(SensorArtefactParams(noise_cutoff_hz=cutoff), 2 ** 16, errors=False)
    f, psd = welch(noise[:, :3], fs=FS, nperseg=1024, axis=0)
    psd = psd.mean(axis=1)
    band = (f > 0.0) & (f < 3.0 * cutoff)  # below 3 f_c sampling barely changes a first-order PSD

    def log_lowpass(freq: np.ndarray, log_s0: float, fc: float) -> np.ndarray:
        return log_s0 - np.log1p((freq / fc) ** 2)  # |1/(1 + j f/f_c)|²: −3 dB at f = f_c

    (_, f3), _ = curve_fit(log_lowpass, f[band], np.log(psd[band]), p0=(0.0, 10.0))
    # A continuous first-order low pass is −3 dB at its cut-off; sampled at 500 Hz the point moves by < 1 %.
    assert abs(f3 - cutoff) < 0.05 * cutoff, f3
    # The reading's 1σ is still the configured σ (the filter only colours it).
    assert abs(float(np.std(noise)) - 1.0) < 0.03
    # Far above the cut-off a first-order filter falls at 20 dB/decade: PSD(100 Hz)/PSD(≈0) ≈ (f_c/100)².
    ratio = float(np.mean(psd[(f > 95.0) & (f < 105.0)]) / np.mean(psd[1:4]))
    assert 0.7 * (cutoff / 100.0) ** 2 < ratio < 1.4 * (cutoff / 100.0) ** 2


def test_ar1_coefficient_is_recovered() -> None:
    a = 0.8
    n = 60_000
    noise, _ = run_model(SensorArtefactParams(noise_ar1=a), n, sigma=0.3, errors=False)
    x = noise[:, 2]
    rho = float(np.dot(x[1:], x[:-1]) / np.dot(x, x))
    se = math.sqrt((1.0 - a * a) / n)  # the lag-1 estimate's standard error for an AR(1) process
    assert abs(rho - a) < 4.0 * se, (rho, se)
    assert abs(float(np.std(x)) - 0.3) < 0.3 * 0.03


# ----------------------------------------------------------------------------------------------- resonance bursts


def test_bursts_ring_near_200_hz_with_the_energy_of_their_rate_and_size() -> None:
    rate, amp, tau, f_r = 20.0, 2.0, 0.02, 200.0
    params = SensorArtefactParams(resonance_force=amp, resonance_torque=0.1, resonance_rate_hz=rate,
                                  resonance_frequency_hz=f_r, resonance_decay_s=tau)
    n = 25_000  # 50 s, ≈ 1000 bursts
    _, err = run_model(params, n)
    f, psd = welch(err[:, 1], fs=FS, nperseg=1024)
    assert abs(f[int(np.argmax(psd))] - f_r) < 3.0
    # Mean square: λ · E[u_y²] · A² · Σ_k e^{−βk} sin²(θk) (k ticks since the burst, β = 2h/τ, θ = 2π f_r h; u a
    # random unit vector, E[u_y²] = 1/3). With sin² = ½(1 − cos 2θk) the sum is two geometric series:
    # ½ [1/(1 − e^{−β}) − Re 1/(1 − e^{−β + 2iθ})]; per second there are 1/h ticks.
    beta, theta = 2.0 * H / tau, 2.0 * math.pi * f_r * H
    series = 0.5 * (1.0 / (1.0 - math.exp(-beta)) - (1.0 / (1.0 - np.exp(-beta + 2j * theta))).real)
    expected = rate * H * amp ** 2 / 3.0 * series
    measured = float(np.mean(err[:, :3] ** 2))
    assert abs(measured / expected - 1.0) < 0.12, (measured, expected)  # ≈ 1000 bursts: SE ≈ 4 %


# ----------------------------------------------------------------------------------------------- drift


def test_warmup_settles_with_its_time_constant() -> None:
    delta = np.array([7.0, -2.0, 3.0, 0.0, 0.0, 0.05])
    tau = 15.0
    model = SensorArtefacts(SensorArtefactParams(warmup_offset=delta, warmup_time_constant_s=tau), H,
                            np.random.default_rng(0))
    times = np.arange(1, 30_001, 250) * H  # 0 … 60 s = 4 τ
    values = []
    k = 0
    for t in times:
        while (k + 1) * H <= t + 1e-12:
            k += 1
            model.advance(k * H, np.zeros(6))
        values.append(model.error(np.zeros(6), np.array([0.0, 0.0, -1.0]))[0])
    remaining = np.log(delta[0] - np.array(values))  # ln(Δ − e(t)) = ln Δ − t/τ
    slope = np.polyfit(times, remaining, 1)[0]
    assert abs(-1.0 / slope - tau) < 0.01 * tau
    # The clock starts at power-on (elapsed_s 0): after ≈ 4 τ the offset is Δ(1 − e^{−t/τ}) ≈ 0.98 Δ.
    assert abs(values[-1] - 7.0 * (1.0 - math.exp(-times[-1] / tau))) < 1e-9


def test_random_walk_variance_grows_linearly_with_time() -> None:
    sigma = 0.5  # N/√s
    seeds = 48
    checkpoints = (125, 250, 500)  # ticks: 0.25, 0.5, 1 s
    samples = {c: [] for c in checkpoints}
    for seed in range(seeds):
        sim = sim_of(SensorModel(**{**QUIET, "drift_std": (sigma, 0.0)}), seed=seed)
        for k in range(1, checkpoints[-1] + 1):
            sim.tick(publish=False)
            if k in checkpoints:
                samples[k].extend(sim.sensor_bias_tcp()[:3].tolist())
    for k, values in samples.items():
        var = float(np.var(values, ddof=0) + np.mean(values) ** 2)  # the walk starts at 0: E[x²] = σ² t
        expected = sigma ** 2 * k * H
        assert abs(var / expected - 1.0) < 0.35, (k, var, expected)  # 144 samples: SE of a variance ≈ 12 %


# ----------------------------------------------------------------------------------------------- steps


def test_step_jumps_arrive_at_their_rate_with_their_size() -> None:
    rate, size, duration = 5.0, 5.0, 0.04
    n = 40_000  # 80 s, ≈ 400 jumps
    _, err = run_model(SensorArtefactParams(step_rate_hz=rate, step_force=size, step_duration_s=duration), n)
    events = int(np.count_nonzero(np.any(np.diff(err[:, :3], axis=0) != 0.0, axis=1)))
    starts = events / 2.0  # every jump goes up and comes back
    expected = rate * n * H
    assert abs(starts - expected) < 4.0 * math.sqrt(expected)
    # Each jump is exactly ±J on one force axis, for its duration; torques untouched.
    assert set(np.round(np.unique(np.abs(err[:, :3])), 9)) <= {0.0, size, 2 * size, 3 * size}
    assert np.all(err[:, 3:] == 0.0)
    held = np.mean(np.any(err[:, :3] != 0.0, axis=1))
    assert abs(held - (1.0 - math.exp(-rate * duration))) < 0.03  # fraction of time inside at least one jump


# ----------------------------------------------------------------------------------------------- crosstalk


def test_crosstalk_correlates_with_wrist3_friction_as_measured() -> None:
    """Tz tracking wrist-3 friction: with the paper's 0.02 N·m noise the correlation is s/√(s² + σ²)."""
    coulomb, viscous, sigma = 0.075, 0.02, 0.02
    n = 20_000
    t = np.arange(n) * H
    qd6 = 0.6 * np.sin(2.0 * math.pi * 0.3 * t)
    qd = np.zeros((n, 6))
    qd[:, 5] = qd6
    c = np.zeros((6, 6))
    v = np.zeros((6, 6))
    c[5, 5], v[5, 5] = coulomb, viscous
    noise, err = run_model(SensorArtefactParams(crosstalk_coulomb=c, crosstalk_viscous=v), n, sigma=sigma, qd=qd)
    tz = noise[:, 5] + err[:, 5]
    friction = coulomb * np.sign(qd6) + viscous * qd6  # the joint's friction model, exact sign
    rho = float(np.corrcoef(tz, friction)[0, 1])
    s2 = float(np.var(friction))
    assert abs(rho - math.sqrt(s2 / (s2 + sigma ** 2))) < 0.01
    assert 0.93 <= rho <= 0.99  # the UR5e's measured range
    assert np.all(err[:, :5] == 0.0)


def test_crosstalk_and_gravity_offset_reach_the_simulated_reading() -> None:
    """Same joint move twice, the term on and off: the reading differs by V q̇ + C tanh(q̇/ε) + G ĝ_T."""
    c, v, g = np.zeros((6, 6)), np.zeros((6, 6)), np.zeros((6, 3))
    c[5, 5], v[5, 5], c[2, 0] = 0.15, 0.05, 1.0
    g[0] = [2.0, 0.0, -1.0]  # Fx offset: 2 N per unit ĝ_x, −1 N per unit ĝ_z
    eps = 0.05
    on = sim_of(sensor(crosstalk_coulomb=c, crosstalk_viscous=v, crosstalk_velocity_tolerance=eps, gravity_offset=g))
    off = sim_of(sensor())
    target = HOME_Q + np.array([0.3, 0.0, 0.0, 0.0, 0.4, 0.8])
    for sim in (on, off):
        assert sim.move_j(target, speed=0.8, acceleration=2.0)
    worst = 0.0
    for _ in range(800):
        a, b = on.tick(), off.tick()
        np.testing.assert_array_equal(a.q, b.q)
        diff = in_sensor_frame(a.tcp_pose, a.ft_raw_wrench - b.ft_raw_wrench)
        g_t = rotvec_to_matrix(a.tcp_pose[3:]).T @ np.array([0.0, 0.0, -1.0])
        expected = np.zeros(6)
        expected[5] = 0.05 * a.qd[5] + 0.15 * math.tanh(a.qd[5] / eps)
        expected[2] = math.tanh(a.qd[0] / eps)
        expected[0] = 2.0 * g_t[0] - g_t[2]
        worst = max(worst, float(np.max(np.abs(diff - expected))))
    assert worst < 1e-9
    assert on.motion_done


# ----------------------------------------------------------------------------------------------- reading, offsets


def test_quantisation_puts_the_sensor_reading_on_its_grid() -> None:
    res = (0.5, 0.02)
    sim = sim_of(SensorModel(force_noise_std=0.3, torque_noise_std=0.02, bias=np.zeros(6), drift_std=(0.0, 0.0),
                             spike_rate_hz=0.0, artefacts=SensorArtefactParams(resolution=res, raw_offset=np.zeros(6))))
    ref = sim_of(SensorModel(force_noise_std=0.3, torque_noise_std=0.02, bias=np.zeros(6), drift_std=(0.0, 0.0),
                             spike_rate_hz=0.0))
    steps = np.array([res[0]] * 3 + [res[1]] * 3)
    for _ in range(300):
        a, b = sim.tick(), ref.tick()
        own = in_sensor_frame(a.tcp_pose, a.ft_raw_wrench)
        assert np.all(np.abs(own / steps - np.round(own / steps)) < 1e-9)
        # Rounding moves the (otherwise identical) reading by at most half a step.
        assert np.all(np.abs(own - in_sensor_frame(b.tcp_pose, b.ft_raw_wrench)) <= 0.5 * steps + 1e-9)
    assert np.array_equal(quantise(np.array([0.26, -0.24, 0.0, 0.011, -0.009, 0.031]), res),
                          np.array([0.5, -0.0, 0.0, 0.02, -0.0, 0.04]))


def test_ft_raw_offset_survives_zeroing_and_actual_force_is_zeroed() -> None:
    offset = np.array([35.0, -20.0, 60.0, 1.5, -0.8, 0.3])
    sim = sim_of(replace(sensor(raw_offset=offset), bias=np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])))
    sim.tick()
    payload = sim.scenario.payload
    before = in_sensor_frame(sim.tcp_pose(), sim.ft_raw_wrench())
    assert sim.set_payload(payload.mass, payload.com) and sim.zero_ft_sensor()
    sim.tick()
    after_raw = in_sensor_frame(sim.tcp_pose(), sim.ft_raw_wrench())
    np.testing.assert_allclose(after_raw, before, atol=1e-9)  # not zeroed
    np.testing.assert_allclose(sim.tcp_force(), 0.0, atol=1e-9)  # zeroed (noise-free sensor)
    # What stays in ft_raw: the offset, the bias and the payload's own static load (m g, c × m g in {T}).
    rot = rotvec_to_matrix(sim.tcp_pose()[3:])
    g_t = rot.T @ np.array([0.0, 0.0, -9.81]) * payload.mass
    static = np.concatenate([g_t, np.cross(payload.com, g_t)])
    np.testing.assert_allclose(after_raw, offset + sim.scenario.sensor.bias + static, atol=1e-6)


# ----------------------------------------------------------------------------------------------- off, determinism


def test_artefacts_off_leave_the_run_bit_identical_and_use_their_own_stream() -> None:
    base = load_scenario()
    plain = SimulatedUR10e(base)
    coloured = SimulatedUR10e(replace(base, sensor=replace(base.sensor, artefacts=SensorArtefactParams(
        raw_offset=np.zeros(6)))))
    for _ in range(200):
        a, b = plain.tick(), coloured.tick()
        # raw_offset 0 before any zeroing is the same reading up to rounding: the white noise is unchanged.
        np.testing.assert_allclose(b.ft_raw_wrench, a.ft_raw_wrench, atol=1e-12)
    assert not SensorArtefactParams().active and not base.sensor.artefacts.active


def test_same_seed_same_run_and_deferred_readings_match() -> None:
    c = np.zeros((6, 6))
    c[5, 5] = 0.1
    model = sensor(noise_cutoff_hz=40.0, resonance_force=1.0, resonance_rate_hz=20.0, step_rate_hz=5.0,
                   step_force=5.0, crosstalk_coulomb=c, warmup_offset=np.full(6, 0.5), resolution=(0.05, 0.001),
                   raw_offset=np.ones(6))
    model = replace(model, force_noise_std=0.3, torque_noise_std=0.02, drift_std=(0.01, 0.001))
    target = HOME_Q + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.5])

    def run(seed: int, every: int) -> np.ndarray:
        sim = sim_of(model, seed=seed)
        sim.move_j(target, speed=1.0, acceleration=3.0)
        out = []
        for k in range(1, 801):
            sim.tick(publish=(k % every == 0))
            if k % 4 == 0:
                out.append(np.concatenate([sim.ft_raw_wrench(), sim.tcp_force()]))
        return np.array(out)

    first = run(3, 1)
    assert np.array_equal(first, run(3, 1))
    assert np.array_equal(first, run(3, 4))  # reading one tick in four gives the same values
    assert not np.allclose(first, run(4, 1))


# ----------------------------------------------------------------------------------------------- config


def write_scenario(tmp_path: Path, sensor_yaml: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text("payload: {mass: 1.0, com: [0, 0, 0.05], inertia: [0.01, 0.01, 0.01]}\nsensor:\n" + sensor_yaml)
    return path


@pytest.mark.parametrize("text, words", [
    ("  noise_cutoff_hz: 30\n  noise_ar1: 0.5\n", "sensor.noise_ar1: cannot be given with noise_cutoff_hz"),
    ("  noise_cutoff_hz: 300\n", "sensor.noise_cutoff_hz: must be < 250"),
    ("  noise_ar1: 1.0\n", "sensor.noise_ar1: must be < 1"),
    ("  resonance: {force: 1, rate: 2}\n", "sensor.resonance.rate: unknown key"),
    ("  crosstalk: {terms: [{axis: Tz, joint: 7, coulomb: 0.1}]}\n", "sensor.crosstalk.terms[0].joint: must be 1–6"),
    ("  crosstalk: {terms: [{axis: Mz, joint: 6}]}\n", "sensor.crosstalk.terms[0].axis: must be one of"),
    ("  resolution: [0.1, -0.01]\n", "sensor.resolution: must be ≥ 0"),
    ("  gravity_offset: [1, 2, 3]\n", "sensor.gravity_offset: must have shape (6, 3)"),
    ("  warmup: {offset: [7, 0, 0, 0, 0, 0], time_constant_s: 0}\n", "sensor.warmup.time_constant_s: must be > 0"),
])
def test_bad_artefact_values_are_one_line_naming_the_key(tmp_path: Path, text: str, words: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario(write_scenario(tmp_path, text))
    assert words in str(info.value) and "\n" not in str(info.value)


def test_artefact_keys_parse_into_the_model(tmp_path: Path) -> None:
    s = load_scenario(write_scenario(tmp_path, (
        "  noise_cutoff_hz: 40\n"
        "  crosstalk: {velocity_tolerance: 0.02, terms: [{axis: Tz, joint: 6, coulomb: 0.075, viscous: 0.01}]}\n"
        "  raw_offset: [30, -20, 50, 1, -1, 0.2]\n")))
    a = s.sensor.artefacts
    assert a.noise_cutoff_hz == 40.0 and a.crosstalk_velocity_tolerance == 0.02
    assert a.crosstalk_coulomb[5, 5] == 0.075 and a.crosstalk_viscous[5, 5] == 0.01
    assert np.count_nonzero(a.crosstalk_coulomb) == 1 and a.raw_offset is not None and a.active


@pytest.mark.parametrize("name, twin", [("ur10e_paper_hardware", None), ("paper_hardware_push_x", "push_x"),
                                        ("paper_hardware_push_y", "push_y"), ("paper_hardware_push_z", "push_z")])
def test_paper_hardware_presets_carry_every_term(name: str, twin: str | None) -> None:
    from configs import SCENARIO_DIR
    s = load_scenario(SCENARIO_DIR / f"{name}.yaml")
    a = s.sensor.artefacts
    assert a.noise_cutoff_hz and a.resonance_rate_hz > 0 and np.any(a.warmup_offset) and a.step_rate_hz > 0
    assert np.any(a.crosstalk_coulomb) and np.any(a.gravity_offset) and min(a.resolution) > 0
    assert a.raw_offset is not None and s.sensor.drift_std[0] > 0
    if twin is not None:  # the paper's test on the realistic sensor: the same mock-up as the ideal push_*.yaml
        ideal = load_scenario(SCENARIO_DIR / f"{twin}.yaml")
        assert s.seed == ideal.seed and len(s.pushes) == 1
        np.testing.assert_array_equal(s.payload.inertia, ideal.payload.inertia)
