"""The estimating side of the online identification (``control.online.estimation``): the residual drag on the reading
as a parameter of the estimator with the configured drag as its prior, against a drag added to
independently simulated sensor data."""

from __future__ import annotations

import numpy as np

from control.online.estimation import RECORD_WIDTH, EstimationCore, fill_record
from control.payload import PAPER_NOISE_STD, InertialParams
from ident.online import DRAG as AT_DRAG
from ident.synthetic import SweepSpec, sweep_columns

RATE = 500.0
TRUTH = InertialParams(7.148, [0.1228, -0.0145, -0.0142], np.diag([0.384, 0.505, 0.290]))
DRAG = 8.0  # N·s/m, the paper's residual drag (configs/scenarios/push_x.yaml)


def _estimate(cols: dict[str, np.ndarray], residual_drag: float) -> tuple[float, float, int, float, float]:
    """(m, σ_m, payload changes detected, k, σ_k) after the sweep; the configured body is the true one (as from
    ``ident fit``)."""
    prior = TRUTH
    pose, speed, raw = cols["actual_TCP_pose"], cols["actual_TCP_speed"], cols["ft_raw_wrench"]
    core = EstimationCore(prior, RATE, pose[0], raw[0], PAPER_NOISE_STD, residual_drag)
    rec = np.empty(RECORD_WIDTH)
    for k in range(len(pose)):
        fill_record(rec, cols["timestamp"][k], pose[k], speed[k], raw[k], False)
        core.add(rec)
    assert core.view is not None
    est = core.estimator.estimate
    return (core.view.params.mass, core.view.std["m"], core.view.changes, float(est.theta[AT_DRAG]),
            float(np.sqrt(est.cov[AT_DRAG, AT_DRAG])))


def test_the_residual_drag_is_estimated_not_taken_for_mass() -> None:
    """A sway along world X and Z at up to 0.3 m/s (the coasts' speeds and more) with the sensor reading −k·v on
    top, as the simulator's sensor does. With the drag configured (its prior 8 ± 0.8 N·s/m) and without (0 ± 20),
    the mass comes out within 3σ of the truth, nothing reads as a change of payload, and the drag within 3σ of
    8 N·s/m. Before the drag was a parameter, a drag not configured was taken for a new payload or biased the mass
    by more than 5σ."""
    rng = np.random.default_rng(3)
    cols = [sweep_columns(SweepSpec("translation", axis, 0.1, 0.5, 4.0), TRUTH, RATE, rng=rng) for axis in (0, 2)]
    joined = {k: np.concatenate([c[k] + (4.0 * i if k == "timestamp" else 0.0) for i, c in enumerate(cols)])
              for k in ("timestamp", "actual_TCP_pose", "actual_TCP_speed", "ft_raw_wrench")}
    joined["ft_raw_wrench"][:, :3] -= DRAG * joined["actual_TCP_speed"][:, :3]
    for configured in (DRAG, 0.0):
        m, s, changes, k, sk = _estimate(joined, configured)
        assert changes == 0 and abs(m - TRUTH.mass) < 3 * s, (configured, m, s, changes)
        assert abs(k - DRAG) < 3 * sk and sk < 2.0, (configured, k, sk)
