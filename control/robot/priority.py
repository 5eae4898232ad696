"""Real-time scheduling for a paced control loop (Linux ``SCHED_FIFO``): the calling thread's priority only.

Does no I/O beyond the scheduler calls. Used by ``control run``'s session and ``ident sweep``'s stream when they
are paced by the wall clock (a robot, ``control fake-ur``, ``--realtime``).
"""

from __future__ import annotations

import contextlib
import os
from typing import Iterator

LOOP_PRIORITY = 10
"""SCHED_FIFO priority a paced control loop asks for: below ``control fake-ur``'s tick thread (20), which stands for
the controller (its own hardware on a real robot) and must not wait for its client."""


@contextlib.contextmanager
def realtime_priority(enabled: bool = True, priority: int = LOOP_PRIORITY) -> Iterator[int | None]:
    """Run the calling thread at ``SCHED_FIFO`` ``priority`` inside the block, as ur_rtde's real-time setup
    recommends for a control loop and as a controller's own loop runs; yields the priority granted, or ``None``
    (not ``enabled``, or not permitted: granted to root or with CAP_SYS_NICE; the loop then runs as before).

    Why: a loop paced by the wall clock sleeps in ``wait_period``; at normal priority on a loaded machine it wakes
    milliseconds late (measured on this 2-core machine at load 11, ``control run --robot`` at 125 Hz: 34 % of
    periods over 1.5 periods; with the priority, none).
    Only this thread: ur_rtde's receive threads keep theirs, and a process it starts begins at normal priority.
    The previous policy is restored on leaving, however the block ends.
    """
    if not enabled or priority <= 0 or not hasattr(os, "sched_setscheduler"):
        yield None
        return
    try:
        before = (os.sched_getscheduler(0), os.sched_getparam(0))
        # 0: the calling thread (Linux). RESET_ON_FORK: a process started from the loop (the online identification's)
        # begins at normal priority; inheriting SCHED_FIFO, its start-up (imports) stalled the loop by 140 ms.
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(priority))
    except OSError:  # PermissionError included: not granted
        yield None
        return
    try:
        yield priority
    finally:
        os.sched_setscheduler(0, before[0], before[1])


def realtime_permitted() -> bool:
    """Whether this process may put a thread at ``SCHED_FIFO`` (root or CAP_SYS_NICE): tried on the calling thread
    at the lowest priority and undone at once."""
    if not hasattr(os, "sched_setscheduler"):
        return False
    try:
        before = (os.sched_getscheduler(0), os.sched_getparam(0))
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except OSError:
        return False
    os.sched_setscheduler(0, before[0], before[1])
    return True
