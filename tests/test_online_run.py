"""``controller.online_identification`` in ``control run`` (issue 17) on the simulator: off, the paper's loop bit for
bit; on, the estimator beside the loop, its columns, and no update taken when the config is already right."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from control.config import CONFIG_DIR, load_mockup, load_robot_limits, load_scenario
from control.logs import read_log
from control.online_id import LOG_FIELDS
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
