"""Bad input as a user gives it: every case is one line on stderr naming the file, exit 2, no traceback,
nothing written; and the messages say what is actually wrong."""

from __future__ import annotations

import argparse
import builtins
import io
import os
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import pytest

from configs import CONFIG_DIR
from control.cli import main as control_main
from control.cli.common import number, positive_number, whole_number
from control.config import ConfigError, load_mockup, load_scenario
from control.logs import LogError, meta_path, read_log
from control.analysis.report import load as load_run
from control.yaml_io import MAX_DEPTH, YamlFileError, load_yaml, load_yaml_or_json
from ident.cli import main as ident_main
from ident.inertial import _identifiability
from ident.synthetic import paper_protocol, sweep_columns, write_columns_csv
from test_validation import write_synthetic

MOCKUP = CONFIG_DIR / "mockup.yaml"
SHORT = paper_protocol(cycles=2, rotation_s=5.0)
TRUTH = load_scenario().payload


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _cli(capsys: pytest.CaptureFixture[str], main: Callable[..., int], *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    return code, capsys.readouterr().err


def _sweeps(folder: Path, scale: float = 1.0, count: int = 6) -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(count):
        c = sweep_columns(SHORT[i], TRUTH, 500.0, rng=np.random.default_rng(i))
        paths.append(str(write_columns_csv(folder / f"s{i}.csv", {"timestamp": c["timestamp"],
                     "actual_TCP_pose": c["actual_TCP_pose"], "ft_raw_wrench": c["ft_raw_wrench"] * scale})))
    return paths


# ------------------------------------------------------------------------------------------- the YAML reader


def test_duplicate_keys_are_refused_with_both_lines(tmp_path: Path) -> None:
    p = tmp_path / "dup.yaml"
    p.write_text("payload:\n  mass: 1.0\n  mass: 99.0\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"line 3, column 3: .*duplicate key 'mass' \(first at line 2\)"):
        load_mockup(p)
    # Nested deeper (a push of a scenario) the same.
    with pytest.raises(YamlFileError, match="duplicate key 'force'"):
        from control.yaml_io import parse_yaml
        parse_yaml("pushes:\n  - force: [1, 0, 0]\n    force: [2, 0, 0]\n", "s.yaml")


def test_a_syntax_error_is_one_line_with_line_and_column(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "broken.yaml"
    p.write_text("payload:\n  mass: [1, 2\ncontroller: {}\n", encoding="utf-8")
    code, err = _cli(capsys, control_main, "run", "--config", str(p), "--log", str(tmp_path / "run.csv"))
    line = _one_line(err)
    assert code == 2 and str(p) in line and "line 3, column" in line and "not valid YAML" in line
    assert not (tmp_path / "run.csv").exists()


def test_deep_nesting_is_refused_not_a_recursion_error(tmp_path: Path) -> None:
    p = tmp_path / "deep.yaml"
    p.write_text("[" * 5000 + "]" * 5000, encoding="utf-8")
    with pytest.raises(YamlFileError, match=f"nested deeper than {MAX_DEPTH}"):
        load_yaml(p)
    p.write_text("a:\n" + "".join("  " * k + f"k{k}:\n" for k in range(1, 80)), encoding="utf-8")
    with pytest.raises(YamlFileError, match="nested deeper"):
        load_yaml(p)
    ok = tmp_path / "ok.yaml"
    ok.write_text("[" * 10 + "1" + "]" * 10, encoding="utf-8")
    assert load_yaml(ok) == [[[[[[[[[[1]]]]]]]]]]


@pytest.mark.parametrize("flag", ["--config", "--scenario"])
def test_binary_config_or_scenario_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], flag: str) -> None:
    p = tmp_path / "x.yaml"
    p.write_bytes(bytes(np.random.default_rng(3).integers(128, 256, 500, dtype=np.uint8)))
    log = tmp_path / "run.csv"
    code, err = _cli(capsys, control_main, "run", flag, str(p), "--log", str(log))
    line = _one_line(err)
    assert code == 2 and str(p) in line and "not UTF-8" in line
    assert not log.exists()


def test_binary_prior_and_binary_out_config_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = _sweeps(tmp_path / "logs")
    junk = tmp_path / "junk.yaml"
    junk.write_bytes(b"\xff\xfe\x00garbage\xc3")
    out = tmp_path / "out.yaml"
    code, err = _cli(capsys, ident_main, "fit", *logs, "--prior", str(junk), "--out", str(out))
    assert code == 2 and "not UTF-8" in _one_line(err) and str(junk) in err and not out.exists()
    # A corrupt existing --out is not silently replaced by the defaults (its controller section would be lost).
    code, err = _cli(capsys, ident_main, "fit", *logs, "--out", str(junk))
    line = _one_line(err)
    assert code == 2 and str(junk) in line and "cannot be kept" in line
    assert junk.read_bytes() == b"\xff\xfe\x00garbage\xc3" and not Path(f"{junk}.bak").exists()


def test_binary_trajectory_file_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "traj.json"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    code, err = _cli(capsys, ident_main, "excite", "--trajectory", str(p), "--out", str(tmp_path / "e.csv"))
    line = _one_line(err)
    assert code == 2 and str(p) in line and "not UTF-8" in line
    p.write_text("[1, 2]", encoding="utf-8")
    code, err = _cli(capsys, ident_main, "excite", "--trajectory", str(p), "--out", str(tmp_path / "e.csv"))
    assert code == 2 and str(p) in _one_line(err) and "not an excitation trajectory" in err
    # JSON's exponent notation is read as a number (YAML 1.1 would read 1e-05 as a string).
    p.write_text('{"a": 1e-05}', encoding="utf-8")
    assert load_yaml_or_json(p, "trajectory") == {"a": 1e-05}


# ------------------------------------------------------------------------------------------ unreadable files


@pytest.fixture
def deny_read(monkeypatch: pytest.MonkeyPatch) -> Iterator[Callable[[Path], None]]:
    """Make ``open()`` of chosen paths raise PermissionError, as a mode-000 file does for a non-root user (the tests
    run as root, for whom chmod 000 changes nothing)."""
    denied: set[str] = set()
    real_open = io.open

    def guarded(file, *args, **kwargs):  # type: ignore[no-untyped-def]
        if isinstance(file, (str, os.PathLike)) and os.path.abspath(os.fspath(file)) in denied:
            raise PermissionError(13, "Permission denied", os.fspath(file))
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(io, "open", guarded)
    monkeypatch.setattr(builtins, "open", guarded)
    yield lambda p: denied.add(os.path.abspath(p))


def test_unreadable_config_for_control_run(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           deny_read: Callable[[Path], None]) -> None:
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(MOCKUP.read_text(encoding="utf-8"), encoding="utf-8")
    deny_read(cfg)
    log = tmp_path / "run.csv"
    code, err = _cli(capsys, control_main, "run", "--config", str(cfg), "--log", str(log))
    line = _one_line(err)
    assert code == 2 and str(cfg) in line and "permission denied" in line and not log.exists()


def test_unreadable_log_or_sidecar_for_validate(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                deny_read: Callable[[Path], None]) -> None:
    log = write_synthetic(tmp_path / "run.csv")
    deny_read(meta_path(log))
    code, err = _cli(capsys, control_main, "validate", str(log))
    assert code == 2 and str(meta_path(log)) in _one_line(err) and "permission denied" in err
    deny_read(log)
    code, err = _cli(capsys, control_main, "validate", str(log))
    assert code == 2 and f"{log}: cannot be read: permission denied" in _one_line(err)


def test_unreadable_logs_and_out_for_ident_fit(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                               deny_read: Callable[[Path], None]) -> None:
    logs = _sweeps(tmp_path / "logs")
    out = tmp_path / "out.yaml"
    out.write_text(MOCKUP.read_text(encoding="utf-8"), encoding="utf-8")
    before = os.stat(out).st_mtime_ns
    deny_read(Path(out))
    code, err = _cli(capsys, ident_main, "fit", *logs, "--out", str(out))
    assert code == 2 and str(out) in _one_line(err) and "permission denied" in err
    deny_read(Path(logs[2]))
    code, err = _cli(capsys, ident_main, "fit", *logs, "--out", str(tmp_path / "new.yaml"))
    assert code == 2 and f"{logs[2]}: cannot be read: permission denied" in _one_line(err)
    code, err = _cli(capsys, ident_main, "fit", "--coast", logs[2], "--out", str(tmp_path / "new.yaml"))
    assert code == 2 and "permission denied" in _one_line(err)
    assert os.stat(out).st_mtime_ns == before and not (tmp_path / "new.yaml").exists()


# ------------------------------------------------------------------------------------ sidecars of the wrong shape


@pytest.mark.parametrize("sidecar", ["- 1\n", "hello\n", "42\n"])
def test_a_sidecar_that_is_not_a_mapping(tmp_path: Path, capsys: pytest.CaptureFixture[str], sidecar: str) -> None:
    log = write_synthetic(tmp_path / "run.csv")
    meta_path(log).write_text(sidecar, encoding="utf-8")
    code, err = _cli(capsys, control_main, "validate", str(log))
    assert code == 2 and "not a mapping" in _one_line(err) and str(meta_path(log)) in err
    sweep = Path(_sweeps(tmp_path / "sw", count=1)[0])
    meta_path(sweep).write_text(sidecar, encoding="utf-8")
    code, err = _cli(capsys, ident_main, "fit", str(sweep), "--wrench", "ft_raw_wrench",
                     "--out", str(tmp_path / "o.yaml"))
    assert code == 2 and "not a mapping" in _one_line(err)
    code, err = _cli(capsys, ident_main, "fit", "--coast", str(log), "--out", str(tmp_path / "o.yaml"))
    assert code == 2 and "not a mapping" in _one_line(err)
    assert not (tmp_path / "o.yaml").exists()


@pytest.mark.parametrize("pose", ["abc", [[1, 2], [3]], {"x": 1}, [1, 2, 3], [0, 0, 0, 0, 0, float("nan")]])
def test_a_garbage_initial_pose_is_a_note(tmp_path: Path, pose: object) -> None:
    import yaml

    log = write_synthetic(tmp_path / "run.csv")
    meta = yaml.safe_load(meta_path(log).read_text(encoding="utf-8"))
    meta["initial_pose"] = pose
    meta["bias"] = {"wrench": "zero"}
    meta_path(log).write_text(yaml.safe_dump(meta), encoding="utf-8")
    loaded = load_run(log)
    assert loaded.initial_pose is None and loaded.bias is None
    assert any("initial_pose is not a 6-vector" in n for n in loaded.notes)


@pytest.mark.parametrize("config", [{"controller": [1]}, {"payload": "heavy"}])
def test_a_sidecar_config_of_the_wrong_shape_for_the_coast_fit(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                                config: dict) -> None:
    import yaml

    log = write_synthetic(tmp_path / "run.csv")
    meta = yaml.safe_load(meta_path(log).read_text(encoding="utf-8"))
    meta["config"] = config
    meta_path(log).write_text(yaml.safe_dump(meta), encoding="utf-8")
    code, err = _cli(capsys, ident_main, "fit", "--coast", str(log), "--out", str(tmp_path / "o.yaml"))
    assert code == 2 and "must be a mapping" in _one_line(err) and not (tmp_path / "o.yaml").exists()


def test_a_garbage_controller_payload_for_actual_tcp_force(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    c = sweep_columns(SHORT[0], TRUTH, 500.0, rng=np.random.default_rng(0))
    p = write_columns_csv(tmp_path / "s.csv", {"timestamp": c["timestamp"], "actual_TCP_pose": c["actual_TCP_pose"],
                                               "actual_TCP_force": c["ft_raw_wrench"]})
    meta_path(p).write_text("controller_payload: [1, 2]\n", encoding="utf-8")
    code, err = _cli(capsys, ident_main, "fit", str(p), "--wrench", "actual_TCP_force", "--out", str(tmp_path / "o.yaml"))
    assert code == 2 and "controller_payload" in _one_line(err)


# ------------------------------------------------------------------------------------------ absurd numbers


def test_identifiability_of_an_empty_information_matrix() -> None:
    """No information on any parameter (every weight 0): nothing is identified, instead of an IndexError."""
    ok, _ = _identifiability(np.zeros((16, 16)))
    assert not ok.any()
    info = np.eye(16)
    info[:, :] = np.inf  # an overflowed matrix: no finite scale, nothing identified
    ok, _ = _identifiability(info)
    assert not ok.any()


@pytest.mark.parametrize("scale", [1e305, 1e9])
def test_an_absurd_wrench_is_named_as_such(tmp_path: Path, capsys: pytest.CaptureFixture[str], scale: float) -> None:
    logs = _sweeps(tmp_path / "logs", scale=scale)
    out = tmp_path / "o.yaml"
    code, err = _cli(capsys, ident_main, "fit", *logs, "--out", str(out))
    line = _one_line(err)
    assert code == 2 and "beyond 1000 N" in line and "in N and N·m" in line and "excitation" not in line
    assert not out.exists()


def test_a_few_absurd_rows_are_dropped_like_nan_rows(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = _sweeps(tmp_path / "logs")
    lines = Path(logs[0]).read_text().splitlines()
    parts = lines[700].split(",")
    parts[-4] = "1e12"  # a force of 10¹² N in one row
    lines[700] = ",".join(parts)
    Path(logs[0]).write_text("\n".join(lines) + "\n")
    code, err = _cli(capsys, ident_main, "fit", *logs, "--out", str(tmp_path / "o.yaml"), "--json")
    assert code == 0, err
    assert "dropped 1 rows with a wrench beyond 1000 N" in err


def test_nan_rows_spread_through_a_log_are_counted_and_located(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = _sweeps(tmp_path / "logs")
    lines = Path(logs[1]).read_text().splitlines()
    rows = np.random.default_rng(0).choice(np.arange(1, len(lines)), int(0.005 * (len(lines) - 1)), replace=False)
    for r in rows:
        parts = lines[r].split(",")
        parts[-1] = "inf" if r % 2 else "nan"
        lines[r] = ",".join(parts)
    Path(logs[1]).write_text("\n".join(lines) + "\n")
    code, err = _cli(capsys, ident_main, "fit", *logs, "--out", str(tmp_path / "o.yaml"))
    line = _one_line(err)
    assert code == 2 and f"has {len(rows)} unusable rows" in line and f"rows {sorted(rows)[0] + 1}, " in line
    assert "too short" not in line and "record at least a few seconds" not in line


@pytest.mark.parametrize("offset", [1e17, 1e306])
def test_huge_timestamps_are_one_line_without_numpy_warnings(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                             offset: float) -> None:
    c = sweep_columns(SHORT[0], TRUTH, 500.0, rng=np.random.default_rng(0))
    t = c["timestamp"] * (offset if offset > 1e300 else 1.0) + offset
    p = write_columns_csv(tmp_path / "s.csv", {"timestamp": t, "actual_TCP_pose": c["actual_TCP_pose"],
                                               "ft_raw_wrench": c["ft_raw_wrench"]})
    for main, argv in ((ident_main, ["fit", str(p), "--out", str(tmp_path / "o.yaml")]),
                       (control_main, ["validate", str(p)])):
        with _no_warnings():
            code, err = _cli(capsys, main, *argv)
        assert code == 2 and "is not a time in seconds" in _one_line(err) and "Warning" not in err
    with pytest.raises(LogError, match="row 2 is not a time in seconds"):
        read_log(p)


class _no_warnings:
    """Context manager failing the test when any warning is emitted inside it."""

    def __enter__(self) -> None:
        import warnings

        self._cm = warnings.catch_warnings(record=True)
        self._caught = self._cm.__enter__()
        warnings.simplefilter("always")

    def __exit__(self, *exc: object) -> None:
        self._cm.__exit__(*exc)
        assert not self._caught, [str(w.message) for w in self._caught]


# --------------------------------------------------------------------------------------------- number flags


@pytest.mark.parametrize("argv", [
    ["control", "validate", "run.csv", "--min-coast", "nan"],
    ["control", "run", "--duration", "nan"],
    ["control", "run", "--rate", "inf"],
    ["control", "run", "--max-overruns", "2.5"],
    ["control", "demo", "--duration=-inf"],
    ["ident", "fit", "a.csv", "--cutoff", "inf"],
    ["ident", "fit", "a.csv", "--prior-weight", "nan"],
    ["ident", "sweep", "--axis", "x", "--settle", "nan"],
    ["ident", "excite", "--seed", "-1"],
    ["ident", "excite", "--settle", "inf"],
    ["ident", "excite", "--harmonics", "0"],
])
def test_non_finite_or_out_of_range_flags_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                 monkeypatch: pytest.MonkeyPatch, argv: list[str]) -> None:
    main = control_main if argv[0] == "control" else ident_main
    monkeypatch.chdir(tmp_path)
    assert main(argv[1:]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--help" in err, err
    flag, _, value = argv[-1].partition("=") if "=" in argv[-1] else (argv[-2], "", argv[-1])
    assert f"argument {flag}" in err and repr(value) in err
    assert not list(tmp_path.iterdir())


def test_number_types_accept_exponents_and_refuse_non_finite() -> None:
    assert number("--x")("5e1") == 50.0 and positive_number("--x")("2.5E-3") == 0.0025
    assert whole_number("--n")("5e1") == 50 and whole_number("--n")("12") == 12
    for bad in ("nan", "inf", "-inf", "NaN", "1e400"):
        with pytest.raises(argparse.ArgumentTypeError, match="finite"):
            number("--x")(bad)
    with pytest.raises(argparse.ArgumentTypeError, match="whole number"):
        whole_number("--n")("2.5")
    with pytest.raises(argparse.ArgumentTypeError, match="≥ 0"):
        whole_number("--n", lo=0)("-1")
    with pytest.raises(argparse.ArgumentTypeError, match="positive"):
        positive_number("--x")("0")


# ---------------------------------------------------------------------------------- contradictory settings


def test_ema_reset_with_the_improved_mode_is_refused_and_absent_reads_false(tmp_path: Path) -> None:
    import yaml

    from control.config import mockup_to_dict

    data = mockup_to_dict(load_mockup())
    data["controller"]["inertial_compensation"] = True
    assert data["controller"]["ema_reset_unconfirmed"] is True
    p = tmp_path / "improved.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ConfigError, match="controller.ema_reset_unconfirmed: true contradicts inertial_compensation"):
        load_mockup(p)
    del data["controller"]["ema_reset_unconfirmed"]
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    cfg = load_mockup(p)
    assert cfg.controller.inertial_compensation and cfg.controller.ema_reset_unconfirmed is False
    # What the loaded config says round-trips: written back, it loads again.
    p.write_text(yaml.safe_dump(mockup_to_dict(cfg)), encoding="utf-8")
    assert load_mockup(p).controller == cfg.controller
    # The paper mode keeps the reset it documents.
    assert load_mockup().controller.ema_reset_unconfirmed is True


# ------------------------------------------------------------------------------ inputs that mean nothing


MEANINGLESS = [
    # An empty address is no robot: without the check it ran the simulator, with the robot's unlimited duration.
    (["control", "run", "--robot", "", "--log", "r.csv"], "--robot needs the controller's address"),
    (["ident", "sweep", "--robot", "", "--axis", "x", "--out", "s.csv"], "--robot needs the controller's address"),
    (["ident", "sweep", "--static", "--robot", " ", "--out", "st.csv"], "--robot needs the controller's address"),
    (["ident", "excite", "--robot", "", "--out", "e.csv"], "--robot needs the controller's address"),
    (["control", "characterize", "--robot", "", "--out", "robot.yaml"], "--robot needs the controller's address"),
    # A sine the 500 Hz stream cannot carry (Nyquist 250 Hz), and one too short to show an acceleration.
    (["ident", "sweep", "--axis", "x", "--frequency", "500000", "--out", "fq.csv"], "Nyquist rate (250 Hz)"),
    (["ident", "sweep", "--axis", "x", "--frequency", "1e9", "--out", "fq.csv"], "Nyquist rate (250 Hz)"),
    (["ident", "sweep", "--axis", "x", "--rate", "125", "--frequency", "62.5", "--out", "fq.csv"],
     "Nyquist rate (62.5 Hz)"),
    (["ident", "sweep", "--axis", "x", "--duration", "0.01", "--out", "short.csv"], "fewer than 10 control periods"),
    (["ident", "sweep", "--static", "--poses", "1000000", "--out", "st.csv"], "more than the 100"),
]


@pytest.mark.parametrize("argv, says", MEANINGLESS, ids=[" ".join(a[:4]) for a, _ in MEANINGLESS])
def test_inputs_that_mean_nothing_are_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         monkeypatch: pytest.MonkeyPatch, argv: list[str],
                                                         says: str) -> None:
    main = control_main if argv[0] == "control" else ident_main
    monkeypatch.chdir(tmp_path)
    code, err = _cli(capsys, main, *argv[1:])
    assert code == 2 and says in _one_line(err), err
    assert not list(tmp_path.iterdir())


def test_an_empty_robot_address_never_opens_the_simulator() -> None:
    from control.robot.interface import RobotError
    from control.robot.registry import open_robot

    with pytest.raises(RobotError, match="address is empty"):
        open_robot("")


@pytest.mark.parametrize("cutoff", ["250", "1e9"])
def test_a_cutoff_at_or_above_the_logs_nyquist_rate_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                               cutoff: str) -> None:
    logs = _sweeps(tmp_path / "logs", count=1)  # 500 Hz; refused at the first log read
    before = sorted(tmp_path.rglob("*"))
    code, err = _cli(capsys, ident_main, "fit", *logs, "--cutoff", cutoff, "--out", str(tmp_path / "fit.yaml"))
    line = _one_line(err)
    assert code == 2 and "Nyquist rate (250 Hz" in line and logs[0] in line, err
    assert sorted(tmp_path.rglob("*")) == before


def test_a_report_folder_holding_a_report_is_refused_unless_overwrite(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "report"
    folder.mkdir()
    (folder / "report.md").write_text("the first report\n", encoding="utf-8")
    code, err = _cli(capsys, control_main, "validate", str(tmp_path / "run.csv"), "--report", str(folder))
    line = _one_line(err)
    assert code == 2 and "already holds a report (report.md)" in line and "--overwrite" in line
    assert (folder / "report.md").read_text(encoding="utf-8") == "the first report\n"
    # With --overwrite the folder is accepted: what stops this one is the missing log, not the folder.
    code, err = _cli(capsys, control_main, "validate", str(tmp_path / "run.csv"), "--report", str(folder),
                     "--overwrite")
    assert code == 2 and "already holds" not in err and "run.csv" in _one_line(err)
