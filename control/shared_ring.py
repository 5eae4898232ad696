"""Hand-offs from the real-time loop to a process of its own, through a memory mapping both processes share: a
bounded, drop-oldest ring of float64 records (loop → child) and a single latest-value slot (child → loop). Neither
side ever waits for the other: no lock, no queue, no thread. Memory-mapped I/O only; no math.

:class:`SharedRing`: one int64 write count ``n``, then ``capacity`` records of ``width`` floats. The writer
(:meth:`SharedRing.write`) fills record ``n mod capacity`` and then stores ``n + 1``; the reader
(:meth:`SharedRing.read_new`) copies the records written since it last looked. Records the writer overwrote
meanwhile (a reader more than ``capacity`` records behind) are counted as lost, never handed out torn.

:class:`SharedSlot`: a sequence lock. The writer stores the sequence odd, the values, then the sequence even; the
reader (:meth:`SharedSlot.read`) copies the values between two reads of the sequence and keeps them only when both
are the same even number. One writer per slot and per ring. Both rely on another core seeing one thread's
stores in program order, which x86-64 guarantees (TSO).

Used by ``control run --view`` (:mod:`control.view.feed`) and by the online identification's process
(:mod:`control.online.process`).
"""

from __future__ import annotations

import mmap
import os
import tempfile
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

HEADER = 1
"""int64 words before the records (the ring's write count) or the values (the slot's sequence)."""


class _Mapping:
    """``words`` float64 words in an anonymous memory file (``fd=None``: created here, the writer's side) or in
    the file an inherited ``fd`` names (the other process's side).

    Why anonymous memory (``memfd_create``, Linux) and not a temporary file: a shared mapping of a file on disk is
    written back by the kernel every few seconds, and a store into a page under writeback makes the real-time
    loop wait for the disk. A memory file has no backing store, so a store never waits. Where ``memfd_create`` is
    missing, an unlinked temporary file stands in.
    """

    def __init__(self, words: int, fd: int | None, prefix: str) -> None:
        size = 8 * words
        self._file = None
        if fd is None:
            if hasattr(os, "memfd_create"):
                self._file = os.fdopen(os.memfd_create(prefix), "r+b", buffering=0)  # gone with both processes
            else:
                self._file = tempfile.TemporaryFile(prefix=prefix)  # unlinked: gone with both processes
            os.ftruncate(self._file.fileno(), size)
            fd = self._file.fileno()
        self.fd = fd
        self._map = mmap.mmap(fd, size)
        self.words = np.frombuffer(self._map, dtype=np.float64)

    def close(self) -> None:
        self.words = None  # type: ignore[assignment]
        try:
            self._map.close()
        except BufferError:  # a view still exported (an array someone kept): the OS unmaps at exit
            pass
        if self._file is not None:
            self._file.close()


class SharedRing:
    """The ring (module docstring). ``SharedRing(width, capacity)`` creates it (the writer; :attr:`fd` is what the
    reader's process inherits); ``SharedRing(width, capacity, fd=...)`` maps an existing one."""

    def __init__(self, width: int, capacity: int, fd: int | None = None, prefix: str = "ur-floating-ring-") -> None:
        if capacity < 1 or width < 1:
            raise ValueError(f"SharedRing needs capacity ≥ 1 and width ≥ 1, got {capacity}, {width}")
        self._mapping = _Mapping(HEADER + capacity * width, fd, prefix)
        self.fd = self._mapping.fd
        self.capacity, self.width = capacity, width
        words = self._mapping.words
        self._count = words[:HEADER].view(np.int64)
        self._records = words[HEADER:].reshape(capacity, width)
        self.published = 0

    def write(self, values: Sequence[float]) -> None:
        """One record (``width`` floats), written over the oldest; never waits."""
        n = self.published
        self._records[n % self.capacity] = values
        self.published = n + 1
        self._count[0] = n + 1

    def next_record(self) -> NDArray[np.float64]:
        """The record :meth:`commit` publishes next, to fill in place (no intermediate sequence: cheaper per period
        than :meth:`write`); the reader cannot see it before the commit."""
        return self._records[self.published % self.capacity]

    def commit(self) -> None:
        """Publish the record filled through :meth:`next_record`."""
        n = self.published + 1
        self.published = n
        self._count[0] = n

    def read_new(self, since: int) -> tuple[NDArray[np.float64], int, int]:
        """``(records written from index since on, oldest first; the next since; how many were lost)``. A reader a
        full lap behind gets at most ``capacity − 1``: the oldest slot is the one the writer fills next."""
        n = int(self._count[0])
        start = max(since, n - self.capacity)
        rows = self._records[np.arange(start, n) % self.capacity].copy()
        # Records the writer reused while they were copied: every index below n_now − capacity, and the one it may
        # be writing now (n_now mod capacity, which held n_now − capacity).
        unsafe = min(len(rows), int(self._count[0]) + 1 - self.capacity - start)
        if unsafe > 0:
            rows = rows[unsafe:]
            start += unsafe
        return rows, n, start - since

    def close(self) -> None:
        self._records = self._count = None  # type: ignore[assignment]
        self._mapping.close()


class SharedSlot:
    """The latest-value slot (module docstring): ``width`` floats under a sequence lock."""

    def __init__(self, width: int, fd: int | None = None, prefix: str = "ur-floating-slot-") -> None:
        if width < 1:
            raise ValueError(f"SharedSlot needs width ≥ 1, got {width}")
        self._mapping = _Mapping(HEADER + width, fd, prefix)
        self.fd = self._mapping.fd
        self.width = width
        words = self._mapping.words
        self._seq = words[:HEADER].view(np.int64)
        self._values = words[HEADER:]

    def write(self, values: Sequence[float] | NDArray[np.float64]) -> None:
        """Publish ``width`` floats (the writer's side)."""
        s = int(self._seq[0])
        self._seq[0] = s + 1 if s % 2 == 0 else s + 2  # odd: being written
        self._values[:] = values
        self._seq[0] = int(self._seq[0]) + 1  # even: complete

    def sequence(self) -> int:
        """The sequence number now: unchanged since the last :meth:`read` means nothing new (one int read)."""
        return int(self._seq[0])

    def read(self) -> tuple[NDArray[np.float64], int] | None:
        """``(a copy of the values, their sequence number)``, or None when nothing was ever written or the copy
        raced a write (try again next period)."""
        s0 = int(self._seq[0])
        if s0 == 0 or s0 % 2:
            return None
        values = self._values.copy()
        if int(self._seq[0]) != s0:
            return None
        return values, s0

    def close(self) -> None:
        self._seq = self._values = None  # type: ignore[assignment]
        self._mapping.close()
