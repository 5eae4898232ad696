"""Outputs as a user gives them: a bad or dangerous output path is refused before any work starts, with one line
on stderr and exit 2, and every file already there is left as it was (bytes and mode). Rewrites keep a file's
mode; new files get the umask's. Also the checks that must come before anything moves or runs."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np
import pytest
import yaml

from control.cli import main as control_main
from control.config import DEFAULT_ROBOT, write_yaml_atomic
from control.logs import LogWriter, meta_path
from ident.cli import main as ident_main
from trajectories.ur10e import UR10eModel


def _snapshot(root: Path) -> dict[str, tuple[bytes | None, int]]:
    """Every path under ``root`` with its bytes (None for a folder) and mode."""
    out = {}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = (None if p.is_dir() else p.read_bytes(), stat.S_IMODE(p.stat().st_mode))
    return out


def _refused(run, argv: list[str], root: Path, capsys: pytest.CaptureFixture[str], *words: str) -> str:
    """Run ``argv``; assert exit 2, one stderr line naming ``words``, and nothing under ``root`` changed."""
    before = _snapshot(root)
    code = run(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, err
    assert _snapshot(root) == before
    return err


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text("timestamp\n0.0\n")
    b.write_text("timestamp\n0.0\n")
    afile = tmp_path / "afile"
    afile.write_text("not a folder\n")
    folder = tmp_path / "folder"
    folder.mkdir()
    return {"a": a, "b": b, "afile": afile, "folder": folder, "root": tmp_path}


def test_ident_fit_refuses_bad_outputs_before_fitting(files, capsys):
    f, root = files, files["root"]
    logs = [str(f["a"]), str(f["b"])]
    _refused(ident_main, ["fit", *logs, "--out", str(f["b"])], root, capsys, "--out", "b.csv")
    _refused(ident_main, ["fit", *logs, "--out", str(f["folder"])], root, capsys, "--out")
    _refused(ident_main, ["fit", *logs, "--out", str(f["afile"] / "x.yaml")], root, capsys, "is a file")
    _refused(ident_main, ["fit", *logs, "--out", "/sys/x.yaml"], root, capsys, "/sys")
    _refused(ident_main, ["fit", *logs, "--out", str(root / "m.yaml"), "--report", str(f["afile"])], root, capsys,
             "--report", "not a folder")
    yaml_log = root / "c.yaml"
    yaml_log.write_text("timestamp\n0.0\n")  # an input, whatever its name: never replaced by the output
    _refused(ident_main, ["fit", str(yaml_log), "--out", str(yaml_log)], root, capsys, "inputs")


def test_ident_sweep_and_excite_refuse_paths_under_a_file(files, capsys):
    f, root = files, files["root"]
    _refused(ident_main, ["sweep", "--axis", "x", "--out", str(f["afile"] / "x.csv")], root, capsys, "is a file")
    _refused(ident_main, ["excite", "--save-trajectory", str(f["afile"] / "x.yaml")], root, capsys,
             "--save-trajectory")


def test_control_commands_refuse_bad_outputs_before_moving(files, capsys):
    f, root = files, files["root"]
    _refused(control_main, ["run", "--log", str(f["folder"])], root, capsys, "--log", "is a folder")
    _refused(control_main, ["run", "--log", str(f["a"])], root, capsys, "--overwrite")  # a recording is kept
    _refused(control_main, ["validate", str(f["a"]), "--report", str(f["afile"])], root, capsys, "--report")
    _refused(control_main, ["demo", "--out-dir", str(f["afile"])], root, capsys, "--out-dir")


def test_control_demo_checks_every_flag_and_output_before_stage_one(files, capsys):
    f, root = files, files["root"]
    _refused(control_main, ["demo", "--out-dir", str(root / "new"), "--duration", "-1"], root, capsys, "--duration")
    assert not (root / "new").exists()
    earlier = root / "earlier"
    earlier.mkdir()
    (earlier / "run.csv").write_text("timestamp\n0.0\n")
    _refused(control_main, ["demo", "--out-dir", str(earlier)], root, capsys, "run.csv", "--overwrite")


def test_control_run_overwrites_a_log_only_when_asked(files, capsys):
    log = files["a"]
    code = control_main(["run", "--log", str(log), "--overwrite", "--duration", "0.2", "--quiet"])
    assert code == 0, capsys.readouterr().err
    meta = yaml.safe_load(meta_path(log).read_text(encoding="utf-8"))
    assert meta["status"] == "completed" and log.read_text().count("\n") > 2


def test_control_run_refuses_a_start_pose_outside_the_box_before_it_moves(tmp_path, capsys):
    limits = yaml.safe_load(DEFAULT_ROBOT.read_text(encoding="utf-8"))
    home = UR10eModel().fk_pose(np.array(limits["home_q"]))[:3]
    # A box entirely above the start pose's flange: the first command (the start pose) would break it.
    limits["workspace"]["min"] = [float(home[0]) - 0.3, float(home[1]) - 0.3, float(home[2]) + 0.05]
    limits["workspace"]["max"] = [float(home[0]) + 0.3, float(home[1]) + 0.3, float(home[2]) + 0.6]
    path = tmp_path / "limits.yaml"
    path.write_text(yaml.safe_dump(limits))
    log = tmp_path / "run.csv"
    _refused(control_main, ["run", "--limits", str(path), "--log", str(log), "--quiet"], tmp_path, capsys,
             "workspace", "start pose")
    assert not log.exists()


def test_rewrites_keep_the_mode_and_new_files_follow_the_umask(tmp_path):
    config = tmp_path / "mockup.yaml"
    config.write_text("payload: {}\n")
    os.chmod(config, 0o644)
    backup = write_yaml_atomic(config, {"payload": {"mass": 1.0}})
    assert stat.S_IMODE(config.stat().st_mode) == 0o644
    assert backup is not None and stat.S_IMODE(backup.stat().st_mode) == 0o644
    os.chmod(config, 0o640)
    write_yaml_atomic(config, {"payload": {"mass": 2.0}})
    assert stat.S_IMODE(config.stat().st_mode) == 0o640
    old = os.umask(0o027)
    try:
        fresh = write_yaml_atomic(tmp_path / "new.yaml", {"a": 1}, backup=False)
        assert fresh is None and stat.S_IMODE((tmp_path / "new.yaml").stat().st_mode) == 0o640
        with LogWriter(tmp_path / "log.csv", [("timestamp", 1)], {}) as log:
            log.write(0.0)
        for made in (tmp_path / "log.csv", meta_path(tmp_path / "log.csv")):
            assert stat.S_IMODE(made.stat().st_mode) == 0o640, made  # sidecars were 0600
    finally:
        os.umask(old)
