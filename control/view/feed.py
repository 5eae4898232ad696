"""The bounded, drop-oldest hand-off from the real-time loop to the view's process: a
:class:`control.shared_ring.SharedRing` (a file mapping both processes share) of :data:`DEFAULT_CAPACITY` records
of :data:`RECORD_WIDTH` floats, the fields of :class:`LiveSample` in order. The loop (:meth:`SampleRing.put`)
never waits for the reader; the reader (the view's process) skips what the loop overwrote meanwhile, never shows a
torn record. The loop's own log keeps every sample. Memory-mapped I/O only; no math.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control.shared_ring import SharedRing

DEFAULT_CAPACITY = 512
"""Records held for the reader: 4 s at 125 Hz, 1 s at 500 Hz (the reader looks every 33 ms)."""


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


class SampleRing(SharedRing):
    """The view's ring (:class:`control.shared_ring.SharedRing` of :data:`RECORD_WIDTH`). ``SampleRing()`` creates
    it (the loop's side; :attr:`fd` is what the reader opens); ``SampleRing(fd=..., capacity=...)`` maps an existing
    one (the view's side)."""

    def __init__(self, capacity: int = DEFAULT_CAPACITY, fd: int | None = None) -> None:
        super().__init__(RECORD_WIDTH, capacity, fd, prefix="ur-floating-view-")
        self.stop_message: str | None = None

    def put(self, item: tuple[Any, ...]) -> None:
        """One period of the loop, ``(timestamp, state, step result, loop_period_s, compute_s, overrun, periods)``
        (:attr:`control.runner.RunOptions.monitor`): written over the oldest record, never waits."""
        ts, st, r, loop_period, compute, overrun, periods = item
        self.write((ts, *st.q, *st.tcp_pose, *r.pose, *r.velocity, *r.angular_velocity, *r.unbiased, *r.filtered,
                    r.force_counter, r.torque_counter, r.force_confirmed, r.brake_factor, loop_period, compute,
                    overrun, periods))

    def finish(self, message: str) -> None:
        """The loop has stopped: ``message`` (the stop reason) is for the view to show."""
        self.stop_message = message
