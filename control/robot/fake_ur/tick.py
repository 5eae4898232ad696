"""The fake UR controller's tick thread: one controller cycle every period, in real time when the OS allows.

Per tick (at ``rate_hz``, 500 Hz): the RTDE inputs already received are read (as the controller reads its inputs
at the start of a cycle), the control script's register loop and one simulator tick run, the scenario's wire
faults (a dropped connection, late packets) are applied, then every started RTDE client whose decimation is due
gets one data package. A tick more than one period late counts as missed; more than :data:`RESYNC_S` behind, the
thread gives up catching up (the cycles skipped are counted). Does socket I/O (the packages it sends).

:class:`TickThread` is a part of :class:`control.robot.fake_ur.server.FakeUR`, which owns the state it reads
(connections, lock, script, simulator, stats): the server's threads and ports stay in one place, the cycle here.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any

from control.robot.fake_ur import protocol
from control.robot.fake_ur.connections import RTDEConn

RESYNC_S = 0.05
"""When the tick thread falls this far behind wall-clock time it gives up catching up (counted as missed)."""


class TickThread:
    """The cycle of a :class:`~control.robot.fake_ur.server.FakeUR` (mixed into it: ``self`` is the server)."""

    # What the server holds and this cycle reads (set in FakeUR.__init__).
    realtime_priority: int
    realtime: bool
    period: float
    frozen: bool
    wait_for_client: bool
    stats: Any
    sim: Any
    script: Any
    lock: Any
    outputs: Any
    tick_hooks: list[Any]
    _stop: threading.Event
    _conns: set[Any]
    _conns_lock: Any
    _sim_refusing: bool
    _extra_delay_s: float
    _pending_drop: tuple[float, float] | None

    def _set_realtime_priority(self, offset: int = 0, record: bool = True) -> None:
        if self.realtime_priority <= 0 or not hasattr(os, "sched_setscheduler"):
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(max(1, self.realtime_priority + offset)))
            granted = True  # this thread only
        except (PermissionError, OSError):
            granted = False
        if record:
            self.realtime = granted

    def _tick_loop(self) -> None:
        self._set_realtime_priority()
        period = self.period
        next_t = time.monotonic()
        while not self._stop.is_set():
            t0 = time.monotonic()
            late = t0 - next_t
            if late > period:
                self.stats.missed_cycles += 1
            if late > RESYNC_S:
                skipped = int(late / period)
                self.stats.skipped_cycles += skipped
                next_t = t0
                late = 0.0
            self.stats.max_lateness_s = max(self.stats.max_lateness_s, late)
            try:
                self._tick(t0)
            except Exception as exc:  # never let the controller die silently mid-test
                self.log(f"tick failed: {type(exc).__name__}: {exc}")
                import traceback

                traceback.print_exc()
                self._stop.set()
                return
            self.stats.tick_compute_s.append(time.monotonic() - t0)
            next_t += period
            delay = next_t - time.monotonic()
            if delay > 0:
                self._stop.wait(delay) if delay > 0.02 else time.sleep(delay)

    def _tick(self, now: float) -> None:
        with self._conns_lock:
            rtde = [c for c in self._conns if isinstance(c, RTDEConn)]
        # Inputs first, as the controller reads its RTDE inputs at the start of a cycle: the newest servo
        # target is used this tick, and the watchdog never blames a client for this process's own delays.
        for c in rtde:
            if c.inputs and not c.closed:
                self._drain_rtde(c)
        with self.lock:
            if not (self.frozen or self.wait_for_client):
                self.script.step(now)
                self.sim.tick()
                for hook in self.tick_hooks:
                    hook(self)
                self._faults()
            self.stats.ticks += 1
            if self._pending_drop is not None and now >= self._pending_drop[0]:
                refuse_s = self._pending_drop[1]
                self._pending_drop = None
                self.log(f"dropping every connection (dashboard request); refusing new ones for {refuse_s:g} s")
                self.drop_connections(refuse_s=refuse_s)
            due = [c for c in rtde if c.started and c.output is not None and not c.closed
                   and self.stats.ticks % c.decimation == 0]
            packets = []
            if due:
                self.outputs.new_tick()
                for c in due:
                    recipe = c.output
                    assert recipe is not None
                    body = recipe.pack([g() for g in c.getters])
                    packets.append((c, protocol.pack_message(protocol.DATA_PACKAGE, body)))
        release = now + self._extra_delay_s
        for c, pkt in packets:
            if self._extra_delay_s > 0.0 or c.delayed:
                c.delayed.append((release, pkt))
                self.stats.delayed_packets += 1
            else:
                c.send(pkt)
            c.packets_sent += 1
            self.stats.packets_sent += 1
        for c in rtde:
            while c.delayed and c.delayed[0][0] <= now and c.send(c.delayed.popleft()[1]):
                pass
            if c.pending:
                c.flush()
        for c in rtde:
            if c.closed and not self._stop.is_set():
                self._close(c, why="not reading its data (backlog over 1 MiB)")
                self._wake()

    # ---------------------------------------------------------------------------------------------- faults
    def _faults(self) -> None:
        """Scenario faults that live on the wire: a dropped connection and late packets (the simulator's
        ``protective_stop`` fault needs nothing here: it shows in the safety fields and pauses the script)."""
        connected = bool(self.sim.connected)
        if not connected and not self._sim_refusing:
            self._sim_refusing = True
            self.log("fault: connection lost (scenario); resetting every client connection")
            self.script.stop("connection lost: the control script dies with it")
            self.drop_connections()
        elif connected and self._sim_refusing:
            self._sim_refusing = False
            self.log("fault over: accepting connections again")
        delay = float(self.sim.late_cycle_delay()) if hasattr(self.sim, "late_cycle_delay") else 0.0
        if delay != self._extra_delay_s:
            self.log(f"fault: late packets, +{delay * 1e3:.1f} ms each" if delay else "fault over: packets on time")
        self._extra_delay_s = delay
