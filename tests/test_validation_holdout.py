"""``ident fit TRAIN... --validate LOG...``, held-out prediction scored per channel.

The logs come from the forward model (control.payload.sensor_wrench through ident.synthetic), not from the
regressor. Expectations: a held-out log of the same payload is predicted to within its filtered noise; a
translation sweep of a payload of another mass m' (same CoM and inertia) has every channel equal to m' times a
signal of the motion, so the fit's prediction has NRMSE = |m̂ − m'|/m' in every channel with signal (closed form);
a payload a third as heavy gives NRMSE 2, R² −3: worse than a constant, flagged.
"""

from __future__ import annotations

import functools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from control.config import load_scenario
from control.payload import InertialParams
from trajectories.numerics.filters import DEFAULT_CUTOFF_HZ, lowpass
from ident.regressor import CHANNELS
from control.payload import PAPER_NOISE_STD as NOISE_STD
from ident.synthetic import HOME_ROTATION, SweepSpec, paper_protocol, sweep_columns, write_sweep_log

RATE = 500.0
ROOT = Path(__file__).resolve().parents[1]
RAW = ["timestamp", "actual_TCP_pose", "actual_TCP_speed", "ft_raw_wrench"]
TRAIN_BIAS = np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])
HELD_BIAS = np.array([-0.5, 0.9, -1.5, -0.02, 0.06, 0.01])  # the sensor re-zeroed elsewhere
HELD_TRANSLATION = SweepSpec("translation", 0, 0.08, 0.7, 4.0)
HELD_ROTATION = SweepSpec("rotation", 1, np.radians(10.0), 0.4, 7.5)


def ident(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ident.cli", *args], cwd=ROOT, capture_output=True, text=True)


# The std of white noise after the fit's zero-phase filter, measured on a long noise record (≈ 0.18 at 8 Hz, 500 Hz).
FILTERED_GAIN = float(np.std(lowpass(np.random.default_rng(1).normal(size=(200_000, 1)), RATE, DEFAULT_CUTOFF_HZ)))


@functools.lru_cache(maxsize=None)
def logs(folder: str) -> dict[str, list[str]]:
    """Training logs (noisy, Table 1 scenario payload) and held-out logs of several payloads."""
    d = Path(folder)
    truth = load_scenario().payload
    rng = np.random.default_rng(4)
    train = [str(write_sweep_log(d / f"train{i}.csv", sweep_columns(s, truth, RATE, bias_tcp=TRAIN_BIAS, rng=rng),
                                 names=RAW)) for i, s in enumerate(paper_protocol(2, 5.0))]
    out = {"train": train}
    heavy = InertialParams(1.5 * truth.mass, truth.com, truth.inertia)
    light = InertialParams(truth.mass / 3.0, truth.com, truth.inertia)
    out["same"] = [str(write_sweep_log(d / f"same_{s.kind}.csv", sweep_columns(s, truth, RATE, bias_tcp=HELD_BIAS,
                                                                               rng=rng), names=RAW))
                   for s in (HELD_TRANSLATION, HELD_ROTATION)]
    for name, body in (("heavy", heavy), ("light", light)):
        out[name] = [str(write_sweep_log(d / f"{name}.csv", sweep_columns(HELD_TRANSLATION, body, RATE, noise_std=None,
                                                                          bias_tcp=HELD_BIAS), names=RAW))]
    return out


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[str]]:
    return logs(str(tmp_path_factory.mktemp("holdout")))


@functools.lru_cache(maxsize=None)
def fit_json(train: tuple[str, ...], held: tuple[str, ...], report: str) -> tuple[dict, str]:
    out = ident("fit", *train, "--validate", *held, "--json", "--dry-run", "--report", report,
                "--out", str(Path(report).parent / "o.yaml"))
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout), out.stderr


def test_same_payload_is_predicted_to_its_noise(data: dict, tmp_path: Path) -> None:
    res, err = fit_json(tuple(data["train"]), tuple(data["same"]), str(tmp_path / "rep"))
    assert len(res["validation"]) == 2 and not any("held-out" in w for w in res["warnings"])
    for v in res["validation"]:
        assert not v["flagged"]
        with_signal = [c for c, s in v["signal"].items() if s]
        assert len(with_signal) >= 3, v
        for j, c in enumerate(CHANNELS):
            if not v["signal"][c]:
                continue
            # What is left is the filtered noise: NRMSE ≈ its std over the channel's spread.
            expected = NOISE_STD[j] * FILTERED_GAIN / v["std"][c]
            assert v["nrmse"][c] < 1.3 * expected + 0.01, (v["log"], c, v["nrmse"][c], expected)
            assert v["r2"][c] > 1.0 - (1.3 * expected + 0.01) ** 2
        # The held-out log's own bias, re-estimated from it alone: the new zero, not the training one.
        assert np.allclose(v["bias"][:3], HELD_BIAS[:3], atol=0.03) and np.allclose(v["bias"][3:], HELD_BIAS[3:], atol=0.003)
    assert "held out same_translation.csv: NRMSE / R²" in err
    for name in ("same_translation", "same_rotation"):
        assert (tmp_path / "rep" / f"validation_{name}.png").stat().st_size > 10_000


@pytest.mark.parametrize("which, ratio", [("heavy", 1.5), ("light", 1.0 / 3.0)])
def test_another_payload_misses_by_the_closed_form(data: dict, tmp_path: Path, which: str, ratio: float) -> None:
    res, err = fit_json(tuple(data["train"]), tuple(data[which]), str(tmp_path / "rep"))
    v = res["validation"][0]
    truth = load_scenario().payload
    m_fit, m_held = res["mass"], ratio * truth.mass
    h_fit, h_held = m_fit * np.array(res["com"]), m_held * truth.com
    # Along world x the sensor sees R0ᵀ(g − a): a(t)·u with u = R0ᵀe_x fixed; F_T varies as −a·m·u, τ_T as a·(u × h).
    u = HOME_ROTATION.T @ np.array([1.0, 0.0, 0.0])
    expected = np.concatenate([np.full(3, abs(m_fit - m_held) / m_held),
                               np.abs(np.cross(u, h_fit - h_held)) / np.maximum(np.abs(np.cross(u, h_held)), 1e-12)])
    with_signal = [c for c, s in v["signal"].items() if s]
    assert len(with_signal) >= 3, v  # translation along world x: a force and two torques at least
    for j, c in enumerate(CHANNELS):
        if v["signal"][c]:
            assert v["nrmse"][c] == pytest.approx(expected[j], rel=2e-3), (c, v["nrmse"][c], expected[j])
            assert v["r2"][c] == pytest.approx(1.0 - expected[j] ** 2, abs=2e-3)
    expected = float(np.max(expected[[CHANNELS.index(c) for c in with_signal]]))
    worse = expected > 1.0
    assert v["flagged"] is worse and (set(v["worse_than_constant"]) == set(with_signal) if worse else True)
    lines = [w for w in res["warnings"] if "held-out" in w]
    assert len(lines) == int(worse)
    if worse:
        assert f"{which}.csv worse than a constant" in lines[0]
        assert str(tmp_path / "rep" / f"validation_{which}.png") in lines[0] and lines[0] in err


def test_bad_held_out_logs_are_one_line_and_exit_2(data: dict, tmp_path: Path) -> None:
    out_cfg = tmp_path / "o.yaml"
    for held, words in (([str(tmp_path / "missing.csv")], "file not found"),
                        ([data["train"][0]], "both fitted and held out")):
        r = ident("fit", *data["train"], "--validate", *held, "--out", str(out_cfg))
        assert r.returncode == 2 and words in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not out_cfg.exists()
