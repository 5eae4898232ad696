"""The estimating side of the online identification (``control.online_core``): the configured residual drag taken
out of the estimator's wrench (issue 17), against a drag added to independently simulated sensor data."""

from __future__ import annotations

import numpy as np

from control.online_core import RECORD_WIDTH, EstimationCore, fill_record
from control.payload import InertialParams
from ident.synthetic import PAPER_NOISE_STD, SweepSpec, sweep_columns

RATE = 500.0
TRUTH = InertialParams(7.148, [0.1228, -0.0145, -0.0142], np.diag([0.384, 0.505, 0.290]))
DRAG = 8.0  # N·s/m, the paper's residual drag (configs/scenarios/push_x.yaml)


def _estimate(cols: dict[str, np.ndarray], residual_drag: float) -> tuple[float, float, int]:
    """(m, σ_m, payload changes detected) after the sweep; the configured body is the true one (as from
    ``ident fit``)."""
    prior = TRUTH
    pose, speed, raw = cols["actual_TCP_pose"], cols["actual_TCP_speed"], cols["ft_raw_wrench"]
    core = EstimationCore(prior, RATE, pose[0], raw[0], PAPER_NOISE_STD, residual_drag)
    rec = np.empty(RECORD_WIDTH)
    for k in range(len(pose)):
        # The instrument: the commanded motion, as the controller's body is in control run (noise-free).
        fill_record(rec, cols["timestamp"][k], pose[k], speed[k], raw[k], cols["target_TCP_pose"][k], speed[k, :3],
                    speed[k, 3:], False)
        core.add(rec.copy())
    assert core.view is not None
    return core.view.params.mass, core.view.std["m"], core.view.changes


def test_the_configured_residual_drag_is_taken_out_of_the_estimators_wrench() -> None:
    """A sway along world X and Z at up to 0.3 m/s (the coasts' speeds and more) with the sensor reading −k·v on
    top, as the simulator's sensor does: with the drag configured the mass comes out within 3σ of the truth and
    nothing reads as a change of payload; left in, the drag is taken for a new payload, or biases the mass by more
    than 5σ."""
    rng = np.random.default_rng(3)
    cols = [sweep_columns(SweepSpec("translation", axis, 0.1, 0.5, 4.0), TRUTH, RATE, rng=rng) for axis in (0, 2)]
    joined = {k: np.concatenate([c[k] + (4.0 * i if k == "timestamp" else 0.0) for i, c in enumerate(cols)])
              for k in ("timestamp", "actual_TCP_pose", "actual_TCP_speed", "ft_raw_wrench", "target_TCP_pose")}
    joined["ft_raw_wrench"][:, :3] -= DRAG * joined["actual_TCP_speed"][:, :3]
    m, s, changes = _estimate(joined, DRAG)
    assert changes == 0 and abs(m - TRUTH.mass) < 3 * s, (m, s, changes)
    m0, s0, changes0 = _estimate(joined, 0.0)
    assert changes0 > 0 or abs(m0 - TRUTH.mass) > 5 * s0, (m0, s0, changes0)
