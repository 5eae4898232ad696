# Over 500 lines on purpose: the writer and the reader of one file format; most of it is the reader's block parsers
# (fast, parallel, and the exact slow path that names a bad row), which only make sense together.
"""The project's logs: CSV in ur_rtde ``startFileRecording`` column names plus a ``NAME.meta.yaml`` sidecar.

One writer (:class:`LogWriter`, incremental and flushed, so a crash keeps every sample taken) and one reader
(:func:`read_log`), which also accepts a file recorded by ur_rtde alone (no sidecar).
Floats are written with ``repr`` so that a replay reads back exactly the values that were used.
"""

from __future__ import annotations

import csv
import datetime as _dt
import io
import math
import multiprocessing as mp
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

from control import __version__
from control.yaml_io import YamlFileError, load_yaml

UR_VECTOR_COLUMNS: dict[str, int] = {
    "actual_TCP_pose": 6,
    "actual_TCP_speed": 6,
    "actual_TCP_force": 6,
    "ft_raw_wrench": 6,
    "target_TCP_pose": 6,
    "actual_q": 6,
    "actual_qd": 6,
}
"""ur_rtde vectors the project logs, with their sizes; columns are ``name_0 … name_{n-1}``."""

GROUND_TRUTH_COLUMNS: dict[str, int] = {"true_external_wrench": 6}
"""Simulator-only ground truth: the external wrench on the mock-up (world axes, about the TCP)."""


class LogError(ValueError):
    """A log cannot be used. The message names the file, the problem and the fix."""

    def __init__(self, path: str | Path, problem: str, fix: str = "") -> None:
        self.path, self.problem = str(path), problem
        super().__init__(f"{path}: {problem}" + (f" ({fix})" if fix else ""))


def column_names(name: str, size: int) -> list[str]:
    """CSV column names of a logged quantity: ``[name]`` for a scalar, ``name_0 … name_{size-1}`` for a vector."""
    return [name] if size == 1 else [f"{name}_{i}" for i in range(size)]


def meta_path(log_path: str | Path) -> Path:
    """Sidecar of ``NAME.csv``: ``NAME.meta.yaml`` beside it."""
    p = Path(log_path)
    return p.with_name(p.stem + ".meta.yaml") if p.suffix == ".csv" else p.with_name(p.name + ".meta.yaml")


def utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def utc_stamp() -> str:
    """UTC time for file names, e.g. ``20261213T231400Z``."""
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")


def to_plain(value: Any, finite: bool = False) -> Any:
    """numpy → plain Python (dict, list, float, int, bool, str) for YAML and JSON; paths become strings.
    ``finite``: NaN and ±inf become ``None`` (JSON has neither; a record says "not determined" as null)."""
    if isinstance(value, dict):
        return {str(k): to_plain(v, finite) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(v, finite) for v in value]
    if isinstance(value, np.ndarray):
        return to_plain(value.tolist(), finite)
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, Path):
        return str(value)
    if finite and isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def finite_plain(value: Any) -> Any:
    """:func:`to_plain` with NaN and ±inf as ``None``: the form of every JSON output and every fit record."""
    return to_plain(value, finite=True)


def write_meta(path: str | Path, meta: dict[str, Any]) -> None:
    """Write a sidecar (replacing it atomically)."""
    from control.config import write_yaml_atomic  # local: config imports nothing from here

    write_yaml_atomic(path, to_plain(meta), backup=False)


class LogWriter:
    """Writes a log row by row, flushing each row, with its sidecar written at open and updated at close.

    ``fields`` is the ordered list of ``(name, size)``; the first must be ``("timestamp", 1)``.
    Use as a context manager; :meth:`close` records the stop reason in the sidecar.
    """

    def __init__(self, path: str | Path, fields: Sequence[tuple[str, int]], meta: dict[str, Any],
                 flush_every: int = 1) -> None:
        if not fields or fields[0] != ("timestamp", 1):
            raise ValueError("the first log field must be ('timestamp', 1)")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fields = list(fields)
        self.sizes = [size for _, size in self.fields]
        self.header = [c for name, size in self.fields for c in column_names(name, size)]
        self.meta = dict(meta)
        self.meta.setdefault("software_version", __version__)
        self.meta.setdefault("start_time", utc_now())
        self.meta["status"] = "recording"
        self.meta_file = meta_path(self.path)
        self.rows = 0
        self.flush_every = max(1, flush_every)
        self._handle: io.TextIOWrapper | None = self.path.open("w", encoding="utf-8", newline="")
        try:
            self._handle.write(",".join(self.header) + "\n")
            self._handle.flush()
            write_meta(self.meta_file, self.meta)
        except BaseException:
            # Interrupted or failed before the first row: no recording exists, so leave no half of one behind.
            self._handle.close()
            self._handle = None
            for leftover in (self.path, self.meta_file):
                leftover.unlink(missing_ok=True)
            raise

    def write(self, *values: Any) -> None:
        """Append one row: one value per field, in field order (floats for scalars, sequences for vectors)."""
        if self._handle is None:
            raise ValueError(f"{self.path}: log already closed")
        parts: list[str] = []
        for value, size in zip(values, self.sizes):
            if size == 1:
                parts.append(repr(float(value)))
            else:
                parts.extend(repr(float(x)) for x in value)
        if len(parts) != len(self.header):
            raise ValueError(f"{self.path}: row has {len(parts)} values for {len(self.header)} columns")
        self._handle.write(",".join(parts) + "\n")
        self.rows += 1
        if self.rows % self.flush_every == 0:
            self._handle.flush()

    def write_named(self, values: Mapping[str, Any]) -> None:
        """Append one row given by field name: the column order comes from ``fields``, so two fields of one size can
        never trade places between the header and the row. Every field must be given, and nothing else."""
        if len(values) != len(self.fields):
            names = [name for name, _ in self.fields]
            missing, extra = sorted(set(names) - set(values)), sorted(set(values) - set(names))
            raise ValueError(f"{self.path}: row fields do not match the header (missing {missing}, unknown {extra})")
        try:
            row = [values[name] for name, _ in self.fields]
        except KeyError as exc:
            raise ValueError(f"{self.path}: row has no field {exc.args[0]!r} (and one the header does not know)") from None
        self.write(*row)

    def close(self, reason: str = "completed", ok: bool = True, interrupted: bool = False, **extra_meta: Any) -> None:
        """Flush and close the CSV; record why the recording ended in the sidecar (``status``: completed,
        interrupted by the user, or stopped on fault). Safe to call twice."""
        if self._handle is None:
            return
        self._handle.flush()
        self._handle.close()
        self._handle = None
        self.meta.update(extra_meta)
        status = "completed" if ok else "interrupted" if interrupted else "stopped on fault"
        self.meta.update(status=status, stop_reason=reason,
                         end_time=utc_now(), samples=self.rows)
        write_meta(self.meta_file, self.meta)

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is not None:
            self.close(reason=f"{exc_type.__name__}: {exc}", ok=False)
        else:
            self.close()


class LogLike(Protocol):
    """What the analysis reads from a log: :class:`LogData` satisfies it, so do in-memory logs of tests and
    benchmarks. Columns by name (``docs/reference/conventions.md``, log format); ``size`` checks a vector's width."""

    @property
    def time(self) -> NDArray[np.float64]: ...

    def has(self, name: str) -> bool: ...

    def vector(self, name: str, size: int | None = None) -> NDArray[np.float64]: ...

    def scalar(self, name: str) -> NDArray[np.float64]: ...


def optional_vector(log: LogLike, name: str, size: int) -> NDArray[np.float64] | None:
    """``(N, size)`` array of a logged vector, or ``None`` when the log lacks it or some of its components."""
    if not log.has(name):
        return None
    try:
        return np.asarray(log.vector(name, size), dtype=float).reshape(len(log.time), size)
    except ValueError:  # LogError is a ValueError: some components missing
        return None


@dataclass
class LogData:
    """A log read back: columns by CSV name, the sidecar (or ``None``) and what was dropped on reading."""

    path: Path
    columns: dict[str, NDArray[np.float64]]
    meta: dict[str, Any] | None
    dropped_rows: int = 0
    notes: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.columns["timestamp"])

    @classmethod
    def from_arrays(cls, arrays: dict[str, Any], meta: dict[str, Any] | None = None,
                    label: str = "<in memory>") -> "LogData":
        """A log held in memory (benchmarks, tests): ``(N,)`` arrays keep their name, ``(N, k)`` arrays become the
        columns ``name_0 … name_{k-1}``, as a log file read back would have them."""
        columns: dict[str, NDArray[np.float64]] = {}
        for name, value in arrays.items():
            a = np.asarray(value, dtype=float)
            if a.ndim == 1:
                columns[name] = a
            else:
                for col, j in zip(column_names(name, a.shape[1]), range(a.shape[1])):
                    columns[col] = np.ascontiguousarray(a[:, j])
        return cls(Path(label), columns, meta)

    @property
    def time(self) -> NDArray[np.float64]:
        """``timestamp`` (s)."""
        return self.columns["timestamp"]

    def has(self, name: str) -> bool:
        """True for a scalar column ``name`` or a vector with column ``name_0``."""
        return name in self.columns or f"{name}_0" in self.columns

    def vector(self, name: str, size: int | None = None) -> NDArray[np.float64]:
        """Stack ``name_0 … name_{k-1}`` into an ``(N, k)`` array (``size`` defaults to all present)."""
        if name in self.columns and size in (None, 1):
            return self.columns[name]
        if size is None:
            size = 0
            while f"{name}_{size}" in self.columns:
                size += 1
        missing = [c for c in column_names(name, size) if c not in self.columns]
        if size == 0 or missing:
            raise LogError(self.path, f"has no column {missing[0] if missing else name + '_0'}",
                           "the log must carry this quantity; see README 'Log columns'")
        return np.column_stack([self.columns[c] for c in column_names(name, size)])

    def scalar(self, name: str) -> NDArray[np.float64]:
        if name not in self.columns:
            raise LogError(self.path, f"has no column {name}", "see README 'Log columns'")
        return self.columns[name]

    def rate_hz(self) -> float:
        """Median sample rate (Hz) from the timestamps."""
        t = self.time
        if len(t) < 2:
            raise LogError(self.path, f"has {len(t)} sample(s); at least 2 are needed")
        return float(1.0 / np.median(np.diff(t)))


def _parse_header(path: Path, line: str) -> list[str]:
    header = [h.strip() for h in next(csv.reader([line]))]
    if not header or header[0] != "timestamp":
        raise LogError(path, f"first column is {header[0] if header else 'missing'!r}, not 'timestamp'",
                       "a log is a CSV with ur_rtde column names, 'timestamp' first")
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise LogError(path, f"duplicate column names {dup}")
    return header


def _open_log(path: Path) -> Any:
    """``path`` opened for binary reading; a missing, unreadable or non-regular file is a :class:`LogError`."""
    if not path.exists():
        raise LogError(path, "file not found", "check the path")
    if not path.is_file():
        raise LogError(path, "is not a file", "give a CSV log")
    try:
        return path.open("rb")
    except PermissionError:
        raise LogError(path, "cannot be read: permission denied", "check the file's permissions") from None
    except OSError as exc:
        raise LogError(path, f"cannot be read: {exc.strerror or exc}") from None


def read_header(path: str | Path) -> list[str]:
    """Column names of a log (its first line), without reading the samples."""
    p = Path(path)
    with _open_log(p) as handle:
        first = handle.readline()
    if not first.strip():
        raise LogError(p, "is empty")
    return _parse_header(p, first.decode("utf-8", errors="replace").rstrip("\r\n"))


_BLOCK_BYTES = 1 << 21  # 2 MiB of text per parse: temporaries stay small (and in reused memory), so faster too


def _parse_block_slow(path: Path, body: bytes, ncol: int, wanted: list[int], first_row: int) -> NDArray[np.float64]:
    """Line-by-line parse of a block the fast path refused: says which row is bad."""
    rows = []
    for k, raw in enumerate(body.decode("utf-8", errors="replace").splitlines()):
        if not raw.strip():
            continue
        parts = raw.split(",")
        row_no = first_row + k + 2  # 1-based, after the header
        if len(parts) != ncol:
            raise LogError(path, f"has a row that is not numbers: row {row_no} has {len(parts)} fields, "
                           f"the header {ncol}")
        try:
            rows.append([float(parts[i]) for i in wanted])
        except ValueError:
            raise LogError(path, f"has a row that is not numbers: row {row_no}: {raw[:80]!r}") from None
    return np.array(rows, dtype=float).reshape(len(rows), len(wanted))


def _pick_fields(body: bytes, nlines: int, ncol: int, wanted: list[int]) -> NDArray[np.float64] | None:
    """Parse only the ``wanted`` fields of regular lines: cut them out of the text first (numpy on the bytes),
    so a wide log costs the parser only the bytes of the columns asked for. ``None`` when the block is not regular
    (then the caller parses it whole, or line by line for a clear error).

    Each line has exactly ``ncol − 1`` commas, so the commas of line ``i`` are ``commas[i·(ncol−1) …]``. A run of
    wanted fields ``[a, b]`` spans from just after comma ``a−1`` (or the line start) to just after comma ``b`` (or
    the newline); the kept bytes then read ``v,v,…,v,`` (newlines turned into commas), one flat list of numbers.
    """
    buf = np.frombuffer(body, dtype=np.uint8)
    commas = np.flatnonzero(buf == 44)
    newlines = np.flatnonzero(buf == 10)
    per = ncol - 1
    if len(newlines) != nlines or len(commas) != nlines * per:
        return None
    cm = commas.reshape(nlines, per) if per else np.zeros((nlines, 0), dtype=np.int64)
    # Every line's commas lie between its own line start and its newline.
    if per and (np.any(cm[:, -1] > newlines) or np.any(cm[1:, 0] < newlines[:-1])):
        return None
    line_start = np.concatenate([[0], newlines[:-1] + 1])
    runs: list[tuple[int, int]] = []
    for i in wanted:
        if runs and runs[-1][1] == i - 1:
            runs[-1] = (runs[-1][0], i)
        else:
            runs.append((i, i))
    starts, ends = [], []
    for a, b in runs:
        starts.append(line_start if a == 0 else cm[:, a - 1] + 1)
        ends.append(newlines + 1 if b == ncol - 1 else cm[:, b] + 1)
    # Byte indices of every kept interval, line-major and in field order: repeat each start, add a running count.
    st = np.column_stack(starts).ravel()
    ln = np.column_stack(ends).ravel() - st
    offsets = np.cumsum(ln) - ln
    index = np.repeat(st - offsets, ln) + np.arange(int(ln.sum()))
    text = buf[index].tobytes().replace(b"\n", b",")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            values = np.fromstring(text[:-1], dtype=float, sep=",")  # type: ignore[call-overload]
    except (ValueError, DeprecationWarning):
        return None
    if values.size != nlines * len(wanted):
        return None
    return values.reshape(nlines, len(wanted))


def _parse_block(path: Path, body: bytes, ncol: int, wanted: list[int], first_row: int) -> NDArray[np.float64]:
    """Parse whole lines of numbers (``body`` ends with a newline) and keep the ``wanted`` columns.

    Fast path: one ``np.fromstring`` over the block with newlines turned into separators (C speed); anything
    irregular (blank lines, a field that is not a number, a wrong field count) goes to the line-by-line parser.
    """
    if b"\r" in body:
        body = body.replace(b"\r", b"")
    nlines = body.count(b"\n")
    if nlines == 0:
        return np.zeros((0, len(wanted)))
    if not body.startswith(b"\n") and b"\n\n" not in body:
        if len(wanted) < ncol:
            picked = _pick_fields(body, nlines, ncol, wanted)
            if picked is not None:
                return picked
        flat = body[:-1].replace(b"\n", b",")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                values = np.fromstring(flat, dtype=float, sep=",")  # type: ignore[call-overload]
        except (ValueError, DeprecationWarning):
            values = None
        if values is not None and values.size == nlines * ncol:
            table = values.reshape(nlines, ncol)
            if len(wanted) == ncol:
                return table
            return np.ascontiguousarray(table[:, wanted])
    return _parse_block_slow(path, body, ncol, wanted, first_row)


def _body_end(handle: Any, size: int, start: int, ncol: int) -> tuple[int, bool]:
    """Byte offset where the usable samples end, and whether a torn last line (crash mid-write) is dropped."""
    tail_len = min(size - start, 1 << 20)
    handle.seek(size - tail_len)
    tail = handle.read(tail_len)
    stripped = tail.rstrip(b"\r\n \t")
    if not stripped or size - start == 0:
        return start, False
    end = size - tail_len + len(stripped)  # end of the last non-blank line
    last_start = stripped.rfind(b"\n") + 1
    last = stripped[last_start:]
    terminated = len(stripped) < len(tail.rstrip(b" \t")) or tail.endswith(b"\n")
    torn = (not terminated) or last.count(b",") != ncol - 1
    if torn:
        return size - tail_len + last_start, True
    return end + 1 if end < size else end, False


_PARALLEL_MIN_BYTES = 1 << 26  # below 64 MiB one process is faster than starting workers


def _parse_range(path: str, start: int, end: int, ncol: int, wanted: list[int]) -> list[NDArray[np.float64]]:
    """Parse the whole lines in bytes ``[start, end)`` of a log, block by block."""
    p = Path(path)
    blocks: list[NDArray[np.float64]] = []
    with p.open("rb") as handle:
        handle.seek(start)
        pos, carry, rows = start, b"", 0
        while pos < end:
            chunk = handle.read(min(_BLOCK_BYTES, end - pos))
            if not chunk:
                break
            pos += len(chunk)
            chunk = carry + chunk
            cut = chunk.rfind(b"\n") + 1 if pos < end else len(chunk)
            body, carry = chunk[:cut], chunk[cut:]
            if body and not body.endswith(b"\n"):
                body += b"\n"
            blocks.append(_parse_block(p, body, ncol, wanted, rows))
            rows += body.count(b"\n")
    return blocks


def _split_ranges(path: Path, start: int, end: int) -> list[tuple[int, int]]:
    """Byte ranges on line boundaries, one per CPU, for files large enough to be worth parallel parsing."""
    workers = min(os.cpu_count() or 1, 4)
    if end - start < _PARALLEL_MIN_BYTES or workers < 2 or "fork" not in mp.get_all_start_methods():
        return [(start, end)]
    cuts = [start]
    with path.open("rb") as handle:
        for k in range(1, workers):
            handle.seek(start + (end - start) * k // workers)
            handle.readline()  # to the next line start
            cuts.append(min(handle.tell(), end))
    cuts.append(end)
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def _parse_range_safe(path: str, start: int, end: int, ncol: int,
                      wanted: list[int]) -> tuple[list[NDArray[np.float64]] | None, str | None]:
    """Worker side: a LogError comes back as its problem text (exceptions with custom signatures do not pickle)."""
    try:
        return _parse_range(path, start, end, ncol, wanted), None
    except LogError as exc:
        return None, exc.problem


def _parse_parallel(path: Path, ranges: list[tuple[int, int]], ncol: int, wanted: list[int]) -> list[NDArray[np.float64]]:
    """:func:`_parse_range` over ``ranges`` in forked worker processes (parsing text is CPU-bound)."""
    ctx = mp.get_context("fork")
    with ctx.Pool(len(ranges)) as pool:
        parts = pool.starmap(_parse_range_safe, [(str(path), a, b, ncol, wanted) for a, b in ranges])
    for k, (_, problem) in enumerate(parts):
        if problem is not None:
            raise LogError(path, problem.replace("row ", f"row (in part {k + 1} of {len(parts)}) ", 1)
                           if k else problem)
    return [blk for part, _ in parts for blk in part]  # type: ignore[union-attr]


MAX_TIMESTAMP_S = 1e10
"""Largest plausible timestamp (s, about 300 years): ur_rtde logs the controller's time since start, and even a
Unix time is below it. Beyond it the numbers are not seconds, and differences of them overflow or lose the step."""


def check_timestamps(path: Path, t: NDArray[np.float64]) -> None:
    """Finite timestamps ``t`` (s) must be plausible seconds and strictly increasing; else a :class:`LogError`."""
    big = np.flatnonzero(np.abs(t) > MAX_TIMESTAMP_S)
    if big.size:
        i = int(big[0])
        raise LogError(path, f"timestamp {t[i]:.4g} s at row {i + 2} is not a time in seconds (|t| > "
                       f"{MAX_TIMESTAMP_S:g} s)", "the timestamp column must be the recording's clock in seconds")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        kind = "duplicated" if steps[bad[0]] == 0.0 else "going backwards"
        raise LogError(path, f"timestamps {kind} at row {i + 1} (t = {t[i]:.6f} s after {t[i - 1]:.6f} s)",
                       "record one stream per file with a monotonic clock")


def read_log(path: str | Path, columns: Iterable[str] | None = None, check_time: bool = True) -> LogData:
    """Read a log (and its sidecar when present).

    Args:
        path: the CSV file.
        columns: only these CSV columns (plus ``timestamp``); vectors may be named by their base name.
        check_time: refuse non-monotonic or duplicated timestamps.

    A truncated last line (a crash mid-write) is dropped and counted in ``dropped_rows``; rows with NaN are kept
    (the caller decides), others that do not parse raise :class:`LogError`. The samples are parsed in blocks of
    2 MiB (only the requested fields are cut out and parsed), so memory stays near the size of the returned arrays.
    """
    p = Path(path)
    with _open_log(p) as handle:
        size = os.fstat(handle.fileno()).st_size
        first = handle.readline()
        if not first.strip():
            raise LogError(p, "is empty")
        header = _parse_header(p, first.decode("utf-8", errors="replace").rstrip("\r\n"))
        if columns is None:
            wanted = list(range(len(header)))
        else:
            names = set()
            for c in columns:
                if c in header:
                    names.add(c)
                else:
                    k = 0
                    while f"{c}_{k}" in header:
                        names.add(f"{c}_{k}")
                        k += 1
            names.add("timestamp")
            wanted = [i for i, h in enumerate(header) if h in names]
        start = handle.tell()
        if not first.endswith(b"\n"):
            raise LogError(p, "has a header but no samples")
        end, torn = _body_end(handle, size, start, len(header))
        dropped = 1 if torn else 0
        notes: list[str] = ["dropped a truncated last line"] if torn else []
    ranges = _split_ranges(p, start, end)
    if len(ranges) > 1:
        blocks = _parse_parallel(p, ranges, len(header), wanted)
    else:
        blocks = _parse_range(str(p), start, end, len(header), wanted)
    if not blocks or sum(len(b) for b in blocks) == 0:
        raise LogError(p, "has a header but no samples")
    # One copy per column straight from the blocks (no intermediate full table).
    cols = {header[i]: np.concatenate([b[:, j] for b in blocks]) for j, i in enumerate(wanted)}
    del blocks
    t = cols["timestamp"]
    if check_time:
        if not np.all(np.isfinite(t)):
            raise LogError(p, f"has {int(np.sum(~np.isfinite(t)))} non-finite timestamps")
        check_timestamps(p, t)
    meta = None
    mp = meta_path(p)
    if mp.exists():
        meta = read_meta(mp)
    return LogData(p, cols, meta, dropped, notes)


def read_meta(path: str | Path) -> dict[str, Any]:
    """A sidecar read back: a mapping (empty when the file is empty), or a :class:`LogError` naming the file."""
    try:
        meta = load_yaml(path, "sidecar (.meta.yaml)")
    except YamlFileError as exc:
        raise LogError(path, f"sidecar {exc.located_problem}", exc.fix or "delete or repair the sidecar") from None
    if meta is None:
        return {}
    if not isinstance(meta, dict):
        raise LogError(path, f"sidecar is a {type(meta).__name__}, not a mapping of keys",
                       "the sidecar `control run`/`ident sweep` wrote was replaced; delete or repair it")
    return meta
