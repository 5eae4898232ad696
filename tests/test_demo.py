"""`control demo`: the derived push scenario and the stage checks (the full run takes ~45 s and is not run here)."""

from __future__ import annotations

import numpy as np

from configs import SCENARIO_DIR
from control import cmd_demo
from control.cli import main
from control.config import DEFAULT_SCENARIO, load_scenario


def test_push_scenario_carries_the_swept_mockup(tmp_path):
    out = cmd_demo.push_scenario(SCENARIO_DIR / "push_x.yaml", DEFAULT_SCENARIO, tmp_path / "push.yaml")
    merged, push, truth = load_scenario(out), load_scenario(SCENARIO_DIR / "push_x.yaml"), load_scenario(DEFAULT_SCENARIO)
    assert merged.payload.mass == truth.payload.mass
    assert np.array_equal(merged.payload.inertia, truth.payload.inertia)
    assert np.array_equal(merged.payload.com, truth.payload.com)
    assert len(merged.pushes) == len(push.pushes) and merged.seed == push.seed
    assert np.array_equal(merged.pushes[0].force, push.pushes[0].force)


def test_a_missing_stage_is_named(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cmd_demo, "_missing", lambda module: module == "ident.cmd_fit")
    assert main(["demo", "--out-dir", str(tmp_path / "demo")]) == 2
    err = capsys.readouterr().err
    assert "stage 2/4" in err and "ident.cmd_fit" in err and "Traceback" not in err
