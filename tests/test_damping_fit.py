"""Damping/decay fit on synthetic controller logs made by the paper's recursion (Eqs. 8, 10, 11, 15)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from control.config import load_mockup
from ident.cli import main
from ident.damping import fit_decay
from ident.synthetic import write_sweep_log

RATE = 125.0
MASS = 7.148
TRUE_B, TRUE_LT, TRUE_LR = 3.0, 0.9990, 0.970
CONFIG_B, CONFIG_LT, CONFIG_LR = 2.0, 0.9998, 0.950  # deliberately off: the fit must move them


def _controller_log(path: Path, push_columns: bool, seed: int = 0) -> Path:
    """Pushes (half-sine force and torque) separated by ≥ 3 s coasts; robot speed = model speed + noise."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / RATE
    n = int(24 * RATE)
    pushes = [(1.0, np.array([20.0, 5.0, 0.0]), np.array([0.0, 0.0, 0.8])),
              (7.0, np.array([-8.0, 15.0, 4.0]), np.array([0.5, 0.0, 0.0])),
              (14.0, np.array([0.0, -12.0, -10.0]), np.array([0.0, -0.6, 0.3]))]
    inertia = np.array([0.384, 0.505, 0.290])
    v, w, c = np.zeros(3), np.zeros(3), 0
    rows = {k: np.zeros((n, 3)) for k in ("model_velocity", "wrench_f", "speed_v", "speed_w")}
    counter = np.zeros(n)
    for k in range(n):
        t = k * dt
        f = np.zeros(3)
        tau = np.zeros(3)
        for start, fp, tp in pushes:
            if start <= t < start + 0.6:
                s = math.sin(math.pi * (t - start) / 0.6)
                f, tau = fp * s, tp * s
        c = min(c + 1, 8) if np.any(np.abs(f) >= 2.5) else max(c - 2, 0)
        f_in = f if c == 8 else np.zeros(3)  # confirmation gating: force reaches the model only when saturated
        tau_in = tau if c == 8 else np.zeros(3)
        v = TRUE_LT * (v + (f_in - TRUE_B * v) / MASS * dt)
        w = TRUE_LR * (w + tau_in / inertia * dt)
        counter[k] = c
        rows["model_velocity"][k] = v
        rows["wrench_f"][k] = f_in
        rows["speed_v"][k] = v + rng.normal(scale=5e-4, size=3)
        rows["speed_w"][k] = w + rng.normal(scale=2e-3, size=3)
    cols: dict[str, np.ndarray] = {
        "timestamp": np.arange(n) * dt,
        "actual_TCP_speed": np.hstack([rows["speed_v"], rows["speed_w"]]),
        "force_counter": counter,
    }
    names = ["timestamp", "actual_TCP_speed", "force_counter"]
    if push_columns:
        cols["model_velocity"] = rows["model_velocity"]
        cols["wrench_filtered"] = np.hstack([rows["wrench_f"], np.zeros((n, 3))])
        cols["brake_factor"] = np.ones(n)
        names += ["model_velocity", "wrench_filtered", "brake_factor"]
    else:
        # Still a controller log for the auto-detection: model velocity present, no filtered force.
        cols["model_velocity"] = rows["model_velocity"]
        names += ["model_velocity"]
    meta = {"produced_by": "test", "config": {"payload": {"mass": MASS},
                                              "controller": {"rate_hz": RATE, "confirmation_steps": 8}}}
    return write_sweep_log(path, cols, meta, names=names)


def _config(path: Path) -> Path:
    cfg = yaml.safe_load(Path(load_mockup().path).read_text())  # type: ignore[arg-type]
    cfg["payload"]["mass"] = MASS
    cfg["controller"].update(rate_hz=RATE, translational_damping=CONFIG_B, translational_decay=CONFIG_LT,
                             rotational_decay=CONFIG_LR)
    path.write_text(yaml.safe_dump(cfg))
    return path


def _run(tmp_path: Path, args: list[str], capsys: pytest.CaptureFixture[str]) -> dict:
    code = main(["fit", *args, "--config", str(_config(tmp_path / "cfg.yaml")), "--out", str(tmp_path / "out.yaml"),
                 "--json"])
    assert code == 0
    return json.loads(capsys.readouterr().out)


def test_pushes_and_coasts_give_b_t_lambda_t_and_lambda_r(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = _controller_log(tmp_path / "run.csv", push_columns=True)
    out = _run(tmp_path, ["--coast", str(log)], capsys)
    d = out["damping"]
    assert d["identifiable"] == "b_t and λ_t"
    assert d["translational_damping"] == pytest.approx(TRUE_B, rel=1e-3)
    assert d["translational_decay"] == pytest.approx(TRUE_LT, abs=1e-6)
    assert d["rotational_decay"] == pytest.approx(TRUE_LR, abs=2e-3)
    assert d["translational_fit"]["correlation"] > 0.99 and d["translational_fit"]["rms"] < 2e-3
    written = load_mockup(tmp_path / "out.yaml")
    assert written.controller.translational_damping == pytest.approx(TRUE_B, rel=1e-3)
    assert written.controller.rotational_decay == pytest.approx(TRUE_LR, abs=2e-3)
    assert written.payload.mass == pytest.approx(MASS)  # no sweep logs: the payload is kept


def test_pure_coasts_identify_only_the_combined_rate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = _controller_log(tmp_path / "run.csv", push_columns=False)
    out = _run(tmp_path, [str(log)], capsys)  # detected as a controller log automatically
    d = out["damping"]
    assert d["identifiable"] == "k only" and d["kept_as_configured"] == "translational_damping"
    k_true = -RATE * math.log(TRUE_LT * (1.0 - TRUE_B / (MASS * RATE)))
    k = d["translational_fit"]["k_per_s"]
    assert abs(k - k_true) < 4 * d["translational_fit"]["k_std_per_s"] + 1e-3 * k_true
    assert d["translational_damping"] == CONFIG_B
    # The kept b_t with the fitted λ_t reproduces the same rate.
    k_back = -RATE * math.log(d["translational_decay"] * (1.0 - CONFIG_B / (MASS * RATE)))
    assert k_back == pytest.approx(k, rel=1e-9)
    assert any("only k" in n for n in d["notes"])


def test_decay_fit_on_closed_form_profiles() -> None:
    """Eq. 17 profiles with known k and different entry speeds: k recovered, its 1σ honest-sized."""
    rng = np.random.default_rng(1)
    k_true = 0.55
    times, speeds = [], []
    for s0, t0 in ((0.12, 0.0), (0.08, 20.0), (0.06, 40.0)):
        t = t0 + np.arange(0, 8.0, 1 / RATE)
        times.append(t)
        speeds.append(s0 * np.exp(-k_true * (t - t0)) + rng.normal(scale=1e-3, size=len(t)))
    fit = fit_decay(times, speeds)
    assert abs(fit.k - k_true) < 4 * fit.k_std
    assert fit.k_std < 0.01
    np.testing.assert_allclose(fit.s0, [0.12, 0.08, 0.06], atol=2e-3)


def test_settled_decay_fit_is_unbiased_by_the_servo_transient() -> None:
    """A critically damped servo (ω_s = 2/lookahead) answers a coast's ``e^(−kt)`` with the same mode plus
    ``(c₁ + c₂t)e^(−ω_s t)`` (closed form of the step-started response): fitting from the coast's first row bends k,
    fitting after :func:`servo_settle_s` recovers it within its σ."""
    from ident.damping import fit_decay_settled, servo_settle_s

    rng = np.random.default_rng(3)
    k, lookahead = -RATE * math.log(0.97), 0.05
    w_s = 2.0 / lookahead
    gain = w_s**2 / (w_s - k) ** 2  # H(−k) of ω_s²/(s + ω_s)²
    times, profiles = [], []
    for i, w0 in enumerate((np.array([0.2, -0.05, 0.03]), np.array([-0.1, 0.15, 0.0]), np.array([0.0, 0.05, 0.2]))):
        t = 10.0 * i + np.arange(0, 2.0, 1 / RATE)
        tt = (t - t[0])[:, None]
        # At the push's end the robot moves at the model's speed, its acceleration 0: y(0) = w0, y'(0) = 0.
        c1 = (1.0 - gain) * w0
        c2 = w_s * c1 + k * gain * w0
        profiles.append(gain * w0 * np.exp(-k * tt) + (c1 + c2 * tt) * np.exp(-w_s * tt)
                        + rng.normal(scale=2e-5, size=tt.shape[:1] + (3,)))
        times.append(t)
    raw = fit_decay_settled(times, profiles, 0.0, "angular velocity")
    settled = fit_decay_settled(times, profiles, servo_settle_s(lookahead, 500.0), "angular velocity")
    assert raw is not None and settled is not None
    assert abs(raw.k - k) > 5.0 * raw.k_std_statistical  # the transient bends an unsettled fit
    assert abs(settled.k - k) < 3.0 * settled.k_std and settled.k_std < 0.01 * k


def test_residual_drag_from_coast_readings_closed_form() -> None:
    """Coasts that decay at k_decay with a residual −k·v in the reading (plus the mock-up's reaction −m·a, a drift
    offset and 0.3 N noise): the fit returns k within its σ, and σ is the closed form σ_F/√(Σ (v − v̄)²), v̄ the
    mean per segment and axis (each has its own offset)."""
    from ident.damping import fit_residual_drag

    rng = np.random.default_rng(5)
    k_drag, k_decay, sigma = 8.0, 0.45, 0.3
    vs, fs, accs = [], [], []
    for v0, c in ((np.array([-0.11, 0.0, 0.0]), np.array([0.2, -0.1, 0.05])),
                  (np.array([0.0, 0.06, -0.05]), np.array([-0.3, 0.0, 0.1]))):
        t = np.arange(0.0, 8.0, 1.0 / RATE)
        v = v0 * np.exp(-k_decay * t)[:, None]
        a = -k_decay * v
        vs.append(v)
        accs.append(a)
        fs.append(-k_drag * v - MASS * a + c + rng.normal(scale=sigma, size=v.shape))
    fit = fit_residual_drag(vs, fs, accs, MASS)
    sigma_closed = sigma / math.sqrt(sum(float(np.sum((v - v.mean(axis=0)) ** 2)) for v in vs))
    assert fit.std == pytest.approx(sigma_closed, rel=0.05)
    assert abs(fit.coefficient - k_drag) < 3.0 * fit.std and fit.significant
    assert fit.residual_rms == pytest.approx(sigma, rel=0.05)
    # Leaving out the reaction: the decelerating mock-up pushes forward on the sensor, m·k_decay·v, and the drag
    # reads short by m·k_decay.
    biased = fit_residual_drag(vs, fs, [np.zeros_like(v) for v in vs], MASS)
    assert biased.coefficient == pytest.approx(k_drag - MASS * k_decay, abs=3.0 * biased.std)


@pytest.mark.slow
@pytest.mark.parametrize("drag", [8.0, 0.0])
def test_ident_fit_finds_the_simulators_residual_drag(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                      drag: float) -> None:
    """push_x on the simulator with the sensor's velocity-proportional residual (8 N·s/m as shipped, or none):
    `ident fit --coast` recovers it within 3σ and writes it for the improved push phase (0 when not significant)."""
    from configs import SCENARIO_DIR
    from control.cli import main as control_main

    sc = yaml.safe_load((SCENARIO_DIR / "push_x.yaml").read_text())
    sc["sensor"]["velocity_drag"] = drag
    scenario = tmp_path / "push.yaml"
    scenario.write_text(yaml.safe_dump(sc))
    log = tmp_path / "run.csv"
    assert control_main(["run", "--scenario", str(scenario), "--duration", "14", "--quiet", "--log", str(log)]) == 0
    capsys.readouterr()
    code = main(["fit", "--coast", str(log), "--config", str(load_mockup().path), "--out", str(tmp_path / "o.yaml"),
                 "--json"])
    assert code == 0
    out = capsys.readouterr().out
    d = json.loads(out)["damping"]["residual_drag"]
    assert abs(d["coefficient_n_s_per_m"] - drag) < 3.0 * d["std_n_s_per_m"]
    assert d["std_n_s_per_m"] < 1.0 and d["significant"] == (drag > 0)
    written = load_mockup(tmp_path / "o.yaml").controller.push_phase.residual_drag
    assert written == (pytest.approx(d["coefficient_n_s_per_m"]) if drag > 0 else 0.0)
    _assert_decays_match_the_configured_controller(json.loads(out)["damping"])


def _assert_decays_match_the_configured_controller(d: dict) -> None:
    """The simulator's robot follows the configured controller through its servo: the robot's coast rates give the
    configured λ_r and b_t within their σ, and each value names its data."""
    ctrl = load_mockup().controller
    k_r = -ctrl.rate_hz * math.log(ctrl.rotational_decay)
    rot = d["rotational_fit"]
    assert rot["quantity"] == "angular momentum" and rot["source"] == "robot"
    assert abs(rot["k_per_s"] - k_r) < 3.0 * rot["k_std_per_s"] and rot["k_std_per_s"] < 0.02 * k_r
    assert d["rotational_decay"] == pytest.approx(ctrl.rotational_decay, rel=5e-3)
    assert abs(d["translational_damping"] - ctrl.translational_damping) < 3.0 * d["translational_damping_std"]
    assert d["translational_damping_std"] < 0.01 * ctrl.translational_damping
    assert d["sources"] == {"translational_damping": "robot+controller", "translational_decay": "controller",
                            "rotational_decay": "robot"}
