"""`ident fit` as a user runs it: outputs, ur_rtde recordings, bad input, and the simulator end to end."""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from control.config import load_mockup, load_scenario
from ident.cli import main
from ident.regressor import CHANNELS
from ident.synthetic import paper_protocol, sweep_columns, write_columns_csv, write_sweep_log

JSON_KEYS = {"mass", "com", "inertia", "mass_std", "com_std", "inertia_std", "bias", "consistent",
             "condition_number", "method", "covariance", "covariance_info", "verdicts", "warnings",
             "residual_diagnostics", "validation", "static", "sensor_correction"}
TRUTH = load_scenario().payload
SHORT = paper_protocol(cycles=2, rotation_s=5.0)
RAW = ["timestamp", "actual_TCP_pose", "actual_TCP_speed", "ft_raw_wrench"]


@functools.lru_cache(maxsize=None)
def _columns(i: int, seed: int = 21) -> dict[str, np.ndarray]:
    return sweep_columns(SHORT[i], TRUTH, 500.0, bias_tcp=np.array([1.0, -0.5, 1.5, 0.04, -0.03, 0.02]),
                         rng=np.random.default_rng(seed + i), controller_payload=(5.0, np.array([0.0, 0.0, 0.05])))


def _sweeps(folder: Path, names: list[str] = RAW, meta: dict | None = None, count: int = 6) -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    return [str(write_sweep_log(folder / f"s{i}.csv", _columns(i), meta, names=names)) for i in range(count)]


def _fit(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(["fit", *args])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _within(value: float, truth: float, std: float, k: float = 4.0) -> bool:
    return abs(value - truth) <= k * std


def test_json_config_provenance_and_backup(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = _sweeps(tmp_path / "logs", meta={"produced_by": "test"})
    out = tmp_path / "mockup.yaml"
    code, stdout, stderr = _fit([*logs, "--out", str(out), "--json"], capsys)
    assert code == 0, stderr
    data = json.loads(stdout)
    assert set(data) == JSON_KEYS and data["method"] == "consistent" and data["consistent"] is True
    assert data["warnings"] == [] and [d["channel"] for d in data["residual_diagnostics"]] == list(CHANNELS)
    assert _within(data["mass"], TRUTH.mass, data["mass_std"])
    assert all(_within(c, t, s) for c, t, s in zip(data["com"], TRUTH.com, data["com_std"]))
    assert np.all(np.abs(np.array(data["inertia"]) - TRUTH.inertia) <= 4 * np.array(data["inertia_std"]))
    cfg = load_mockup(out)  # the written file is a valid config
    assert cfg.payload.mass == pytest.approx(data["mass"])
    prov = cfg.extra["provenance"]
    assert prov["method"] == "consistent" and prov["software_version"]
    assert prov["inputs"][0]["sha256"] == hashlib.sha256(Path(logs[0]).read_bytes()).hexdigest()
    ur = cfg.extra["ur_payload"]
    assert ur["urscript"].startswith("set_target_payload(") and len(ur["inertia"]) == 6
    assert ur["inertia"][3] == pytest.approx(cfg.payload.inertia[0, 1])  # [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]
    assert cfg.extra["principal"]["moments"] == pytest.approx(sorted(np.linalg.eigvalsh(cfg.payload.inertia)))
    # A second run keeps the previous file as a backup.
    code, _, _ = _fit([*logs, "--out", str(out), "--method", "wls"], capsys)
    assert code == 0 and (tmp_path / "mockup.yaml.bak").is_file()
    assert load_mockup(out).extra["provenance"]["method"] == "wls"


def test_ur_rtde_recording_without_sidecar_and_without_speed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """actual_TCP_force only, no actual_TCP_speed, no sidecar: payload 0 assumed and said; velocities from the pose.
    The synthetic controller had no payload here, so the fit must recover the truth."""
    folder = tmp_path / "rec"
    folder.mkdir()
    logs = []
    for i in range(6):
        cols = dict(_columns(i))
        cols["actual_TCP_force"] = cols["ft_raw_wrench"]
        logs.append(str(write_columns_csv(folder / f"rec{i}.csv", cols, ["timestamp", "actual_TCP_pose",
                                                                         "actual_TCP_force"])))
    code, stdout, stderr = _fit([*logs, "--out", str(tmp_path / "o.yaml"), "--json", "--method", "wls"], capsys)
    assert code == 0, stderr
    data = json.loads(stdout)
    assert "payload 0" in stderr and "no actual_TCP_speed" in stderr
    assert _within(data["mass"], TRUTH.mass, data["mass_std"])
    assert all(_within(c, t, s) for c, t, s in zip(data["com"], TRUTH.com, data["com_std"]))
    assert np.all(np.abs(np.array(data["inertia"]) - TRUTH.inertia) <= 4 * np.array(data["inertia_std"]) + 1e-4)


def test_controller_payload_gravity_is_added_back(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    meta = {"controller_payload": {"mass": 5.0, "cog": [0.0, 0.0, 0.05]}}
    logs = _sweeps(tmp_path / "logs", names=["timestamp", "actual_TCP_pose", "actual_TCP_speed", "actual_TCP_force"],
                   meta=meta)
    code, stdout, stderr = _fit([*logs, "--out", str(tmp_path / "o.yaml"), "--json"], capsys)
    assert code == 0, stderr
    data = json.loads(stdout)
    assert "added back" in stderr
    assert _within(data["mass"], TRUTH.mass, data["mass_std"])


def test_translation_only_is_reported_not_printed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = _sweeps(tmp_path / "logs", count=3)
    code, stdout, stderr = _fit([*logs, "--out", str(tmp_path / "o.yaml"), "--json"], capsys)
    assert code == 0
    data = json.loads(stdout)
    assert data["inertia"] is None and data["inertia_std"] is None
    assert "inertia: not determined" in stderr
    cfg = load_mockup(tmp_path / "o.yaml")
    assert cfg.extra["identification"]["inertia_identified"] is False
    assert cfg.extra["identification"]["parameters_identified"]["Izz"] is False


def test_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = _sweeps(tmp_path / "logs")
    code, _, stderr = _fit([*logs[:3], logs[3], "--out", str(tmp_path / "o.yaml"), "--report", str(tmp_path / "rep"),
                            "--method", "wls"], capsys)
    assert code == 0, stderr
    for name in ("summary.md", "residuals.png", "parameters.png", "wrench_s0.png"):
        assert (tmp_path / "rep" / name).stat().st_size > 0


# ------------------------------------------------------------------------------------------------ bad input


def _write_csv(path: Path, t: np.ndarray, cols: dict[str, np.ndarray]) -> str:
    return str(write_columns_csv(path, {"timestamp": t, **cols}))


def _bad_case(tmp_path: Path, kind: str) -> tuple[list[str], str]:
    base = _columns(0)
    t, pose, wr = base["timestamp"], base["actual_TCP_pose"], base["ft_raw_wrench"]
    p = tmp_path / f"{kind}.csv"
    if kind == "missing_wrench":
        return [_write_csv(p, t, {"actual_TCP_pose": pose})], "no wrench column"
    if kind == "missing_pose":
        return [_write_csv(p, t, {"ft_raw_wrench": wr})], "no column actual_TCP_pose_0"
    if kind == "wrench_choice":
        return [_write_csv(p, t, {"actual_TCP_pose": pose, "ft_raw_wrench": wr}), "--wrench", "actual_TCP_force"], \
            "no column actual_TCP_force_0"
    if kind == "duplicated":
        t2 = t.copy()
        t2[100] = t2[99]
        return [_write_csv(p, t2, {"actual_TCP_pose": pose, "ft_raw_wrench": wr})], "duplicated"
    if kind == "backwards":
        t2 = t.copy()
        t2[100] = t2[98]
        return [_write_csv(p, t2, {"actual_TCP_pose": pose, "ft_raw_wrench": wr})], "backwards"
    if kind == "many_nan":
        w2 = wr.copy()
        w2[::20] = np.nan
        return [_write_csv(p, t, {"actual_TCP_pose": pose, "ft_raw_wrench": w2})], "NaN"
    if kind == "too_short":
        return [_write_csv(p, t[:20], {"actual_TCP_pose": pose[:20], "ft_raw_wrench": wr[:20]})], "too short"
    if kind == "no_excitation":
        still = np.tile(pose[:1], (len(t), 1))
        return [_write_csv(p, t, {"actual_TCP_pose": still, "ft_raw_wrench": wr})], "no excitation"
    if kind == "mixed_rates":
        t2 = np.concatenate([t[:1000], t[999] + np.arange(1, len(t) - 999) * 0.008])
        return [_write_csv(p, t2, {"actual_TCP_pose": pose, "ft_raw_wrench": wr})], "mixes sample rates"
    if kind == "not_numbers":
        path = _write_csv(p, t, {"actual_TCP_pose": pose, "ft_raw_wrench": wr})
        lines = Path(path).read_text().splitlines()
        lines[50] = lines[50].replace(lines[50].split(",")[3], "abc", 1)
        Path(path).write_text("\n".join(lines) + "\n")
        return [path], "not numbers"
    if kind == "missing_file":
        return [str(tmp_path / "nope.csv")], "file not found"
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["missing_wrench", "missing_pose", "wrench_choice", "duplicated", "backwards",
                                  "many_nan", "too_short", "no_excitation", "mixed_rates", "not_numbers",
                                  "missing_file"])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                          kind: str) -> None:
    args, words = _bad_case(tmp_path, kind)
    out = tmp_path / "out.yaml"
    code, stdout, stderr = _fit([*args, "--out", str(out)], capsys)
    assert code == 2
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and words in lines[0], stderr
    if kind != "missing_file":
        assert args[0] in lines[0] or Path(args[0]).name in lines[0]
    assert not out.exists()


def test_a_few_nan_rows_are_dropped_and_counted(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = _sweeps(tmp_path / "logs")
    text = Path(logs[0]).read_text().splitlines()
    for row in (300, 301, 1200):
        parts = text[row].split(",")
        parts[-1] = "nan"
        text[row] = ",".join(parts)
    Path(logs[0]).write_text("\n".join(text) + "\n")
    code, stdout, stderr = _fit([*logs, "--out", str(tmp_path / "o.yaml"), "--json"], capsys)
    assert code == 0, stderr
    assert "dropped 3 rows with NaN" in stderr
    cfg = load_mockup(tmp_path / "o.yaml")
    assert cfg.extra["provenance"]["inputs"][0]["nan_rows_dropped"] == 3


def test_prior_requires_consistent_and_pulls_toward_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = _sweeps(tmp_path / "logs", count=3)  # no rotations: the prior alone decides the inertia direction
    prior = tmp_path / "prior.yaml"
    cfg = yaml.safe_load(Path(load_mockup().path).read_text())  # type: ignore[arg-type]
    prior.write_text(yaml.safe_dump(cfg))
    code, _, stderr = _fit([*logs, "--method", "wls", "--prior", str(prior), "--out", str(tmp_path / "o.yaml")], capsys)
    assert code == 2 and "consistent" in stderr
    code, stdout, stderr = _fit([*logs, "--prior", str(prior), "--prior-weight", "1", "--out", str(tmp_path / "o.yaml"),
                                 "--json"], capsys)
    assert code == 0, stderr
    assert json.loads(stdout)["consistent"] is True


# ------------------------------------------------------------------------------------------------ simulator


@pytest.fixture(scope="module")
def sim_sweeps(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    """Short sweeps on the simulator (scenario default: the truth has products of inertia, CoM off every axis)."""
    folder = tmp_path_factory.mktemp("sim")
    paths = []
    for axis in "xyz":
        for rot in (False, True):
            path = folder / f"{'r' if rot else 't'}{axis}.csv"
            args = ["sweep", "--axis", axis, "--quiet", "--out", str(path)]
            args += ["--rotation", "--duration", "5"] if rot else ["--cycles", "3"]
            assert main(args) == 0
            paths.append(str(path))
    return paths


@pytest.mark.parametrize("method", ["wls", "consistent", "paper"])
def test_simulator_sweeps_recover_the_scenario_truth(sim_sweeps: list[str], tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str], method: str) -> None:
    capsys.readouterr()
    code, stdout, stderr = _fit([*sim_sweeps, "--method", method, "--out", str(tmp_path / "o.yaml"), "--json"], capsys)
    assert code == 0, stderr
    d = json.loads(stdout)
    assert _within(d["mass"], TRUTH.mass, d["mass_std"])
    assert all(_within(c, t, s) for c, t, s in zip(d["com"], TRUTH.com, d["com_std"]))
    inertia, std = np.array(d["inertia"], dtype=float), np.array(d["inertia_std"], dtype=float)
    if method == "paper":
        # Diagonal only (products are not estimated); the paper's sensor-zeroing assumption costs up to ~0.5 %.
        diag_err = np.abs(np.diag(inertia) - np.diag(TRUTH.inertia))
        assert np.all(diag_err <= 4 * np.diag(std) + 0.005 * np.diag(TRUTH.inertia))
    else:
        assert np.all(np.abs(inertia - TRUTH.inertia) <= 4 * std)
        assert d["consistent"] is True


def test_the_papers_commanded_acceleration_reads_the_servo_lag_as_a_smaller_mass(
        sim_sweeps: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`--motion commanded` takes the sweep's analytic command (Section 2.2: the second derivative of the commanded
    trajectory). The arm follows it tens of ms late, so the force the sensor reads lags the acceleration it is
    regressed on, and a lag τ scales a sinusoid's fitted mass by cos(2πfτ) < 1. On the same data (same noise) the
    paper method's mass from the command is smaller than from the measured motion by a factor the servo's lag
    bounds (20–60 ms at 0.5 Hz: 0.2–1.8 %)."""
    masses = {}
    for motion in ("commanded", "actual"):
        capsys.readouterr()
        code, stdout, stderr = _fit([*sim_sweeps, "--method", "paper", "--motion", motion, "--json",
                                     "--out", str(tmp_path / f"{motion}.yaml")], capsys)
        assert code == 0, stderr
        masses[motion] = json.loads(stdout)["mass"]
        assert ("analytic command" in stderr) == (motion == "commanded")
    ratio = masses["commanded"] / masses["actual"]
    assert np.cos(2 * np.pi * 0.5 * 0.060) < ratio < np.cos(2 * np.pi * 0.5 * 0.020)


def test_parallel_log_parsing_matches_serial(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """control.logs parses big files in worker processes; the result must be the same, errors still one LogError."""
    import control.logs as logs

    path = Path(_sweeps(tmp_path / "logs", count=1)[0])
    serial = logs.read_log(path, columns=["actual_TCP_pose", "ft_raw_wrench"])
    monkeypatch.setattr(logs, "_PARALLEL_MIN_BYTES", 0)
    parallel = logs.read_log(path, columns=["actual_TCP_pose", "ft_raw_wrench"])
    assert set(parallel.columns) == set(serial.columns)
    for name, col in serial.columns.items():
        np.testing.assert_array_equal(parallel.columns[name], col)
    lines = path.read_text().splitlines()
    lines[-10] = lines[-10].replace(",", ",x", 1)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(logs.LogError, match="not numbers"):
        logs.read_log(path)


def test_damping_from_a_simulated_control_run_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`control run` on the push scenario: its log is recognised as a controller log, coasts give the decay."""
    from control.cli import main as control_main

    log = tmp_path / "run.csv"
    root = Path(__file__).resolve().parents[1]
    assert control_main(["run", "--scenario", str(root / "configs/scenarios/push_x.yaml"), "--duration", "12",
                         "--log", str(log), "--quiet"]) == 0
    capsys.readouterr()
    code, stdout, stderr = _fit([str(log), "--config", str(root / "configs/mockup.yaml"), "--out", str(tmp_path / "o.yaml"),
                                 "--json"], capsys)
    assert code == 0, stderr
    d = json.loads(stdout)["damping"]
    assert d["translational_fit"]["correlation"] > 0.99
    # The simulated robot follows the model closely: the fitted values stay near the configured Table 1 ones.
    assert d["translational_damping"] == pytest.approx(3.0, rel=0.1)
    assert d["translational_decay"] == pytest.approx(0.9998, abs=1e-4)
    assert d["rotational_decay"] == pytest.approx(0.970, abs=0.01)


def test_reading_a_column_subset_is_exact(tmp_path: Path) -> None:
    """control.logs cuts the requested fields out of the text before parsing; values must be bit-identical."""
    from control.logs import LogError, read_log

    rng = np.random.default_rng(7)
    data = rng.normal(size=(500, 12)) * rng.choice([1e-9, 1.0, 1e6], size=(500, 12))
    data[:, 0] = np.arange(500) * 0.002
    data[10, 3], data[11, 11], data[12, 5] = np.nan, np.inf, -0.0
    names = ["timestamp"] + [f"a_{i}" for i in range(6)] + [f"b_{i}" for i in range(5)]
    path = tmp_path / "wide.csv"
    path.write_text(",".join(names) + "\n" + "\n".join(",".join(repr(float(v)) for v in row) for row in data) + "\n")
    full = read_log(path)
    for cols in (["a"], ["b_4"], ["a_1", "b"], ["a_5", "b_0"]):
        sub = read_log(path, columns=cols)
        for name, col in sub.columns.items():
            np.testing.assert_array_equal(col, full.columns[name])
            np.testing.assert_array_equal(col, data[:, names.index(name)])
    lines = path.read_text().splitlines()
    lines[200] += ",5"  # one line with an extra field: still one clear error
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogError, match="row 201 has 13 fields"):
        read_log(path, columns=["a"])


def test_a_result_that_fails_validation_is_never_written(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A 15 kg payload fits fine but exceeds the config's 12.5 kg limit: exit 2, the existing config untouched."""
    from control.payload import InertialParams as Body

    heavy = Body(15.0, [0.05, 0.0, 0.02], np.diag([0.3, 0.3, 0.3]))
    rng = np.random.default_rng(0)
    logs = [str(write_columns_csv(tmp_path / f"h{i}.csv", sweep_columns(SHORT[i], heavy, 500.0, rng=rng), RAW))
            for i in range(3)]
    out = tmp_path / "mockup.yaml"
    out.write_text(Path(load_mockup().path).read_text())  # type: ignore[arg-type]
    before = out.read_bytes()
    code, _, stderr = _fit([*logs, "--out", str(out)], capsys)
    assert code == 2 and "would not be valid" in stderr and "12.5" in stderr
    assert out.read_bytes() == before and not (tmp_path / "mockup.yaml.bak").exists()
    assert not list(tmp_path.glob(".mockup.yaml*"))  # no temporary file left behind


def test_commanded_motion_variant(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--motion commanded differentiates target_TCP_pose (here equal to the actual pose): the same body."""
    logs = _sweeps(tmp_path / "logs", names=RAW + ["target_TCP_pose"])
    code, stdout, stderr = _fit([*logs, "--motion", "commanded", "--method", "wls", "--out", str(tmp_path / "o.yaml"),
                                 "--json"], capsys)
    assert code == 0, stderr
    d = json.loads(stdout)
    assert _within(d["mass"], TRUTH.mass, d["mass_std"])
    assert np.all(np.abs(np.array(d["inertia"]) - TRUTH.inertia) <= 4 * np.array(d["inertia_std"]))
    code, _, stderr = _fit([*_sweeps(tmp_path / "raw"), "--motion", "commanded", "--out", str(tmp_path / "o.yaml")],
                           capsys)
    assert code == 2 and "target_TCP_pose_0" in stderr


def test_rows_without_timestamp_are_dropped_and_counted(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = _sweeps(tmp_path / "logs")
    text = Path(logs[1]).read_text().splitlines()
    parts = text[777].split(",")
    parts[0] = "nan"
    text[777] = ",".join(parts)
    Path(logs[1]).write_text("\n".join(text) + "\n")
    code, _, stderr = _fit([*logs, "--out", str(tmp_path / "o.yaml"), "--json"], capsys)
    assert code == 0, stderr
    assert "dropped 1 rows without a timestamp" in stderr


def test_per_log_bias_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`--bias per-log`: --json's bias is one 6-vector per log (here all the same true bias, so each within 4σ of
    it), the config records each log's bias in its provenance; with the paper method it is refused (exit 2)."""
    logs = _sweeps(tmp_path / "logs")
    out = tmp_path / "out.yaml"
    code, stdout, _ = _fit([*logs, "--method", "wls", "--bias", "per-log", "--json", "--out", str(out)], capsys)
    assert code == 0
    res = json.loads(stdout)
    assert set(res) == JSON_KEYS and len(res["bias"]) == len(logs)
    cfg = yaml.safe_load(out.read_text())
    inputs = cfg["provenance"]["inputs"]
    true_bias = [1.0, -0.5, 1.5, 0.04, -0.03, 0.02]
    for b, entry in zip(res["bias"], inputs):
        assert entry["bias"] == b
        assert all(abs(x - t) <= 4 * s for x, t, s in zip(b, true_bias, entry["bias_std"])), (b, entry["bias_std"])
    assert "--bias per-log" in cfg["provenance"]["command"]
    assert _within(res["mass"], TRUTH.mass, res["mass_std"])
    code, _, stderr = _fit([*logs, "--method", "paper", "--bias", "per-log", "--out", str(tmp_path / "p.yaml")],
                           capsys)
    assert code == 2 and len(stderr.strip().splitlines()) == 1 and "per-log" in stderr
    assert not (tmp_path / "p.yaml").exists()


def test_missed_cycles_are_filled_for_the_filter_and_not_fitted(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A recording whose client missed 8 % of the cycles (every 12th row and runs of three gone): the fit fills them
    back for the filter, fits only the logged rows, and gets the full log's payload within its σ and its residual;
    filtered across the gaps as if they were not there, the same rows gave a residual 18 % above the noise (at 0.5 Hz;
    the 15 Hz characterization sweeps got newtons, tests/test_characterize.py)."""
    import ident.fit as fit_module
    from ident.fit import FitOptions, run_fit

    full = _sweeps(tmp_path / "full")
    gapped = []
    for i, path in enumerate(full):
        cols = _columns(i)
        keep = np.ones(len(cols["timestamp"]), dtype=bool)
        keep[5::12] = False
        keep[200::400] = keep[201::400] = keep[202::400] = False
        keep[0] = keep[-1] = True
        out = tmp_path / "gapped" / f"s{i}.csv"
        gapped.append(str(write_columns_csv(out, {k: v[keep] for k, v in cols.items()}, RAW)))
    a = run_fit(FitOptions(logs=[Path(p) for p in full], method="wls"))
    b = run_fit(FitOptions(logs=[Path(p) for p in gapped], method="wls"))
    assert any("missed cycles" in n for n in b.logs[0].notes)
    assert abs(b.params.mass - a.params.mass) < 2.0 * a.uncertainty.mass_std
    assert np.all(np.abs(b.params.com - a.params.com) < 3.0 * a.uncertainty.com_std)
    assert np.all(b.wls.noise_std < 1.1 * a.wls.noise_std)
    # The same rows filtered as if the gaps were not there (the fill switched off): the filter's bends show.
    original = fit_module.fill_missed_cycles
    try:
        fit_module.fill_missed_cycles = lambda t, pose, *cols: (np.asarray(t), np.asarray(pose), list(cols), 0)
        c = run_fit(FitOptions(logs=[Path(p) for p in gapped], method="wls"))
    finally:
        fit_module.fill_missed_cycles = original
    assert c.wls.noise_std[0] > 1.1 * a.wls.noise_std[0]
