"""1σ that hold under coloured noise, and identifiability verdicts.

The truth is the forward model's (control.payload.sensor_wrench through ident.synthetic), independent of the
regressor; the errors are judged against the 1σ the fit reports, over a few noise seeds per kind (the ≥ 100-seed
figures are in benchmarks/ident_accuracy.py).
"""

from __future__ import annotations

import functools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from control.config import load_mockup, load_scenario
from control.payload import InertialParams
from ident.fit import accumulate, prepare_arrays, robust_covariance
from ident.inertial import fit_consistent, fit_wls, propagate_uncertainty
from ident.regressor import NormalEquations
from ident.synthetic import paper_protocol, sensor_noise, sweep_columns, write_sweep_log
from ident.verdicts import parameter_verdicts

RATE = 500.0
BIAS = np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])
IJ = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]
LIGHT = InertialParams(1.0, np.array([0.0, 0.01, 0.04]), np.diag([1.2e-3, 1.0e-3, 6e-4]))
"""A ≈ 1 kg gripper: its I·α at the paper's 2 rad/s² is ≈ 0.002 N·m, a tenth of the sensor's noise."""


@functools.lru_cache(maxsize=None)
def clean(which: str) -> tuple:
    truth = LIGHT if which == "light" else load_scenario().payload
    cols = [sweep_columns(s, truth, RATE, noise_std=None, bias_tcp=BIAS) for s in paper_protocol()]
    return truth, cols


def vec(p: InertialParams) -> np.ndarray:
    return np.concatenate([[p.mass], p.com, [p.inertia[i, j] for i, j in IJ]])


def fit_seed(which: str, kind: str, seed: int):
    """One fit on noisy copies of the clean sweeps: (estimate, robust 1σ, verdicts, truth)."""
    truth, cols = clean(which)
    rng = np.random.default_rng(seed)
    prepared, ne = [], NormalEquations()
    for i, c in enumerate(cols):
        w = c["ft_raw_wrench"]
        rot_noise = sensor_noise(len(w), RATE, kind, rng)
        from trajectories.frames import rotvec_to_matrix_batch

        rot = rotvec_to_matrix_batch(c["actual_TCP_pose"][:, 3:])
        # The noise lives in the sensor frame: rotate it into world axes like the wrench.
        noise_w = np.hstack([np.einsum("nij,nj->ni", rot, rot_noise[:, :3]), np.einsum("nij,nj->ni", rot, rot_noise[:, 3:])])
        pl = prepare_arrays(Path(f"s{i}"), c["timestamp"], c["actual_TCP_pose"], w + noise_w, c["actual_TCP_speed"], RATE)
        accumulate(pl, ne)
        prepared.append(pl)
    fallback = load_mockup().payload
    wls = fit_wls(ne, fallback)
    est = fit_consistent(ne, wls, fallback)
    cov, _, _ = robust_covariance(prepared, est, ne.information(1.0 / est.noise_std**2), None)
    u = propagate_uncertainty(est.params, cov, est.identified)
    std = np.concatenate([[u.mass_std], u.com_std, [u.inertia_std[i, j] for i, j in IJ]])
    return vec(est.params), std, parameter_verdicts(est.params, u, not est.inertia_identified), vec(truth)


@pytest.mark.parametrize("kind", ["white", "ar1", "hardware"])
def test_errors_stay_within_the_reported_sigma_under_coloured_noise(kind: str) -> None:
    z = []
    for seed in range(4):
        est, std, _, truth = fit_seed("table1", kind, 100 + seed)
        z.append((est - truth) / std)
    z = np.array(z)
    assert np.all(np.isfinite(z))
    # Honest: the normalised errors have about unit spread (the white-noise 1σ gave 5–14σ errors under AR(1)).
    assert np.max(np.abs(z)) < 4.5, z.round(2)
    assert 0.5 < np.sqrt(np.mean(z**2)) < 1.35, z.round(2)


def test_light_payload_inertia_not_determined_table1_determined() -> None:
    _, _, light, _ = fit_seed("light", "ar1", 7)
    _, _, heavy, _ = fit_seed("table1", "ar1", 7)
    assert light["inertia"] == "not determined", light
    assert light["m"] == "determined"
    assert heavy["inertia"] == "determined", heavy
    assert heavy["m"] == heavy["com"] == "determined"


def test_cli_keeps_an_undetermined_inertia_at_the_existing_config(tmp_path: Path) -> None:
    truth, cols = clean("light")
    rng = np.random.default_rng(3)
    paths = []
    for i, c in enumerate(cols):
        c = dict(c)
        c["ft_raw_wrench"] = c["ft_raw_wrench"] + sensor_noise(len(c["timestamp"]), RATE, "ar1", rng)
        paths.append(str(write_sweep_log(tmp_path / f"s{i}.csv", c, names=["timestamp", "actual_TCP_pose",
                                                                          "actual_TCP_speed", "ft_raw_wrench"])))
    out = subprocess.run([sys.executable, "-m", "ident.cli", "fit", *paths, "--json", "--dry-run",
                          "--out", str(tmp_path / "m.yaml")], capture_output=True, text=True, check=True)
    r = json.loads(out.stdout)
    assert r["covariance"] == "hac"
    assert r["verdicts"]["inertia"] == "not determined"
    assert r["inertia"] is None and r["inertia_std"] is None
    assert abs(r["mass"] - truth.mass) < 4 * r["mass_std"]
