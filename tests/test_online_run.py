"""``controller.online_identification`` in ``control run`` on the simulator: off, the paper's loop bit for
bit; on, the estimator beside the loop, its columns, and no update taken when the config is already right."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from control.config import CONFIG_DIR, load_mockup, load_robot_limits, load_scenario
from control.logs import read_log
from control.online.identification import LOG_FIELDS
from control.robot.sim.backend import SimRobot
from control.runner import RunOptions, run_session

RATE = 125.0
PUSH_X = load_scenario(CONFIG_DIR / "scenarios" / "push_x.yaml")  # true mock-up = the config's (Table 1)


def _run(tmp_path: Path, name: str, config_text: str, duration: float = 12.0):  # type: ignore[no-untyped-def]
    folder = tmp_path / name
    folder.mkdir()
    cfg_path = folder / "mockup.yaml"
    cfg_path.write_text(config_text, encoding="utf-8")
    opts = RunOptions(load_mockup(cfg_path), load_robot_limits(), RATE, duration, folder / "run.csv", status=False)
    result = run_session(SimRobot(PUSH_X, rate_hz=RATE), opts)
    assert result.exit_code == 0, result.reason
    return read_log(result.log_path)


def _with_key(value: str) -> str:
    text = (CONFIG_DIR / "mockup.yaml").read_text(encoding="utf-8")
    assert "\ncontroller:\n" in text
    return text.replace("\ncontroller:\n", f"\ncontroller:\n  online_identification: {value}\n", 1)


def test_off_is_the_paper_loop_bit_for_bit(tmp_path: Path) -> None:
    """The key absent and the key false: the same columns and the same numbers in every controller column (the
    loop's wall-clock compute time aside)."""
    absent = _run(tmp_path, "absent", (CONFIG_DIR / "mockup.yaml").read_text(encoding="utf-8"), duration=4.0)
    off = _run(tmp_path, "off", _with_key("false"), duration=4.0)
    assert list(absent.columns) == list(off.columns) and not any(c.startswith("online_") for c in off.columns)
    for col in absent.columns:
        if col == "loop_compute_s":
            continue
        assert np.array_equal(absent.columns[col], off.columns[col], equal_nan=True), col


def test_on_with_the_right_config_takes_no_update_and_agrees_with_the_truth(tmp_path: Path) -> None:
    log = _run(tmp_path, "on", _with_key("true"))
    for name, width in LOG_FIELDS:
        assert (name if width == 1 else f"{name}_0") in log.columns
    meta = log.meta
    assert meta["payload_updates"] == []  # the push and the coast are no reason to change a correct body
    cols = log.columns
    assert np.all(cols["payload_mass"] == PUSH_X.payload.mass)
    m, s = cols["online_mass"][-1], cols["online_mass_std"][-1]
    assert np.isfinite(m) and np.isfinite(s)
    assert abs(m - PUSH_X.payload.mass) < 4 * s and abs(m - PUSH_X.payload.mass) < 0.03 * PUSH_X.payload.mass
    assert cols["online_changes"][-1] == 0


def _wrong_config_run(tmp_path: Path, scenario: str, mass_scale: float):  # type: ignore[no-untyped-def]
    """``scenario`` with the config's mass scaled (the true body is Table 1), online identification on, the residual
    drag configured as ``ident fit --coast`` writes it: ``(exit code, log, true mass)``."""
    sc = load_scenario(CONFIG_DIR / "scenarios" / f"{scenario}.yaml")
    cfg = load_mockup()
    ctrl = dataclasses.replace(cfg.controller, online_identification=True,
                               push_phase=dataclasses.replace(cfg.controller.push_phase,
                                                              residual_drag=sc.sensor.velocity_drag))
    cfg = dataclasses.replace(cfg, controller=ctrl,
                              payload=dataclasses.replace(cfg.payload, mass=cfg.payload.mass * mass_scale))
    opts = RunOptions(cfg, load_robot_limits(), RATE, 16.0, tmp_path / f"{scenario}.csv", status=False)
    result = run_session(SimRobot(sc, rate_hz=RATE), opts)
    return result.exit_code, read_log(tmp_path / f"{scenario}.csv"), sc.payload.mass


@pytest.mark.parametrize("scale", [0.5, 1.5])
def test_a_config_50_percent_off_is_corrected_by_a_push_along_gravity(tmp_path: Path, scale: float) -> None:
    """push_z (a shove along gravity: it accelerates the mass against the sensor's bias) with the config's mass 50 %
    light or heavy: the data alone contradict the config, the prior is dropped, the estimate converges within 3σ of
    the truth, the controller takes it and runs to the duration (never the workspace floor: the correction's weight
    is not read as a push). Before, the estimate stayed at the config (3.72 ± 0.10 kg for 7.148)."""
    code, log, truth = _wrong_config_run(tmp_path, "push_z", scale)
    assert code == 0
    cols = log.columns
    m, s = cols["online_mass"][-1], cols["online_mass_std"][-1]
    assert abs(m - truth) < 3 * s and abs(m - truth) < 0.05 * truth, (m, s)
    assert log.meta["payload_updates"]
    assert abs(cols["payload_mass"][-1] - truth) < 0.1 * truth
    assert 0.0 < log.meta["online_identification"]["configured_body_contradicted_at_s"] < 16.0


def test_a_config_50_percent_light_is_found_out_but_kept_while_the_data_are_weak(tmp_path: Path) -> None:
    """push_x (a horizontal shove: only the coasts' small decelerations carry the absolute mass): the estimate
    converges within 3σ of the truth with a σ of ~9 %, above the 8 % a weak mass must reach to be taken; the
    controller keeps the config and the run reaches its duration."""
    code, log, truth = _wrong_config_run(tmp_path, "push_x", 0.5)
    assert code == 0
    cols = log.columns
    m, s = cols["online_mass"][-1], cols["online_mass_std"][-1]
    assert abs(m - truth) < 3 * s and s < 0.15 * truth, (m, s)
    assert np.all(cols["payload_mass"] == cols["payload_mass"][0])
