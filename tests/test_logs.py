"""Logs: what is written reads back bit for bit; crashes and bad files are handled as documented."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from trajectories.numerics.coasts import coast_segments
from control.logs import LogData, LogError, LogWriter, meta_path, read_log


def _write_log(path: Path, rows: int = 20) -> np.ndarray:
    rng = np.random.default_rng(3)
    values = rng.normal(size=(rows, 6)) * 1e-3 + 1.0 / 3.0
    with LogWriter(path, [("timestamp", 1), ("actual_TCP_pose", 6), ("force_counter", 1)], {"command": "test"}) as log:
        for i in range(rows):
            log.write(i * 0.008, values[i], float(i % 9))
    return values


def test_round_trip_is_exact(tmp_path: Path) -> None:
    path = tmp_path / "a.csv"
    values = _write_log(path)
    log = read_log(path)
    np.testing.assert_array_equal(log.vector("actual_TCP_pose"), values)  # bit for bit: repr round-trips floats
    assert log.meta["status"] == "completed" and log.meta["samples"] == 20
    assert log.rate_hz() == pytest.approx(125.0)


def test_crash_mid_write_keeps_every_flushed_row(tmp_path: Path) -> None:
    path = tmp_path / "crash.csv"
    log = LogWriter(path, [("timestamp", 1), ("x", 1)], {})
    for i in range(5):
        log.write(i * 0.002, float(i))
    # Simulate a pulled cable: the process dies without close(); a torn last line is on disk.
    with path.open("a") as handle:
        handle.write("0.01,")
    data = read_log(path)
    assert len(data) == 5 and data.dropped_rows == 1
    assert yaml.safe_load(meta_path(path).read_text())["status"] == "recording"


def test_exception_inside_writer_records_reason(tmp_path: Path) -> None:
    path = tmp_path / "fault.csv"
    with pytest.raises(RuntimeError):
        with LogWriter(path, [("timestamp", 1)], {}) as log:
            log.write(0.0)
            raise RuntimeError("protective stop")
    meta = yaml.safe_load(meta_path(path).read_text())
    assert meta["status"] == "stopped on fault" and "protective stop" in meta["stop_reason"]
    assert len(read_log(path)) == 1


def test_ur_rtde_recording_without_sidecar(tmp_path: Path) -> None:
    path = tmp_path / "rec.csv"
    header = ["timestamp"] + [f"actual_TCP_pose_{i}" for i in range(6)] + [f"actual_TCP_force_{i}" for i in range(6)]
    lines = [",".join(header)] + [",".join(str(v) for v in [0.002 * k] + [0.1] * 12) for k in range(10)]
    path.write_text("\n".join(lines) + "\n")
    log = read_log(path, columns=["actual_TCP_force"])
    assert log.meta is None
    assert log.vector("actual_TCP_force").shape == (10, 6)
    assert not log.has("actual_TCP_pose")


@pytest.mark.parametrize(
    "body, words",
    [
        ("timestamp,a\n0.0,1\n0.0,2\n", "duplicated"),
        ("timestamp,a\n0.1,1\n0.0,2\n", "backwards"),
        ("time,a\n0.0,1\n", "not 'timestamp'"),
        ("timestamp,a\n", "no samples"),
        ("timestamp,a,a\n0,1,2\n", "duplicate column"),
    ],
)
def test_bad_logs(tmp_path: Path, body: str, words: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(LogError, match=words):
        read_log(path)


def test_coast_segments_closed_form() -> None:
    t = np.arange(1000) * 0.008
    counter = np.zeros(1000)
    counter[100:200] = 8  # push
    counter[200:204] = 6  # the counter falls: a coast starts at row 200
    counter[500:520] = 8  # a second push ends the first coast at row 500
    counter[600:610] = 8  # a third contact only 80 rows (0.64 s) after the second: too short to be a coast
    coasts, short = coast_segments(t, counter, 8)
    assert [(c.start, c.stop) for c in coasts] == [(200, 500), (610, 1000)]
    assert coasts[0].duration_s == pytest.approx(300 * 0.008)
    assert [(c.start, c.stop) for c in short] == [(520, 600)]


def test_an_in_memory_log_reads_like_the_file_written_from_the_same_arrays(tmp_path):
    """LogData.from_arrays (benchmarks, tests) gives the same columns, vectors and scalars as writing the arrays with
    LogWriter and reading the file back."""
    rng = np.random.default_rng(3)
    n = 50
    arrays = {"timestamp": np.arange(n) * 0.008, "model_velocity": rng.normal(size=(n, 3)),
              "brake_factor": rng.uniform(size=n)}
    path = tmp_path / "m.csv"
    with LogWriter(path, [("timestamp", 1), ("model_velocity", 3), ("brake_factor", 1)], {}) as log:
        for k in range(n):
            log.write(arrays["timestamp"][k], arrays["model_velocity"][k], arrays["brake_factor"][k])
    on_disk, in_memory = read_log(path), LogData.from_arrays(arrays)
    assert sorted(on_disk.columns) == sorted(in_memory.columns)
    np.testing.assert_array_equal(in_memory.vector("model_velocity"), on_disk.vector("model_velocity"))
    np.testing.assert_array_equal(in_memory.scalar("brake_factor"), on_disk.scalar("brake_factor"))
    np.testing.assert_array_equal(in_memory.time, on_disk.time)
    assert in_memory.has("model_velocity") and not in_memory.has("model_pose")


def test_rows_written_by_name_keep_the_header_order(tmp_path: Path) -> None:
    """Two fields of one size given in the other order still land in their own columns; a missing or unknown field
    is refused (positional rows only checked the total count, so a swap passed silently)."""
    fields = [("timestamp", 1), ("model_velocity", 3), ("model_angular_velocity", 3), ("brake_factor", 1)]
    path = tmp_path / "named.csv"
    with LogWriter(path, fields, {}) as log:
        for k in range(3):
            log.write_named({"brake_factor": 0.5, "model_angular_velocity": [-1.0, -2.0, -3.0 - k],
                             "model_velocity": [1.0, 2.0, 3.0 + k], "timestamp": 0.008 * k})
        with pytest.raises(ValueError, match="missing \\['brake_factor'\\]"):
            log.write_named({"timestamp": 1.0, "model_velocity": [0, 0, 0], "model_angular_velocity": [0, 0, 0]})
        with pytest.raises(ValueError, match="no field 'brake_factor'"):
            log.write_named({"timestamp": 1.0, "model_velocity": [0, 0, 0], "model_angular_velocity": [0, 0, 0],
                             "brake": 1.0})
    data = read_log(path)
    np.testing.assert_array_equal(data.vector("model_velocity", 3)[:, 2], [3.0, 4.0, 5.0])
    np.testing.assert_array_equal(data.vector("model_angular_velocity", 3)[:, 2], [-3.0, -4.0, -5.0])
    assert len(data) == 3 and np.all(data.scalar("brake_factor") == 0.5)
