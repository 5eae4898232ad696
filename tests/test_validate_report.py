"""`control validate` end to end on synthetic logs: the report renders, the JSON has the documented keys, and bad
input gives a clear message (never a traceback)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from control.cli import main
from control.logs import LogWriter, meta_path
from test_validation import P0, R0, TRACK_OFFSET, rotvec, write_synthetic

COAST_KEYS = {"start_s", "duration_s", "v0_mm_s", "speed_rms_mm_s", "correlation", "residual_force_n",
              "residual_torque_nm", "v0_tcp_mm_s", "replica_rms_mm", "analytic_vs_sim_b_max_mm_s",
              "residual_force_mean_n", "sensor_correction", "residual_torque_com_nm"}
ROTATION_KEYS = {"rms_deg", "total_rms_deg", "geodesic_rms_deg", "paper_convention_rms_deg",
                 "paper_convention_total_rms_deg"}  # the last three with the model's angular velocity logged
FIGURES = ("fig03_coast_speed.png", "fig04_timeline_world.png", "fig05_timeline_tcp.png", "fig06_residuals.png",
           "fig07_rotation.png", "fig07b_rotation_conventions.png", "fig08_angular_velocity.png", "fig09_trajectory.png", "fig10_tracking.png")


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict, str]:
    code = main(["validate", *argv, "--json"])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if out.strip() else {}), err


def check_keys(obj: dict) -> None:
    # push_phase is there whenever the log supports it: with the estimated external wrench that is
    # every log with actual_TCP_pose, the reading and the model's columns.
    assert set(obj) - {"push_phase"} == {"coasts", "rotation", "tracking", "brake_activations"}
    if "push_phase" in obj:
        assert obj["push_phase"]["available"] and obj["push_phase"]["reference"] in ("estimated", "ground_truth")
    for c in obj["coasts"]:
        assert set(c) == COAST_KEYS and len(c["v0_tcp_mm_s"]) == 3
    if obj["rotation"] is not None:
        assert set(obj["rotation"]) in ({"rms_deg", "total_rms_deg"}, ROTATION_KEYS)
        assert len(obj["rotation"]["rms_deg"]) == 3
    if obj["tracking"] is not None:
        assert set(obj["tracking"]) == {"pos_rms_mm", "pos_peak_mm", "rot_rms_deg", "rot_peak_deg"}


def test_report_renders_and_json_has_the_documented_keys(tmp_path, capsys):
    log = write_synthetic(tmp_path / "run.csv")
    code, obj, err = run_json(capsys, str(log), "--report", str(tmp_path / "rep"))
    assert code == 0
    check_keys(obj)
    assert len(obj["coasts"]) == 1
    assert obj["coasts"][0]["v0_mm_s"] == pytest.approx(100.0)
    assert obj["coasts"][0]["replica_rms_mm"] == 0.0
    assert obj["tracking"]["pos_rms_mm"] == pytest.approx(3.0)
    assert obj["brake_activations"] == 2
    rep = tmp_path / "rep"
    md = (rep / "report.md").read_text(encoding="utf-8")
    assert "Table 2" in md and "Table 3" in md and "Table 4" in md
    for name in FIGURES:
        png = rep / name
        assert png.is_file() and png.stat().st_size > 10_000, name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({name})" in md
    metrics = json.loads((rep / "metrics.json").read_text(encoding="utf-8"))
    assert {"coasts", "rotation", "tracking", "brake_activations", "notes"} <= set(metrics)


def test_text_summary_without_flags(tmp_path, capsys):
    log = write_synthetic(tmp_path / "run.csv", counter_pattern="none")
    assert main(["validate", str(log)]) == 0
    out = capsys.readouterr().out
    assert "no coast found" in out and "tracking" in out


def test_no_coast(tmp_path, capsys):
    code, obj, err = run_json(capsys, str(write_synthetic(tmp_path / "n.csv", counter_pattern="none")))
    assert code == 0
    check_keys(obj)
    assert obj["coasts"] == [] and obj["tracking"]["pos_rms_mm"] == pytest.approx(3.0)
    assert "no coast found" in err and "Traceback" not in err


def test_short_coast(tmp_path, capsys):
    code, obj, err = run_json(capsys, str(write_synthetic(tmp_path / "s.csv", counter_pattern="short")))
    assert code == 0 and obj["coasts"] == []
    assert "< 1 s" in err


def test_truncated_last_line_is_dropped_and_said(tmp_path, capsys):
    log = write_synthetic(tmp_path / "t.csv")
    with log.open("a", encoding="utf-8") as f:
        f.write("5.0,0.5,0.2")  # a crash mid-write
    code, obj, err = run_json(capsys, str(log))
    assert code == 0 and len(obj["coasts"]) == 1
    assert "truncated" in err


def test_missing_controller_columns_and_no_sidecar(tmp_path, capsys):
    path = tmp_path / "ur.csv"
    fields = [("timestamp", 1), ("actual_TCP_pose", 6), ("actual_TCP_speed", 6), ("target_TCP_pose", 6)]
    with LogWriter(path, fields, {}) as w:
        for k in range(100):
            pose = np.concatenate([P0, rotvec(R0)])
            w.write(k / 125.0, pose, np.zeros(6), np.concatenate([pose[:3] + TRACK_OFFSET, pose[3:]]))
    meta_path(path).unlink()
    code, obj, err = run_json(capsys, str(path), "--report", str(tmp_path / "rep"))
    assert code == 0
    check_keys(obj)
    assert obj["coasts"] == [] and obj["rotation"] is None and obj["brake_activations"] is None
    assert obj["tracking"]["pos_peak_mm"] == pytest.approx(3.0)
    assert "force_counter" in err and "sidecar" in err and "Traceback" not in err
    assert (tmp_path / "rep" / "report.md").is_file() and (tmp_path / "rep" / "fig10_tracking.png").is_file()


@pytest.mark.parametrize("content", [None, "", "time,x\n1,2\n", "timestamp,a\n"])
def test_unusable_file_is_one_line_and_exit_2(tmp_path, capsys, content):
    path = tmp_path / "bad.csv"
    if content is not None:
        path.write_text(content, encoding="utf-8")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("control validate: error:") and "Traceback" not in err and len(err.strip().splitlines()) == 1


# ------------------------------------------------------------------------------- the paper's three push scenarios

SCENARIOS = ("push_x", "push_y", "push_z")


@pytest.fixture(scope="module")
def scenario_runs(tmp_path_factory: pytest.TempPathFactory):
    """`control run` on each push scenario (simulator, 125 Hz, default 20 s), then the validation of its log."""
    from configs import SCENARIO_DIR
    from control.analysis.report import run_validation

    out = {}
    folder = tmp_path_factory.mktemp("scenarios")
    for name in SCENARIOS:
        scenario = SCENARIO_DIR / f"{name}.yaml"
        # The scenarios ship with the package: a missing one is a broken install, not a reason to skip.
        assert scenario.is_file(), f"{scenario} is missing from the install"
        log = folder / f"{name}.csv"
        code = main(["run", "--scenario", str(scenario), "--log", str(log), "--quiet"])
        assert code == 0, f"control run on {name} exited {code}"
        out[name] = run_validation(log)[1]
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIOS)
def test_push_scenario_validates(scenario_runs, name):
    res = scenario_runs[name]
    assert len(res.coasts) >= 1, res.notes
    assert res.replica is not None and res.replica.rms_mm == 0.0
    for c in res.coasts:
        assert c.replica_rms_mm == 0.0
        # Sim B and Eq. 17 (discrete damping factor) agree to rounding: within 1e-11 of v0 (seen: ~1e-14).
        assert c.analytic_vs_sim_b_max_mm_s <= 1e-11 * max(c.v0_mm_s, 1.0)
    main_coast = max(res.coasts, key=lambda c: c.duration_s)
    assert main_coast.axis == name[-1].upper()
    assert res.brake_activations == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIOS)
def test_push_scenario_correlation(scenario_runs, name):
    res = scenario_runs[name]
    main_coast = max(res.coasts, key=lambda c: c.duration_s)
    # The paper's criterion (its Table 2: 0.9988–0.9995). The robot lags the model by ~0.1 s through the servo, so
    # at coast entry it is still catching up; a scenario with a harder shove shows that as a lower r.
    assert main_coast.correlation >= 0.999, (main_coast.correlation, main_coast.speed_rms_mm_s, main_coast.v0_mm_s)
