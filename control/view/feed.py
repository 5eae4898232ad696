"""The bounded, drop-oldest hand-off from the real-time loop to the view. No I/O.

The loop calls :meth:`LiveFeed.put` once per period: one ``deque.append`` on a deque with ``maxlen`` (a single
bytecode-level operation in CPython, atomic under the GIL, no lock, no allocation beyond the tuple the caller built),
so it never waits for the reader. When the reader falls behind (a stalled browser, a busy machine) the oldest
samples fall out of the queue; the loop's own log keeps every sample. The reader (the view's thread, ~30 Hz)
takes everything queued with :meth:`LiveFeed.drain` and draws the newest; :attr:`LiveFeed.dropped` says how many
it never saw.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass
from typing import Any

DEFAULT_CAPACITY = 256
"""Samples held for the reader: 2 s at 125 Hz, 0.5 s at 500 Hz (the reader drains every 33 ms)."""


@dataclass(frozen=True)
class LiveSample:
    """One control period as the view sees it (SI units, world frame ``{W}``, conventions).

    ``q`` (rad) and ``tcp_pose`` are the robot's actual joints and flange pose, ``model_pose`` the controller's
    commanded pose, ``velocity``/``angular_velocity`` the emulated body's (m/s, rad/s), ``raw_force`` the wrench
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


class LiveFeed:
    """A bounded drop-oldest queue of :class:`LiveSample` (or any object) plus the end-of-run message."""

    def __init__(self, capacity: int = DEFAULT_CAPACITY) -> None:
        if capacity < 1:
            raise ValueError(f"LiveFeed capacity must be ≥ 1, got {capacity}")
        self._queue: collections.deque[Any] = collections.deque(maxlen=capacity)
        self._put = self._queue.append
        self.capacity = capacity
        self.published = 0
        self.taken = 0
        self.stop_message: str | None = None

    def put(self, sample: Any) -> None:
        """Never blocks: appends, pushing the oldest sample out when full."""
        self._put(sample)
        self.published += 1

    def drain(self) -> list[Any]:
        """Everything queued, oldest first (the reader's side)."""
        out = []
        pop = self._queue.popleft
        while True:
            try:
                out.append(pop())
            except IndexError:
                break
        self.taken += len(out)
        return out

    def finish(self, message: str) -> None:
        """The loop has stopped: ``message`` (the stop reason) is shown by the view."""
        self.stop_message = message

    @property
    def dropped(self) -> int:
        """Samples the reader never saw (pushed out while it was behind); approximate while both run."""
        return max(0, self.published - self.taken - len(self._queue))

    def __len__(self) -> int:
        return len(self._queue)
