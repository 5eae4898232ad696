"""`control demo`: the derived push scenario, the stage checks, and the whole demo end to end (about 30 s)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from configs import SCENARIO_DIR
from control.cli import demo as cmd_demo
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
    monkeypatch.setattr(cmd_demo, "_missing", lambda module: module == "ident.cli.fit")
    assert main(["demo", "--out-dir", str(tmp_path / "demo")]) == 2
    err = capsys.readouterr().err
    assert "stage 2/4" in err and "ident.cli.fit" in err and "Traceback" not in err


def _fitted_within_4_sigma_and_the_coast(out: Path) -> dict:
    """The demo's fitted payload is the scenario's true one within 4 of its claimed σ (mass, CoM, all six inertia
    entries); returns the report's one coast."""
    from control.config import load_mockup

    truth = load_scenario(DEFAULT_SCENARIO).payload
    fitted = load_mockup(out / "mockup.yaml")
    u = fitted.extra["uncertainty"]
    assert abs(fitted.payload.mass - truth.mass) < 4 * u["mass_std"]
    assert np.all(np.abs(fitted.payload.com - truth.com) < 4 * np.asarray(u["com_std"]))
    assert np.all(np.abs(fitted.payload.inertia - truth.inertia) < 4 * np.asarray(u["inertia_std"]))
    metrics = json.loads((out / "report" / "metrics.json").read_text())
    (coast,) = metrics["coasts"]
    return coast


@pytest.mark.slow
def test_the_demo_identifies_the_swept_mockup_and_validates_its_emulation(getting_started):
    """README's first command, whole (run once per session as docs/getting-started.md's first command, in the
    guide's folder): the fitted payload is the scenario's true one within 4 of its claimed σ (mass, CoM, all six
    inertia entries), and the run with that config passes the paper's checks (Simulation A exact, Sim. B = Eq. 17,
    coast correlation ≥ 0.999); the last line printed is the report's path."""
    folder, ran = getting_started
    (demo,) = [r for r in ran if r.command.startswith("control demo ")]
    assert demo.code == 0, demo.err
    out = folder / demo.command.split("--out-dir ")[1].split()[0]
    last = [ln for ln in demo.out.splitlines() if ln.strip()][-1]
    assert (folder / last).resolve() == (out / "report" / "report.md").resolve() and (folder / last).exists()
    coast = _fitted_within_4_sigma_and_the_coast(out)
    assert coast["replica_rms_mm"] == 0.0 and coast["analytic_vs_sim_b_max_mm_s"] < 1e-9
    assert coast["correlation"] >= 0.999 and coast["v0_mm_s"] > 50.0


@pytest.mark.slow
def test_the_demo_runs_on_the_mujoco_engine(tmp_path, capsys):
    """``control demo --engine mujoco``: the dynamic arm under every stage. Identification from the arm's actual
    motion recovers the true mock-up within 4 of its claimed σ (mass, CoM, inertia); the emulation coasts as the paper's
    (correlation ≥ 0.998, the paper's 0.9992 band); the replica of Simulation A is exact on this log too."""
    out = tmp_path / "demo"
    assert main(["demo", "--engine", "mujoco", "--out-dir", str(out), "--duration", "14"]) == 0
    assert load_scenario(out / "push_x-demo.yaml").engine == "mujoco"
    assert load_scenario(out / "sweep-mujoco.yaml").engine == "mujoco"
    coast = _fitted_within_4_sigma_and_the_coast(out)
    assert coast["replica_rms_mm"] == 0.0
    assert coast["correlation"] >= 0.998 and coast["v0_mm_s"] > 50.0
