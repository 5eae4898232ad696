"""The recursive (online) estimator against the batch `ident fit`, a payload change, and unexcited data.

The wrench of every synthetic sweep comes from control.payload.sensor_wrench (the forward model, independent of the
regressor both estimators use); the batch answer from `ident fit` (its own motion estimation: zero-phase filters and
differentiation of the logged pose) on the same samples written as logs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from control.payload import InertialParams
from ident.fit import FitOptions, run_fit
from trajectories.frames import rotvec_to_matrix_batch
from ident.online import OnlineInertialEstimator, OnlineSettings, WEAK_PRIOR_STD
from trajectories.numerics.centred_slope import CentredSlope
from control.payload import PAPER_NOISE_STD
from ident.synthetic import SweepSpec, paper_protocol, sweep_columns, write_sweep_log
from ident.verdicts import NOT_DETERMINED

RATE = 500.0
BIAS = np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])
TRUTH = InertialParams(7.2, [0.118, -0.016, -0.012],
                       [[0.38, 0.012, -0.008], [0.012, 0.51, 0.015], [-0.008, 0.015, 0.295]])
PRIOR = InertialParams(5.0, [0.05, 0.0, 0.0], np.diag([0.2, 0.2, 0.2]))  # a poor guess, 30 % light
PART = InertialParams(2.0, [0.05, 0.10, -0.08], np.diag([0.004, 0.004, 0.004]))  # a 2 kg part off-centre


def _feed(est: OnlineInertialEstimator, cols: dict[str, np.ndarray]) -> list[int]:
    """The sweep's samples through the causal slope into the estimator; returns the sample indices at which a
    change was detected."""
    slope = CentredSlope(1.0 / RATE)
    rot = rotvec_to_matrix_batch(cols["actual_TCP_pose"][:, 3:])
    detected = []
    for k in range(len(rot)):
        out = slope.push(cols["actual_TCP_speed"][k], (rot[k], cols["actual_TCP_speed"][k, 3:], cols["ft_raw_wrench"][k]))
        if out is None:
            continue
        acc, (r, om, w) = out
        before = est.estimate.changes
        est.add(r, acc[:3], om, acc[3:], w)
        if est.estimate.changes > before:
            detected.append(k)
    return detected


def _sweeps(body: InertialParams, seed: int, specs: list[SweepSpec]) -> list[dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [sweep_columns(s, body, RATE, bias_tcp=BIAS, rng=rng) for s in specs]


def _no_forgetting() -> OnlineSettings:
    return OnlineSettings(RATE, PAPER_NOISE_STD, memory_s=math.inf)


def test_converges_to_the_batch_fit_on_the_same_data(tmp_path: Path) -> None:
    specs = paper_protocol(cycles=2, rotation_s=6.0)
    sweeps = _sweeps(TRUTH, 11, specs)
    paths = [write_sweep_log(tmp_path / f"s{i}.csv", c, names=["timestamp", "actual_TCP_pose", "actual_TCP_speed",
                                                                "ft_raw_wrench"]) for i, c in enumerate(sweeps)]
    batch = run_fit(FitOptions(paths, method="wls", out=tmp_path / "none.yaml"))
    est = OnlineInertialEstimator(_no_forgetting(), PRIOR)
    for c in sweeps:
        assert _feed(est, c) == []  # one payload throughout: no change detected
    e, u = est.estimate, batch.uncertainty
    assert all(v == "determined" for v in e.verdicts.values()), e.verdicts
    # Same data, same weighting: the two answers differ by a small fraction of the batch 1σ (the batch filters the
    # wrench and differentiates the pose; the online one uses the logged speed's causal slope).
    assert abs(e.params.mass - batch.params.mass) < 0.2 * u.mass_std
    assert np.all(np.abs(e.params.com - batch.params.com) < 0.5 * u.com_std)
    assert np.all(np.abs(e.params.inertia - batch.params.inertia) < 1.0 * u.inertia_std)
    # And the online σ is the batch's (same information), so both are honest about the truth.
    assert 0.8 < e.std["m"] / u.mass_std < 1.25
    assert abs(e.params.mass - TRUTH.mass) < 4 * e.std["m"]
    assert np.allclose(e.theta[10:16], BIAS, atol=0.1)


def test_a_mass_step_is_detected_and_tracked() -> None:
    """2 kg attached off-centre between two protocol runs: one change, found within the persistence time, and the
    combined body's mass and CoM within 4σ afterwards; the sensor bias carries across."""
    combined = InertialParams.from_vector(TRUTH.to_vector() + PART.to_vector())
    specs = paper_protocol(cycles=2, rotation_s=6.0)
    est = OnlineInertialEstimator(_no_forgetting(), PRIOR)
    for c in _sweeps(TRUTH, 3, specs):
        _feed(est, c)
    assert est.estimate.changes == 0
    before = est.estimate.params.mass
    assert abs(before - TRUTH.mass) < 0.01
    after = _sweeps(combined, 4, specs)
    detected = _feed(est, after[0])
    assert len(detected) == 1
    # The first window's centre is sample h = 10; the change shows from there; persistence 0.5 s plus one block.
    assert detected[0] <= 10 + 0.5 * RATE + 2 * est.settings.block
    for c in after[1:]:
        assert _feed(est, c) == []
    e = est.estimate
    assert e.changes == 1
    assert abs(e.params.mass - combined.mass) < 4 * e.std["m"]
    assert abs(e.params.mass - combined.mass) / combined.mass < 0.002
    assert np.all(np.abs(e.params.com - combined.com) < 4 * np.array([e.std["cx"], e.std["cy"], e.std["cz"]]))
    assert np.allclose(e.theta[10:16], BIAS, atol=0.1)


def test_a_short_push_is_set_aside_not_learnt() -> None:
    """An external force for 0.2 s (shorter than the persistence) is not in the model: its blocks are discarded."""
    cols = _sweeps(TRUTH, 5, [SweepSpec("translation", 0, 0.1, 0.5, 4.0)])[0]
    cols["ft_raw_wrench"][1000:1100, 0] += 15.0  # N along world X, 0.2 s
    est = OnlineInertialEstimator(_no_forgetting(), TRUTH, BIAS)
    assert _feed(est, cols) == []
    assert est.rejected_blocks >= 4
    assert abs(est.estimate.params.mass - TRUTH.mass) < 4 * est.estimate.std["m"]


def _at_rest_with_a_known_bias():  # type: ignore[no-untyped-def]
    """The estimate after 2 s at rest, tool down, the bias known to 10 mN / 1 mN·m."""
    rest = _sweeps(TRUTH, 7, [SweepSpec("translation", 0, 0.0, 0.5, 2.0)])[0]
    bias_known = WEAK_PRIOR_STD.copy()
    bias_known[10:] = [0.01, 0.01, 0.01, 0.001, 0.001, 0.001]
    est = OnlineInertialEstimator(_no_forgetting(), PRIOR, BIAS, prior_std=bias_known)
    _feed(est, rest)
    return est.estimate


def test_unexcited_parameters_are_never_updated() -> None:
    """Translation only: the inertia is not determined and stays the prior's, bit for bit up to rounding; the CoM
    and mass are learnt. Static data at one orientation with a known bias: the CoM along gravity stays the prior's."""
    est = OnlineInertialEstimator(_no_forgetting(), PRIOR)
    for c in _sweeps(TRUTH, 6, paper_protocol(cycles=2)[:3]):
        _feed(est, c)
    e = est.estimate
    assert e.verdicts["inertia"] == NOT_DETERMINED
    assert np.allclose(e.params.inertia, PRIOR.inertia, rtol=0, atol=1e-12)
    assert not np.any(e.updated[4:]) and np.all(np.isnan(e.cov[4:10, 4:10]))
    assert abs(e.params.mass - TRUTH.mass) < 4 * e.std["m"]

    # At rest, tool down ({T} z along gravity): F gives m, the torques m·cx and m·cy, nothing gives cz.
    e = _at_rest_with_a_known_bias()
    assert e.verdicts["m"] == "determined" and e.verdicts["cz"] == NOT_DETERMINED
    assert e.params.com[2] == PRIOR.com[2] and math.isnan(e.std["cz"])
    assert abs(e.params.mass - TRUTH.mass) < 4 * e.std["m"]
    assert np.all(np.abs(e.params.com[:2] - TRUTH.com[:2]) < 4 * np.array([e.std["cx"], e.std["cy"]]))


def test_instruments_remove_the_bias_of_noisy_differentiated_motion() -> None:
    """Noise on the measured speed (1 mm/s, 0.005 rad/s) enters the regressor through ω and its slope. Least squares
    on it is biased (attenuation: the inertia > 10 % low, the mass more than 5σ off); with the clean motion as the
    instrument the estimate is within 4σ of the truth, whose σ widen with the residual (``control run``'s own
    instrument, the motion one slope window earlier: the last test of this file)."""
    sweeps = _sweeps(TRUTH, 21, paper_protocol(cycles=2, rotation_s=6.0))
    noise = np.array([0.001] * 3 + [0.005] * 3)
    results = {}
    for use_instrument in (False, True):
        est = OnlineInertialEstimator(_no_forgetting(), PRIOR)
        rng = np.random.default_rng(5)
        for cols in sweeps:
            clean, noisy = CentredSlope(1.0 / RATE), CentredSlope(1.0 / RATE)
            rot = rotvec_to_matrix_batch(cols["actual_TCP_pose"][:, 3:])
            speed = cols["actual_TCP_speed"]
            measured = speed + rng.normal(size=speed.shape) * noise
            for k in range(len(rot)):
                got = noisy.push(measured[k], (rot[k], measured[k, 3:], cols["ft_raw_wrench"][k]))
                ref = clean.push(speed[k], (rot[k], speed[k, 3:]))
                if got is None:
                    continue
                (acc, (r, om, w)), (acc_z, (r_z, om_z)) = got, ref
                est.add(r, acc[:3], om, acc[3:], w, instrument=(r_z, acc_z[:3], om_z, acc_z[3:]) if use_instrument else None)
        results[use_instrument] = est.estimate
    ls, iv = results[False], results[True]
    # Least squares: the inertia attenuated by more than 10 % (far outside its σ), the mass off by more than 5σ.
    ls_diag_std = np.sqrt(np.diag(ls.cov))[[4, 6, 9]]
    ls_err = np.abs(np.diag(ls.params.inertia) - np.diag(TRUTH.inertia))
    assert np.max(ls_err / np.diag(TRUTH.inertia)) > 0.10 and np.max(ls_err / ls_diag_std) > 20
    assert abs(ls.params.mass - TRUTH.mass) > 5 * ls.std["m"]
    assert iv.changes == 0
    assert abs(iv.params.mass - TRUTH.mass) < 4 * iv.std["m"]
    com_std = np.array([iv.std["cx"], iv.std["cy"], iv.std["cz"]])
    assert np.all(np.abs(iv.params.com - TRUTH.com) < 4 * com_std)
    diag_std = np.sqrt(np.diag(iv.cov))[[4, 6, 9]]  # about the flange; the CoM terms are known far better
    assert np.all(np.abs(np.diag(iv.params.inertia) - np.diag(TRUTH.inertia)) < 4 * diag_std)


def test_the_absolute_mass_is_judged_on_the_data_alone() -> None:
    """At rest at one orientation the mass is "determined" only through a known bias (m·g and the bias along
    gravity read the same): the data-alone 1σ says "not determined". Translation sweeps (accelerations) determine
    it from the data, and with a weak prior both σ agree."""
    from ident.verdicts import verdict

    e = _at_rest_with_a_known_bias()
    assert e.verdicts["m"] == "determined" and verdict(e.mass_std_data, e.params.mass) == NOT_DETERMINED
    assert e.mass_std_data > 100 * e.std["m"]

    est = OnlineInertialEstimator(_no_forgetting(), PRIOR)
    for c in _sweeps(TRUTH, 6, paper_protocol(cycles=2)[:3]):
        _feed(est, c)
    e = est.estimate
    assert verdict(e.mass_std_data, e.params.mass) == "determined"
    assert 0.9 < e.mass_std_data / e.std["m"] < 1.1
    assert abs(e.params.mass - TRUTH.mass) < 4 * e.mass_std_data


def test_the_loops_instrument_removes_the_bias_of_noisy_differentiated_motion() -> None:
    """What ``control run`` runs (:class:`control.online.estimation.EstimationCore`, 500 Hz) on the same noisy speed as above:
    its instrument is the measured motion one whole slope window earlier, whose speed noise is disjoint from the
    regressor's. Least squares on the same records is attenuated (above); the core's estimate is within 4σ of the
    truth in mass, CoM and the inertia's diagonal (the config: the true body, so that its 10 % prior is fair)."""
    from control.online.estimation import RECORD_WIDTH, EstimationCore, fill_record

    rest = _sweeps(TRUTH, 7, [SweepSpec("translation", 0, 0.0, 0.5, 2.0)])[0]  # the loop starts at rest
    sweeps = [rest] + _sweeps(TRUTH, 21, paper_protocol(cycles=2, rotation_s=6.0))
    noise = np.array([0.001] * 3 + [0.005] * 3)
    rng = np.random.default_rng(5)
    core = EstimationCore(TRUTH, RATE, rest["actual_TCP_pose"][0], rest["ft_raw_wrench"][0], PAPER_NOISE_STD)
    rec = np.empty(RECORD_WIDTH)
    t0 = 0.0
    for cols in sweeps:
        speed = cols["actual_TCP_speed"] + rng.normal(size=cols["actual_TCP_speed"].shape) * noise
        for k in range(len(speed)):
            fill_record(rec, t0 + k / RATE, cols["actual_TCP_pose"][k], speed[k], cols["ft_raw_wrench"][k], False)
            core.add(rec)
        t0 += len(speed) / RATE + 1.0
        core.gap()  # the sweeps are not contiguous
    e = core.estimator.estimate
    assert e.changes == 0
    assert abs(e.params.mass - TRUTH.mass) < 4 * e.std["m"] and abs(e.params.mass - TRUTH.mass) < 0.02 * TRUTH.mass
    com_std = np.array([e.std["cx"], e.std["cy"], e.std["cz"]])
    assert np.all(np.abs(e.params.com - TRUTH.com) < 4 * com_std)
    diag_std = np.sqrt(np.diag(e.cov))[[4, 6, 9]]
    assert np.all(np.abs(np.diag(e.params.inertia) - np.diag(TRUTH.inertia)) < 4 * diag_std)
