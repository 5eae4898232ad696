"""Inertial fits on synthetic sweeps whose wrench comes from control.payload.sensor_wrench with a known truth."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest

from control.config import load_scenario
from control.payload import InertialParams
from ident.fit import FitOptions, run_fit
from ident.inertial import (log_cholesky_from_pi, pi_from_log_cholesky, propagate_uncertainty)
from ident.synthetic import SweepSpec, paper_protocol, sweep_columns, write_sweep_log

LOG_COLUMNS = ["timestamp", "actual_TCP_pose", "actual_TCP_speed", "ft_raw_wrench"]
SIGMA_BOUND = 4.0  # |error| ≤ 4σ for every parameter of a run (P ≈ 0.9994 per Gaussian parameter)


def _truth() -> InertialParams:
    return load_scenario().payload  # full inertia with products of inertia, CoM off every axis


def _write(folder: Path, specs: list[SweepSpec], truth: InertialParams, seed: int, bias: bool = True) -> list[Path]:
    rng = np.random.default_rng(seed)
    b = np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03]) if bias else None
    paths = []
    for i, spec in enumerate(specs):
        cols = sweep_columns(spec, truth, 500.0, bias_tcp=b, rng=rng)
        paths.append(write_sweep_log(folder / f"sweep{i}.csv", cols, names=LOG_COLUMNS))
    return paths


@functools.lru_cache(maxsize=None)
def _protocol_logs(tmp_root: str, bias: bool = True) -> tuple[Path, ...]:
    folder = Path(tmp_root) / ("biased" if bias else "zeroed")
    folder.mkdir(parents=True, exist_ok=True)
    # Shorter than the paper (2 cycles, 6 s rotations) to keep the suite fast; same amplitudes and frequency.
    return tuple(_write(folder, paper_protocol(cycles=2, rotation_s=6.0), _truth(), seed=11, bias=bias))


@pytest.fixture(scope="module")
def logs_dir(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(tmp_path_factory.mktemp("inertial"))


def _errors_in_sigma(result, truth: InertialParams) -> dict[str, float]:  # type: ignore[no-untyped-def]
    p, u = result.params, result.uncertainty
    out = {"m": (p.mass - truth.mass) / u.mass_std}
    for i in range(3):
        out[f"c{i}"] = (p.com[i] - truth.com[i]) / u.com_std[i]
    for i in range(3):
        for j in range(i, 3):
            if np.isfinite(u.inertia_std[i, j]):
                out[f"I{i}{j}"] = (p.inertia[i, j] - truth.inertia[i, j]) / u.inertia_std[i, j]
    return out


@pytest.mark.parametrize("method", ["wls", "consistent"])
def test_full_fit_recovers_truth_within_claimed_accuracy(logs_dir: str, method: str, tmp_path: Path) -> None:
    truth = _truth()
    result = run_fit(FitOptions(list(_protocol_logs(logs_dir)), method=method, out=tmp_path / "none.yaml"))
    z = _errors_in_sigma(result, truth)
    assert len(z) == 10
    assert max(abs(v) for v in z.values()) < SIGMA_BOUND, z
    assert result.inertia_identified and result.consistent
    # The claimed accuracy is itself meaningful (not inflated): the goals on a shortened protocol.
    assert result.uncertainty.mass_std < 0.01 * truth.mass
    assert np.all(result.uncertainty.com_std < 0.5e-3)
    assert np.all(result.uncertainty.inertia_std < 3e-3)
    np.testing.assert_allclose(result.bias, [1.2, -0.8, 2.0, 0.05, -0.04, 0.03], atol=4 * np.max(result.bias_std) + 1e-3)
    # Noise estimated from the residual matches the synthetic sensor (0.3 N, 0.02 N·m).
    np.testing.assert_allclose(result.wls.noise_std, [0.3] * 3 + [0.02] * 3, rtol=0.05)


def test_consistent_equals_wls_when_wls_is_physical(logs_dir: str, tmp_path: Path) -> None:
    logs = list(_protocol_logs(logs_dir))
    wls = run_fit(FitOptions(logs, method="wls", out=tmp_path / "none.yaml"))
    con = run_fit(FitOptions(logs, method="consistent", out=tmp_path / "none.yaml"))
    assert wls.consistent
    np.testing.assert_allclose(con.params.to_vector(), wls.params.to_vector(), rtol=1e-7, atol=1e-9)


def test_paper_method_recovers_mass_com_and_diagonal(logs_dir: str, tmp_path: Path) -> None:
    """The paper zeroes its sensor; with a zero bias its three regressions are unbiased up to the neglected
    products of inertia, which do not enter the single-channel equations of rotations about world axes."""
    truth = _truth()
    result = run_fit(FitOptions(list(_protocol_logs(logs_dir, bias=False)), method="paper", out=tmp_path / "n.yaml"))
    z = _errors_in_sigma(result, truth)
    assert set(z) == {"m", "c0", "c1", "c2", "I00", "I11", "I22"}
    assert max(abs(v) for v in z.values()) < SIGMA_BOUND, z
    assert result.paper is not None and all(0.0 < r2 <= 1.0 for r2 in result.paper.r2.values())
    assert np.all(result.params.inertia[~np.eye(3, dtype=bool)] == 0.0)


def test_translation_only_data_do_not_give_inertia(logs_dir: str, tmp_path: Path) -> None:
    logs = list(_protocol_logs(logs_dir))[:3]
    for method in ("wls", "consistent"):
        result = run_fit(FitOptions(logs, method=method, out=tmp_path / "none.yaml"))
        assert not result.inertia_identified
        assert not np.any(result.wls.identified[4:]) and np.all(result.wls.identified[:4])
        assert np.all(np.isnan(result.uncertainty.inertia_std))
        assert any("inertia not determined" in n for n in result.notes)
        z = _errors_in_sigma(result, _truth())
        assert set(z) == {"m", "c0", "c1", "c2"} and max(abs(v) for v in z.values()) < SIGMA_BOUND


def test_consistent_gives_a_physical_body_where_wls_does_not(tmp_path: Path) -> None:
    """A thin rod along z (tiny Izz) with the rotation about z barely excited: the noisy WLS Izz would go
    negative. With honest (HAC) 1σ the inertia is "not determined", so neither method reports that
    arbitrary, non-physical estimate: both keep a physical inertia and say it was not identified."""
    truth = InertialParams(2.0, [0.05, 0.01, 0.03], np.diag([0.02, 0.02, 0.0004]))
    home = np.eye(3)
    specs = [SweepSpec("translation", 0, 0.1, 0.5, 4.0), SweepSpec("translation", 1, 0.1, 0.5, 4.0),
             SweepSpec("translation", 2, 0.04, 0.5, 4.0), SweepSpec("rotation", 0, math.radians(12), 0.5, 6.0),
             SweepSpec("rotation", 1, math.radians(12), 0.5, 6.0), SweepSpec("rotation", 2, math.radians(0.4), 0.5, 6.0)]
    rng = np.random.default_rng(2)
    paths = []
    for i, spec in enumerate(specs):
        cols = sweep_columns(spec, truth, 500.0, noise_std=np.array([0.3] * 3 + [0.02] * 3), rng=rng, rotation0=home)
        paths.append(write_sweep_log(tmp_path / f"s{i}.csv", cols, names=LOG_COLUMNS))
    wls = run_fit(FitOptions(paths, method="wls", out=tmp_path / "none.yaml"))
    con = run_fit(FitOptions(paths, method="consistent", out=tmp_path / "none.yaml"))
    for fit in (wls, con):
        assert not fit.inertia_identified and fit.verdicts["inertia"] == "not determined", fit.verdicts
        assert fit.params.is_physically_consistent()
        assert np.all(np.linalg.eigvalsh(fit.params.inertia) > 0)
    assert con.consistent
    # What is determined is still right: mass and CoM within 3 of their 1σ.
    for fit in (wls, con):
        assert abs(fit.params.mass - truth.mass) <= 3 * fit.uncertainty.mass_std


def test_log_cholesky_map_round_trip_and_always_physical() -> None:
    truth = _truth()
    pi = truth.to_vector()
    np.testing.assert_allclose(pi_from_log_cholesky(log_cholesky_from_pi(pi)), pi, rtol=1e-10, atol=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(200):
        body = InertialParams.from_vector(pi_from_log_cholesky(rng.normal(size=10)))
        assert body.is_physically_consistent()


def test_uncertainty_propagation_matches_sampling() -> None:
    """First-order propagation to m, c, I_c against Monte Carlo samples of π from the same covariance."""
    truth = _truth()
    pi = truth.to_vector()
    sd = np.array([0.01, 1e-3, 1e-3, 1e-3, 5e-4, 2e-4, 5e-4, 2e-4, 2e-4, 5e-4])
    cov16 = np.full((16, 16), np.nan)
    cov16[:10, :10] = np.diag(sd**2)
    derived = propagate_uncertainty(truth, cov16, np.ones(10, dtype=bool))
    rng = np.random.default_rng(5)
    samples = pi[None, :] + rng.normal(size=(20000, 10)) * sd
    bodies = [InertialParams.from_vector(s) for s in samples]
    com = np.array([b.com for b in bodies])
    inertia = np.array([b.inertia for b in bodies])
    moments = np.array([np.linalg.eigvalsh(b.inertia) for b in bodies])
    np.testing.assert_allclose(derived.mass_std, sd[0], rtol=1e-6)
    np.testing.assert_allclose(derived.com_std, com.std(axis=0), rtol=0.05)
    np.testing.assert_allclose(derived.inertia_std, inertia.std(axis=0), rtol=0.05)
    np.testing.assert_allclose(derived.principal_moments_std, moments.std(axis=0), rtol=0.05)


def test_prior_weight_moves_the_consistent_fit_from_the_data_to_the_prior(logs_dir: str, tmp_path: Path) -> None:
    from control.config import DEFAULT_MOCKUP, load_mockup

    logs = list(_protocol_logs(logs_dir))
    prior = load_mockup(DEFAULT_MOCKUP).payload  # Table 1: 7.148 kg, diagonal inertia; the truth is 7.2 kg
    wls = run_fit(FitOptions(logs, method="wls", out=tmp_path / "n.yaml"))
    weak = run_fit(FitOptions(logs, method="consistent", out=tmp_path / "n.yaml", prior=DEFAULT_MOCKUP,
                              prior_weight=1e-6))
    strong = run_fit(FitOptions(logs, method="consistent", out=tmp_path / "n.yaml", prior=DEFAULT_MOCKUP,
                                prior_weight=1e8))
    np.testing.assert_allclose(weak.params.to_vector(), wls.params.to_vector(), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(strong.params.to_vector(), prior.to_vector(), rtol=1e-3, atol=1e-4)
    assert strong.consistent


def test_per_log_bias_recovers_each_logs_bias_and_the_payload(tmp_path: Path) -> None:
    """The paper's six sweeps, each re-zeroed with its own sensor bias (up to 2 N and 0.1 N·m apart): with one bias
    per log every parameter is within 4σ of the truth and every log's bias within 4σ of its own; one shared bias
    cannot explain the data (χ² per sample far above the noise): its HAC 1σ grow to cover the errors this causes."""
    truth = _truth()
    rng = np.random.default_rng(21)
    specs = paper_protocol(cycles=2, rotation_s=6.0)
    biases = rng.normal(size=(len(specs), 6)) * [1.0, 1.0, 1.0, 0.05, 0.05, 0.05]
    paths = []
    for i, (spec, b) in enumerate(zip(specs, biases)):
        cols = sweep_columns(spec, truth, 500.0, bias_tcp=b, rng=rng)
        paths.append(write_sweep_log(tmp_path / f"sweep{i}.csv", cols, names=LOG_COLUMNS))
    per_log = run_fit(FitOptions(paths, method="wls", out=tmp_path / "a.yaml", bias="per-log"))
    z = _errors_in_sigma(per_log, truth)
    assert len(z) == 10 and max(abs(v) for v in z.values()) < SIGMA_BOUND, z
    for log, b in zip(per_log.logs, biases):
        assert log.bias is not None and np.all(np.abs(log.bias - b) < SIGMA_BOUND * log.bias_std), (log.bias, b)
    assert np.all(log.bias_std < [0.05, 0.05, 0.05, 0.005, 0.005, 0.005])
    np.testing.assert_allclose(per_log.wls.noise_std, [0.3] * 3 + [0.02] * 3, rtol=0.05)
    shared = run_fit(FitOptions(paths, method="wls", out=tmp_path / "b.yaml"))
    assert np.all(shared.wls.noise_std[:3] > 1.5 * 0.3)  # the offsets left in the residual
    # The misfit is a correlated residual: the HAC 1σ widen to cover the error it causes (white-noise 1σ missed by
    # up to 9.6σ here), so the shared fit is honest but much less precise than the per-log one.
    assert max(abs(v) for v in _errors_in_sigma(shared, truth).values()) < SIGMA_BOUND
    print("mass std shared / per-log", shared.uncertainty.mass_std / per_log.uncertainty.mass_std,
          "com", shared.uncertainty.com_std / per_log.uncertainty.com_std)
    assert shared.uncertainty.mass_std > 3 * per_log.uncertainty.mass_std
