"""The online identification in a process of its own, for a loop paced by the wall clock (a real robot,
``control fake-ur``, ``--realtime``). Process and shared-memory I/O; the math is :mod:`control.online.estimation`'s.

Why a process: the estimator's solves take milliseconds and, in a thread of the loop's process, hold the GIL while
the loop waits for it; the loop's p99.9 period is what a push feels (``benchmarks/closed_loop.py --online``).
The loop writes one record per period into a :class:`control.shared_ring.SharedRing` (never waits) and polls a
:class:`control.shared_ring.SharedSlot` for the newest estimate (one integer read when nothing is new). The child
(:func:`_serve`) reads the ring every :data:`POLL_S`, runs :class:`control.online.estimation.EstimationCore` on every
record in order, and writes the estimate into the slot after every update. Records it fell more than the ring's
:data:`RING_CAPACITY` behind on are counted as lost and the slopes restart after them.

Faults: the child runs at nice 10, ignores Ctrl-C (:func:`control.child_process.start_child`) and exits when the
parent's end of the socket closes. If it dies, the loop goes on with the last estimate it took (no update after),
says so in the status line and in the sidecar (``online_identification.estimator``); nothing waits for it: the
start does not (the ring holds the first records while the child imports), and the stop waits, after the robot's
stop, at most :data:`FINISH_TIMEOUT_S` for a started child (:data:`START_TIMEOUT_S` for one still starting).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control.child_process import start_child
from control.online.estimation import RECORD_WIDTH, VIEW_WIDTH, EstimationCore, fill_record
from control.payload import InertialParams
from control.shared_ring import SharedRing, SharedSlot

RING_CAPACITY = 16384
"""Records the ring holds: 33 s at 500 Hz (the child's start-up, about 2 s, and any stall it has meanwhile)."""
POLL_S = 0.01
"""How often the child reads the ring (s)."""
FINISH_TIMEOUT_S = 3.0
"""How long the stop waits for a started child to take the last records and exit (s); then it is killed."""
START_TIMEOUT_S = 20.0
"""How long the stop waits for a child still starting (its imports, on a loaded machine: seconds) (s)."""


def _serve(conn: Connection) -> None:
    """The child: records from the ring through the estimator, estimates into the slot, until the parent sends
    ``finish`` (answered with the records taken and lost) or goes away."""
    os.nice(10)  # below the loop's process: on a busy machine the scheduler runs the loop first
    (mass, com, inertia, rate, rest_pose, rest_raw, noise_std, drag, ring_fd, capacity, slot_fd) = conn.recv()
    ring, slot = SharedRing(RECORD_WIDTH, capacity, fd=ring_fd), SharedSlot(VIEW_WIDTH, fd=slot_fd)
    core = EstimationCore(InertialParams(mass, com, inertia), rate, np.array(rest_pose), np.array(rest_raw),
                          np.array(noise_std), drag)
    conn.send(("ready",))
    since = lost_total = 0
    try:
        while True:
            try:
                finish = conn.poll(POLL_S) and conn.recv()[0] == "finish"
            except (EOFError, OSError):  # the parent is gone
                return
            rows, since, lost = ring.read_new(since)
            if lost:
                lost_total += lost
                core.gap()
            updated = False
            for row in rows:
                updated = core.add(row) or updated
            if updated and core.view is not None:
                slot.write(core.view.pack())
            if finish:
                conn.send(("finished", core.records, lost_total))
                return
    finally:
        ring.close()
        slot.close()


class EstimatorProcess:
    """The loop's end: :meth:`put` a record per period, :meth:`poll` for a new estimate, :meth:`check` whether the
    child still runs, :meth:`close` at the stop. Arguments as :class:`control.online.estimation.EstimationCore`'s."""

    def __init__(self, payload: InertialParams, rate_hz: float, rest_pose: NDArray[np.float64],
                 rest_raw_wrench: NDArray[np.float64], noise_std: NDArray[np.float64],
                 residual_drag: float = 0.0) -> None:
        self.ring = SharedRing(RECORD_WIDTH, RING_CAPACITY, prefix="ur-floating-online-")
        self.slot = SharedSlot(VIEW_WIDTH, prefix="ur-floating-online-")
        self._proc, self._conn = start_child("control.online.process", (self.ring.fd, self.slot.fd))
        self._seen = 0
        self.died: str | None = None
        self.latest: list[float] | None = None  # the newest estimate polled, packed
        self.records_taken: int | None = None
        self.records_lost: int | None = None
        try:
            self._conn.send((payload.mass, payload.com.tolist(), payload.inertia.tolist(), float(rate_hz),
                             np.asarray(rest_pose, dtype=float).tolist(),
                             np.asarray(rest_raw_wrench, dtype=float).tolist(),
                             np.asarray(noise_std, dtype=float).tolist(), float(residual_drag), self.ring.fd,
                             RING_CAPACITY, self.slot.fd))
        except OSError:  # died already: check() says so
            pass

    @property
    def pid(self) -> int:
        return int(self._proc.pid)

    def put(self, *sample: Any) -> None:
        """One period's sample, the arguments of :func:`control.online.estimation.fill_record` after ``out``; never
        waits."""
        fill_record(self.ring.next_record(), *sample)
        self.ring.commit()

    def poll(self) -> list[float] | None:
        """The estimate the child published since the last call, packed (:meth:`EstimateView.pack`, as floats),
        else None (never waits; one integer read when nothing is new)."""
        if self.slot.sequence() == self._seen:
            return None
        got = self.slot.read()
        if got is None:  # a write in progress: next period
            return None
        values, self._seen = got
        self.latest = values.tolist()
        return self.latest

    def check(self, t: float) -> str | None:
        """Why the child is gone (``t``: the loop's time now, s), None while it runs; a waitpid without waiting."""
        if self.died is None:
            code = self._proc.poll()
            if code is not None:
                self.died = (f"the estimator's process ended (exit code {code}) by {t:.2f} s loop time: no update "
                             "after it; the last estimate was kept")
        return self.died

    def close(self, t: float) -> dict[str, Any]:
        """Let the child take the last records and exit (at most :data:`FINISH_TIMEOUT_S`, else killed); the
        sidecar's ``online_identification`` entry. :attr:`latest` is then the child's last estimate (packed)."""
        finished = False
        if self.check(t) is None:
            try:
                self._conn.send(("finish",))
                # Its "ready" (queued since it started) gives it FINISH_TIMEOUT_S from now; until then it is starting.
                deadline = time.monotonic() + START_TIMEOUT_S
                while not finished and self._conn.poll(max(0.0, deadline - time.monotonic())):
                    msg = self._conn.recv()
                    if msg[0] == "ready":
                        deadline = time.monotonic() + FINISH_TIMEOUT_S
                    elif msg[0] == "finished":
                        _, self.records_taken, self.records_lost = msg
                        finished = True
            except (OSError, EOFError):  # it ended meanwhile
                pass
        try:
            self._proc.wait(timeout=FINISH_TIMEOUT_S if finished else 0.5)
        except subprocess.TimeoutExpired:
            pass
        if not finished and self.check(t) is None:  # alive but not answering: it must not outlive the run
            self._proc.kill()
            self._proc.wait(timeout=FINISH_TIMEOUT_S)
            self.died = "the estimator's process did not finish in time after the stop: killed"
        elif self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait(timeout=FINISH_TIMEOUT_S)
        self.poll()
        self._conn.close()
        sent = self.ring.published
        self.ring.close()
        self.slot.close()
        return {"estimator": self.died or "ran to the end in its own process", "records_sent": sent,
                "records_taken": self.records_taken, "records_lost": self.records_lost}


if __name__ == "__main__":  # the estimator's process: python -m control.online.process FD
    _serve(Connection(int(sys.argv[1])))
