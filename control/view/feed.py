"""The bounded, drop-oldest hand-off from the real-time loop to the view's process: a ring of float64 records in a
file mapping both processes share. Memory-mapped I/O only; no math.

Layout: one int64 write count ``n``, then :data:`DEFAULT_CAPACITY` records of :data:`RECORD_WIDTH` floats (the
fields of :class:`LiveSample`, in order). The loop (:meth:`SampleRing.put`) writes record ``n mod capacity`` and
then ``n + 1``: no lock, no queue, no thread, nothing that can wait for the reader. The reader
(:meth:`SampleRing.read_new`, in the view's process) copies the records written since it last looked; records
that the loop overwrote meanwhile (a reader more than ``capacity`` records behind) are counted as dropped, never
shown torn. The loop's own log keeps every sample.
"""

from __future__ import annotations

import mmap
import os
import tempfile
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

DEFAULT_CAPACITY = 512
"""Records held for the reader: 4 s at 125 Hz, 1 s at 500 Hz (the reader looks every 33 ms)."""
HEADER = 1
"""int64 words before the records: the write count."""


@dataclass(frozen=True)
class LiveSample:
    """One control period as the view sees it (SI units, world frame ``{W}``, conventions).

    ``q`` (rad) and ``tcp_pose`` are the robot's actual joints and flange pose, ``model_pose`` the controller's
    commanded pose, ``velocity``/``angular_velocity`` the emulated body's (m/s, rad/s), ``raw_wrench`` the wrench
    minus the bias and ``filtered`` the model's input wrench (N, N·m), ``loop_period_s``/``compute_s`` the loop's
    timing, ``periods`` how many control periods the sample stood for (> 1: late, caught up).
    """

    t: float
    q: tuple[float, ...]
    tcp_pose: tuple[float, ...]
    model_pose: tuple[float, ...]
    velocity: tuple[float, ...]
    angular_velocity: tuple[float, ...]
    raw_wrench: tuple[float, ...]
    filtered: tuple[float, ...]
    force_counter: int
    torque_counter: int
    force_confirmed: bool
    brake_factor: float
    loop_period_s: float
    compute_s: float
    overrun: bool
    periods: int


_VECTORS = (("q", 6), ("tcp_pose", 6), ("model_pose", 6), ("velocity", 3), ("angular_velocity", 3),
            ("raw_wrench", 6), ("filtered", 6))
RECORD_WIDTH = 1 + sum(n for _, n in _VECTORS) + 8
"""Floats per record: t, the vectors, then the eight scalars of :class:`LiveSample`."""


def sample_from_record(row: NDArray[np.float64]) -> LiveSample:
    """The :class:`LiveSample` a record holds."""
    vals = row.tolist()
    fields: dict[str, Any] = {"t": vals[0]}
    k = 1
    for name, n in _VECTORS:
        fields[name] = tuple(vals[k:k + n])
        k += n
    fc, tc, conf, brake, period, compute, overrun, periods = vals[k:k + 8]
    return LiveSample(force_counter=int(fc), torque_counter=int(tc), force_confirmed=bool(conf), brake_factor=brake,
                      loop_period_s=period, compute_s=compute, overrun=bool(overrun), periods=int(periods), **fields)


class SampleRing:
    """The shared ring. ``SampleRing()`` creates it (the loop's side; :attr:`fd` is what the reader opens);
    ``SampleRing(fd=..., capacity=...)`` maps an existing one (the view's side)."""

    def __init__(self, capacity: int = DEFAULT_CAPACITY, fd: int | None = None) -> None:
        if capacity < 1:
            raise ValueError(f"SampleRing capacity must be ≥ 1, got {capacity}")
        size = 8 * (HEADER + capacity * RECORD_WIDTH)
        self._file = None
        if fd is None:
            self._file = tempfile.TemporaryFile(prefix="ur-floating-view-")  # unlinked: gone with both processes
            os.ftruncate(self._file.fileno(), size)
            fd = self._file.fileno()
        self.fd = fd
        self.capacity = capacity
        self._map = mmap.mmap(fd, size)
        words = np.frombuffer(self._map, dtype=np.float64)
        self._count = words[:HEADER].view(np.int64)
        self._records = words[HEADER:].reshape(capacity, RECORD_WIDTH)
        self.published = 0
        self.stop_message: str | None = None

    def put(self, item: tuple[Any, ...]) -> None:
        """One period of the loop, ``(timestamp, state, step result, loop_period_s, compute_s, overrun, periods)``
        (:attr:`control.runner.RunOptions.monitor`): written over the oldest record, never waits."""
        ts, st, r, loop_period, compute, overrun, periods = item
        n = self.published
        self._records[n % self.capacity] = (
            ts, *st.q, *st.tcp_pose, *r.pose, *r.velocity, *r.angular_velocity, *r.unbiased, *r.filtered,
            r.force_counter, r.torque_counter, r.force_confirmed, r.brake_factor, loop_period, compute, overrun,
            periods)
        self.published = n + 1
        self._count[0] = n + 1

    def finish(self, message: str) -> None:
        """The loop has stopped: ``message`` (the stop reason) is for the view to show."""
        self.stop_message = message

    def read_new(self, since: int) -> tuple[NDArray[np.float64], int, int]:
        """``(records written from index since on, oldest first; the next since; how many were lost)``. A reader a
        full lap behind gets at most ``capacity − 1``: the oldest slot is the one the loop writes next."""
        n = int(self._count[0])
        start = max(since, n - self.capacity)
        rows = self._records[np.arange(start, n) % self.capacity].copy()
        # Records the loop reused while they were copied: every index below n_now − capacity, and the one it may be
        # writing now (n_now mod capacity, which held n_now − capacity).
        unsafe = min(len(rows), int(self._count[0]) + 1 - self.capacity - start)
        if unsafe > 0:
            rows = rows[unsafe:]
            start += unsafe
        return rows, n, start - since

    def close(self) -> None:
        self._records = self._count = None  # type: ignore[assignment]
        try:
            self._map.close()
        except BufferError:  # a view still exported (an array someone kept): the OS unmaps at exit
            pass
        if self._file is not None:
            self._file.close()
