"""What a payload switch takes back (issue 17, :mod:`control.phantom_motion`): the motion a new body's weight gave
the emulated body while it was read as a push, and nothing an operator's push gave after it.

The ledger is checked on a body whose law is written out here (``v' = v + F·dt/m``, no decay: the increments are
known in closed form), then in ``control run`` on grasp_x, where the second push comes 3 s after the part, inside
the 5 s the switch may look back."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from control.config import CONFIG_DIR, load_mockup, load_robot_limits, load_scenario
from control.analysis.push_fidelity import push_phase_section
from control.logs import read_log
from control.phantom_motion import QUIET_GAP_S, PhantomMotion
from control.robot.sim.backend import SimRobot
from control.runner import RunOptions, run_session

RATE = 125.0
DT = 1.0 / RATE
MASS = 7.0
DEADBANDS = (2.5, 0.2)


class _Body:
    """A free body in one axis (x), ``v' = v + F·dt/m``, feeding the ledger as ``control run`` does."""

    def __init__(self, ledger: PhantomMotion, v0: float = -0.04) -> None:
        self.ledger, self.v, self.t = ledger, v0, 0.0

    def run(self, seconds: float, force: float) -> float:
        """``force`` (N) for ``seconds``; returns the impulse's velocity change ``F·n·dt/m`` (m/s)."""
        n = int(round(seconds * RATE))
        for _ in range(n):
            self.t += DT
            before = (self.v, 0.0, 0.0)
            self.v += force * DT / MASS
            self.ledger.record(self.t, before, (0.0, 0.0, 0.0), (self.v, 0.0, 0.0), (0.0, 0.0, 0.0),
                               (force, 0.0, 0.0, 0.0, 0.0, 0.0))
        return force * n * DT / MASS

    def switch(self, onset: float) -> float:
        dv, _ = self.ledger.take_back(onset)
        self.v -= dv[0]
        return dv[0]


def test_a_switch_takes_back_the_weight_and_keeps_a_later_push() -> None:
    body = _Body(PhantomMotion(RATE, *DEADBANDS))
    body.run(1.0, 0.0)  # coasting at v0
    v0, onset = body.v, body.t
    body.run(0.8, 6.0)  # the part's weight (less the deadband) read as a push
    body.switch(onset)
    assert body.v == pytest.approx(v0, abs=1e-12)  # back to the motion at the onset
    missed = body.run(0.3, 3.0)  # what the first estimate still missed
    assert body.switch(onset) == pytest.approx(missed, rel=1e-9)
    assert body.v == pytest.approx(v0, abs=1e-12)
    body.run(1.0, 0.0)  # the weight is fully taken: quiet
    push = body.run(0.25, 8.0)  # the operator's push
    v_after_push = body.v
    assert v_after_push == pytest.approx(v0 + push, rel=1e-9)
    assert body.switch(onset) == 0.0  # the onset episode ended in the quiet: the push is kept
    assert body.v == v_after_push


def test_short_gaps_stay_in_the_episode_and_a_new_onset_starts_afresh() -> None:
    body = _Body(PhantomMotion(RATE, *DEADBANDS))
    body.run(0.5, 0.0)
    v0, onset = body.v, body.t
    weight = body.run(0.4, 5.0)
    body.run(0.6 * QUIET_GAP_S, 0.0)  # the estimate's first switch pending: a flicker below the deadband
    weight += body.run(0.4, 5.0)
    assert body.switch(onset) == pytest.approx(weight, rel=1e-9)
    assert body.v == pytest.approx(v0, abs=1e-12)
    body.run(2 * QUIET_GAP_S, 0.0)
    body.run(0.2, 4.0)
    assert body.switch(onset) == 0.0
    second = body.t
    other = body.run(0.3, -6.0)  # another part
    assert body.switch(second) == pytest.approx(other, rel=1e-9)


def test_an_input_below_a_tenth_of_the_deadband_is_quiet() -> None:
    """The improved push phase's EMA tail never reaches zero: a residue that small must not keep the episode open."""
    body = _Body(PhantomMotion(RATE, *DEADBANDS))
    onset = body.t
    weight = body.run(0.5, 5.0)
    residue = body.run(2 * QUIET_GAP_S, 0.09 * DEADBANDS[0]) / 2  # up to the gap's end
    body.run(0.25, 8.0)
    assert body.switch(onset) == pytest.approx(weight + residue, rel=0.01)


def _grasp_run(folder: Path, seed: int | None = None):  # type: ignore[no-untyped-def]
    """grasp_x (the shipped seed unless given), paper mode, online identification on and the residual drag
    configured (what ``ident fit --coast`` writes): ``(scenario, controller params, log)``."""
    sc = load_scenario(CONFIG_DIR / "scenarios" / "grasp_x.yaml")
    if seed is not None:
        sc = dataclasses.replace(sc, seed=seed)
    cfg = load_mockup()
    ctrl = dataclasses.replace(cfg.controller, online_identification=True,
                               push_phase=dataclasses.replace(cfg.controller.push_phase,
                                                              residual_drag=sc.sensor.velocity_drag))
    cfg = dataclasses.replace(cfg, controller=ctrl)
    path = folder / "grasp.csv"
    result = run_session(SimRobot(sc, rate_hz=RATE), RunOptions(cfg, load_robot_limits(), RATE, 16.0, path,
                                                                status=False))
    assert result.exit_code == 0, result.reason
    return sc, cfg.controller.for_rate(RATE), read_log(path)


@pytest.fixture(scope="module")
def grasp(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    return _grasp_run(tmp_path_factory.mktemp("grasp"))


def test_the_second_push_after_a_grasp_is_not_taken_back(grasp) -> None:  # type: ignore[no-untyped-def]
    """The estimate is refined after the second push, inside the 5 s look-back. The second push's momentum error
    against the combined body's target must stay within 1.5× the first push's against the unchanged body (issue
    17's goal); taking the push back with the weight made it 1.9×, ≈ 100 %."""
    sc, params, log = grasp
    updates = [u["t_s"] + log.columns["timestamp"][0] for u in log.meta["payload_updates"]]
    second = max(p.start_s for p in sc.pushes)
    assert any(second < t < sc.payload_changes[0].at_s + 5.0 for t in updates)  # the case this is about
    errors = []
    for push in sorted(sc.pushes, key=lambda p: p.start_s):
        section = push_phase_section(log, sc.payload_at(push.start_s), params)
        found = [p for p in section["pushes"] if abs(p["start_s"] - push.start_s) < 0.1]
        assert found, push
        errors.append(found[0]["momentum_error_pct"])
    assert np.isfinite(errors).all()
    assert errors[1] <= 1.5 * errors[0], errors


def test_three_seconds_after_the_grasp_the_new_body_is_known(grasp) -> None:  # type: ignore[no-untyped-def]
    """Issue 17's goal, 3 s after the part arrives: the online mass within 2 % (and within 4 of its σ) and the CoM
    within 5 mm of the combined body's (10 cm of the part's offset). With accelerations smoothed over 168 ms the
    CoM was 18 mm off; a plain fixed-point solve with held entries could run away (the mass to 10¹⁷ kg on seed 14)."""
    sc, _, log = grasp
    cols = log.columns
    t_at = sc.payload_changes[0].at_s + 3.0
    k = int(np.searchsorted(cols["timestamp"], t_at, side="right")) - 1
    truth = sc.payload_at(t_at)
    m, s = cols["online_mass"][k], cols["online_mass_std"][k]
    com = np.array([cols[f"online_com_{i}"][k] for i in range(3)])
    assert cols["online_changes"][k] == 1
    assert abs(m - truth.mass) < 0.02 * truth.mass and abs(m - truth.mass) < 4 * s, (m, s)
    assert np.max(np.abs(com - truth.com)) < 0.005, com - truth.com


def test_the_estimate_with_held_entries_does_not_run_away(tmp_path: Path) -> None:
    """grasp_x's seed 14: with the inertia held (not determined) after the grasp, a fixed-point pass for the held
    entries diverged 2.6 s after the part (the mass 6.9, −10⁸, 10¹⁷ kg in three blocks). Newton on the free rows:
    every estimate after the first update within 3 % of the combined body's mass."""
    sc, _, log = _grasp_run(tmp_path, seed=14)
    cols = log.columns
    t0 = cols["timestamp"][0]
    first = log.meta["payload_updates"][0]["t_s"] + t0
    after = cols["timestamp"] >= first
    truth = sc.payload_at(first).mass
    assert after.sum() > 500
    assert np.all(np.abs(cols["online_mass"][after] - truth) < 0.03 * truth)
