"""Online identification on grasp_x in ``control run``: a 2 kg part attached 10 cm off the mock-up's
CoM during a coast, found and tracked by the estimator beside the loop (the simulator's truth is the combined body)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from control.config import CONFIG_DIR, load_mockup, load_robot_limits, load_scenario
from control.logs import read_log
from control.robot.sim.backend import SimRobot
from control.runner import RunOptions, run_session

RATE = 125.0


def _grasp_run(folder: Path, seed: int | None = None, scenario: str = "grasp_x",  # type: ignore[no-untyped-def]
               must_finish: bool = True):
    """``scenario`` (the shipped seed unless given), paper mode, online identification on and the residual drag
    configured (what ``ident fit --coast`` writes): ``(scenario, controller params, log)``; ``must_finish``: the run
    must reach its duration."""
    sc = load_scenario(CONFIG_DIR / "scenarios" / f"{scenario}.yaml")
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
    assert result.exit_code == 0 or not must_finish, result.reason
    return sc, cfg.controller.for_rate(RATE), read_log(path)


@pytest.fixture(scope="module")
def grasp(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    return _grasp_run(tmp_path_factory.mktemp("grasp"))


def test_three_seconds_after_the_grasp_the_new_body_is_known(grasp) -> None:  # type: ignore[no-untyped-def]
    """The goal, 3 s after the part arrives: the online mass within 2 % (and within 4 of its σ) and the CoM
    within 5 mm of the combined body's (10 cm of the part's offset). With accelerations smoothed over 168 ms and the
    body's commanded motion as the instrument the CoM was 18 mm off."""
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


def test_the_online_sigma_covers_the_truth_after_the_grasp(grasp) -> None:  # type: ignore[no-untyped-def]
    """Every 0.5 s from the first update to the end (through the second push), the mass and each determined CoM
    component within 4σ of the combined body's, and 95 % of them within 2.5σ. With the commanded motion as the
    instrument, over 12 seeds |z| reached 128 (44–73 % within 2σ): weak instruments let unidentified directions
    wander into the CoM with a confident σ."""
    sc, _, log = grasp
    cols = log.columns
    t = cols["timestamp"]
    first = log.meta["payload_updates"][0]["t_s"] + t[0]
    z = []
    for ts in np.arange(first, t[-1], 0.5):
        k = int(np.searchsorted(t, ts, side="right")) - 1
        truth = sc.payload_at(t[k])
        z.append((cols["online_mass"][k] - truth.mass) / cols["online_mass_std"][k])
        z += [(cols[f"online_com_{i}"][k] - truth.com[i]) / cols[f"online_com_std_{i}"][k] for i in range(3)]
    z = np.abs(np.array(z))
    z = z[np.isfinite(z)]  # NaN: not determined (held)
    assert len(z) > 40
    assert z.max() < 4.0 and np.mean(z < 2.5) >= 0.95, (z.max(), np.mean(z < 2.5))


def test_on_the_paper_hardware_a_misfit_does_not_overrule_the_config(tmp_path: Path) -> None:
    """paper_hardware_grasp_x without the sensor correction: the reading's joint-motion crosstalk and gravity offsets
    are not in the estimator's model (s² ≈ 2). The data-alone mass then said 59 ± 3 kg for the 7.148 kg mock-up, the
    configured body was dropped and 58.6 kg taken. Only data that fit the model may overrule the config: no drop,
    and every update within 10 % of the body true at its time."""
    # Uncorrected, it ends on the workspace floor after the second push (13.3 s); what matters here is what it took.
    sc, _, log = _grasp_run(tmp_path, scenario="paper_hardware_grasp_x", must_finish=False)
    assert "configured_body_contradicted_at_s" not in log.meta["online_identification"]
    t0 = log.columns["timestamp"][0]
    updates = log.meta["payload_updates"]
    assert updates
    for u in updates:
        truth = sc.payload_at(u["t_s"] + t0).mass
        assert abs(u["mass"] - truth) < 0.1 * truth, u
