"""Residual diagnostics, and the warning for structure the sensor model lacks.

Data: the forward model (control.payload.sensor_wrench through ident.synthetic) on the paper's protocol, shortened
(1 cycle per translation, 4 s per rotation) so that 100 seeds stay cheap. The misfits are added to the wrench
outside the code under test: a bias constant in base axes, a 10 ms delay of the wrench (interpolated), crosstalk
from joint velocities (worked out from the poses by the UR10e's own inverse kinematics, not from the TCP twist the
probes use), and two the issue does not name (a 3 % gain error of one channel, drag ∝ velocity). Coloured noise
that the model does explain (AR(1) 0.95, the hardware preset, a ringing 2nd-order sensor) must not warn.
"""

from __future__ import annotations

import functools
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import lfilter

from control.config import load_mockup, load_scenario
from ident.diagnostics import ALPHA, fit_ar, ljung_box
from ident.fit import RESIDUAL_FIGURE, accumulate, prepare_arrays, residual_diagnostics, robust_covariance
from ident.inertial import fit_wls
from trajectories.frames import rotvec_to_matrix_batch
from ident.regressor import NormalEquations
from ident.synthetic import joint_velocities, paper_protocol, sensor_noise, sweep_columns, with_misfit, write_sweep_log

RATE = 500.0
BIAS = np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])
ROOT = Path(__file__).resolve().parents[1]


@functools.lru_cache(maxsize=None)
def clean() -> tuple:
    truth = load_scenario().payload
    cols = [sweep_columns(s, truth, RATE, noise_std=None, bias_tcp=BIAS) for s in paper_protocol(1, 4.0)]
    return cols, load_mockup().payload


@functools.lru_cache(maxsize=None)
def joint_speeds() -> list[np.ndarray]:
    return [joint_velocities(c) for c in clean()[0]]


def misfit_wrench(i: int, c: dict, kind: str | None) -> np.ndarray:
    if kind is None:
        return c["ft_raw_wrench"].copy()
    return with_misfit(c, kind, joint_speeds()[i] if kind == "crosstalk" else None)


def ringing(n: int, rng: np.random.Generator) -> np.ndarray:
    """A sensor resonance the issue does not name: white noise through a 2nd-order 40 Hz, ζ = 0.1 resonator."""
    w0, zeta, dt = 2 * math.pi * 40.0, 0.1, 1.0 / RATE
    r = math.exp(-zeta * w0 * dt)
    a = [1.0, -2 * r * math.cos(w0 * dt * math.sqrt(1 - zeta**2)), r * r]
    x = lfilter([1.0], a, rng.normal(size=(n + 2000, 6)), axis=0)[2000:]
    return x / x.std(axis=0) * np.array([0.3, 0.3, 0.3, 0.02, 0.02, 0.02])


def diagnose_seed(noise: str, seed: int, misfit: str | None = None):
    cols, fallback = clean()
    rng = np.random.default_rng(seed)
    prepared, ne = [], NormalEquations()
    for i, c in enumerate(cols):
        w = misfit_wrench(i, c, misfit)
        n = len(w)
        noise_t = ringing(n, rng) if noise == "ringing" else sensor_noise(n, RATE, noise, rng)
        rot = rotvec_to_matrix_batch(c["actual_TCP_pose"][:, 3:])
        w = w + np.hstack([np.einsum("nij,nj->ni", rot, noise_t[:, :3]), np.einsum("nij,nj->ni", rot, noise_t[:, 3:])])
        pl = prepare_arrays(Path(f"sweep{i}"), c["timestamp"], c["actual_TCP_pose"], w, c["actual_TCP_speed"], RATE)
        accumulate(pl, ne)
        prepared.append(pl)
    est = fit_wls(ne, fallback)
    _, _, resid = robust_covariance(prepared, est, ne.information(1.0 / est.noise_std**2), None)
    return residual_diagnostics(prepared, resid, est, None)


MISFITS = [("base bias", {"Fz"}), ("delay", {"tx", "ty", "tz"}), ("crosstalk", {"Fy", "Fz", "tx"}), ("drag", {"Fx", "Fy"})]


# The 3 % gain is only ≈ 0.07 N of structure on this protocol (its constant part is the bias, the rest looks like
# mass): white noise shows it, the hardware preset's drift hides it (p ≈ 4e-3 at seed 7): white only.
@pytest.mark.parametrize("misfit, channels, noise", [(m, c, n) for m, c in MISFITS for n in ("white", "hardware")]
                         + [("gain", {"Fz"}, "white")])
def test_misfits_trigger_the_warning_on_their_channels(misfit: str, channels: set[str], noise: str) -> None:
    diags, warnings = diagnose_seed(noise, 7, misfit)
    flagged = {d.channel for d in diags if d.misfit}
    assert channels <= flagged, (misfit, noise, [(d.channel, f"{d.structure_p:.1e}") for d in diags])
    assert len(warnings) == len(flagged)
    for line in warnings:
        assert line.startswith("warning: the ") and "structure the sensor model lacks" in line
        assert RESIDUAL_FIGURE in line and "\n" not in line
    assert any(f"the {ch} residual" in line for line in warnings for ch in channels)


def test_delay_and_base_bias_are_named_for_what_they_are() -> None:
    diags = {d.channel: d for d in diagnose_seed("white", 3, "base bias")[0]}
    assert diags["Fz"].likely == "base axes", diags["Fz"].group_p
    diags = {d.channel: d for d in diagnose_seed("white", 3, "crosstalk")[0]}
    assert diags["Fz"].likely == "twist", diags["Fz"].group_p


@pytest.mark.parametrize("noise", ["white", "ar1"])
def test_clean_data_does_not_warn_in_95_of_100_seeds(noise: str) -> None:
    warned = 0
    for seed in range(100):
        diags, warnings = diagnose_seed(noise, 5000 + seed)
        warned += bool(warnings)
        assert len(warnings) == sum(d.misfit for d in diags)
    assert warned <= 5, f"{warned} of 100 clean {noise} fits warned"


@pytest.mark.parametrize("noise", ["hardware", "ringing"])
def test_explained_colour_does_not_warn(noise: str) -> None:
    warned = sum(bool(diagnose_seed(noise, 900 + s)[1]) for s in range(5))
    assert warned == 0


def test_colour_is_measured_not_flagged() -> None:
    diags = diagnose_seed("ar1", 11)[0]
    for d in diags:
        # AR(1) 0.95: ρ₁ = 0.95, RMS / white floor = 1/√(1 − ρ₁) ≈ 4.5, and the residual is far from white.
        assert 0.92 < d.lag1 < 0.97, d
        assert 3.6 < d.rms / d.white_floor < 5.2, d
        assert d.ljung_box_p < 1e-10 and d.ar_order >= 1 and not d.misfit
    white = diagnose_seed("white", 11)[0]
    for d in white:
        assert abs(d.lag1) < 0.05 and 0.9 < d.rms / d.white_floor < 1.1 and d.ar_order == 0, d


def test_ar_fit_and_ljung_box_against_closed_forms() -> None:
    rng = np.random.default_rng(0)
    e = rng.normal(size=50_000)
    x = lfilter([1.0], [1.0, -1.2, 0.5], e)  # AR(2): φ = (1.2, −0.5)
    phi = fit_ar([x[:25_000], x[25_000:]])
    assert len(phi) == 2 and np.allclose(phi, [1.2, -0.5], atol=0.02), phi
    assert len(fit_ar([e])) == 0
    pvals = [ljung_box(rng.normal(size=2000))[1] for _ in range(200)]
    assert 0.02 < np.mean(np.array(pvals) < 0.05) < 0.1  # the test's size under white noise
    assert ljung_box(x[:2000])[1] < 1e-12
    assert ALPHA <= 1e-3


def test_cli_warns_in_one_line_and_in_json(tmp_path: Path) -> None:
    cols, _ = clean()
    rng = np.random.default_rng(2)
    logs = []
    for i, c in enumerate(cols):
        w = misfit_wrench(i, c, "delay") + rng.normal(size=(len(c["timestamp"]), 6)) * np.array([0.3] * 3 + [0.02] * 3)
        logs.append(str(write_sweep_log(tmp_path / f"s{i}.csv", {**c, "ft_raw_wrench": w},
                                        names=["timestamp", "actual_TCP_pose", "actual_TCP_speed", "ft_raw_wrench"])))
    report = tmp_path / "report"
    out = subprocess.run([sys.executable, "-m", "ident.cli", "fit", *logs, "--json", "--dry-run", "--method", "wls",
                          "--report", str(report), "--out", str(tmp_path / "o.yaml")],
                         cwd=ROOT, capture_output=True, text=True, check=True)
    result = json.loads(out.stdout)
    assert result["warnings"] and all(str(report / RESIDUAL_FIGURE) in w for w in result["warnings"])
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("warning: the ")]
    assert lines == result["warnings"]
    flagged = {d["channel"] for d in result["residual_diagnostics"] if d["misfit"]}
    assert {"tx", "ty"} <= flagged
    assert (report / RESIDUAL_FIGURE).stat().st_size > 10_000
    assert RESIDUAL_FIGURE in (report / "summary.md").read_text()
