# Over 500 lines on purpose: the tick and I/O threads and the requests of all three ports share one lock and one
# connection table; sockets (connections.py), RTDE outputs (outputs.py) and the fakeur extension live beside it.
"""The loopback UR controller: RTDE (30004), dashboard (29999) and script (30003) servers around the simulator.

Two threads:

* the **tick thread** runs at the controller rate (500 Hz) in real time (SCHED_FIFO when allowed): it reads the
  RTDE inputs already received, runs the control script's register loop
  (:class:`~control.robot.fake_ur.registers.ControlScript`) and one simulator tick, then sends one data package to
  every started RTDE client whose frequency is due;
* the **I/O thread** accepts connections and reads requests on all three ports (one selector): RTDE setups,
  dashboard lines, uploaded scripts (and RTDE inputs arriving between ticks).

Sockets are non-blocking and writes are buffered per connection (:mod:`control.robot.fake_ur.connections`), so a
slow client never stalls the simulator; a client that stops reading altogether is dropped, as the real controller
does. The RTDE outputs are :mod:`control.robot.fake_ur.outputs`; the ``fakeur …`` dashboard extension is
:mod:`control.robot.fake_ur.extension`.

Use it as a context manager::

    with FakeUR(load_scenario()) as ur:          # binds 127.0.0.1 and starts ticking
        rx = rtde_receive.RTDEReceiveInterface("127.0.0.1")
"""

from __future__ import annotations

import collections
import math
import os
import selectors
import socket
import struct
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Deque

from control.robot.fake_ur import dashboard, protocol
from control.robot.fake_ur.connections import (DEFAULT_PORTS, Conn, DashboardConn, FakeURError, Ports, RTDEConn,
                                               ScriptConn, check_bind_address, listen)
from control.robot.fake_ur.extension import fakeur_request
from control.robot.fake_ur.outputs import RTDEOutputs
from control.robot.fake_ur.registers import RUNTIME_PAUSED, RUNTIME_PLAYING, ControlScript, Registers
from control.robot.fake_ur.script import QUIET_S, classify

RESYNC_S = 0.05
"""When the tick thread falls this far behind wall-clock time it gives up catching up (counted as missed)."""


# ------------------------------------------------------------------------------------------------- the server


@dataclass
class Stats:
    """Counters for the benchmark and the tests."""

    ticks: int = 0
    missed_cycles: int = 0  # ticks that started more than one period late
    skipped_cycles: int = 0  # ticks given up when more than RESYNC_S behind
    max_lateness_s: float = 0.0
    tick_compute_s: Deque[float] = field(default_factory=lambda: collections.deque(maxlen=5000))
    packets_sent: int = 0
    delayed_packets: int = 0  # held back by a late_cycles fault
    connections: int = 0
    dropped: int = 0


class FakeUR:
    """A loopback UR10e controller serving a :class:`control.robot.sim.engine.SimulatedUR10e` over RTDE.

    Args:
        scenario: the simulator scenario (``control.config.Scenario``); the default scenario when ``None``.
        host: address to bind; must be loopback unless ``allow_remote``.
        rate_hz: controller rate (the simulator ticks at ``1/rate_hz``); 500 Hz like an e-Series.
        sim: an already built simulator (overrides ``scenario``); anything with the same API.
        ports: the three TCP ports (fixed by ur_rtde; other values only for protocol-level tests).
        log: where status lines go (default: stderr); ``verbose`` adds connection-level lines.
        wait_for_client: hold the simulator at t = 0 until the first RTDE client starts its stream, so the
            scenario's pushes and faults happen at the same times after connecting as with the in-process
            simulator backend.
        realtime_priority: SCHED_FIFO priority for the tick thread when the OS allows it (0: never), as a
            controller's loop is; it sleeps ~90 % of each period, so it costs others little.
    """

    def __init__(self, scenario: Any = None, *, host: str = "127.0.0.1", rate_hz: float = 500.0,
                 allow_remote: bool = False, sim: Any = None, ports: Ports = DEFAULT_PORTS,
                 log: Callable[[str], None] | None = None, verbose: bool = False,
                 wait_for_client: bool = False, realtime_priority: int = 20) -> None:
        if not 1.0 <= rate_hz <= 1000.0:
            raise FakeURError(f"--rate {rate_hz:g} Hz is outside 1–1000 Hz (a UR e-Series runs at 500 Hz)")
        self.host = check_bind_address(host, allow_remote)
        self.rate_hz = float(rate_hz)
        self.period = 1.0 / self.rate_hz
        self.ports = ports
        self.verbose = verbose
        self._log_fn = log or (lambda msg: print(f"fake-ur: {msg}", file=sys.stderr, flush=True))
        if sim is None:
            from control.config import load_scenario
            from control.robot.sim.engine import SimulatedUR10e

            sim = SimulatedUR10e(scenario if scenario is not None else load_scenario(), tick_s=self.period)
        self.sim = sim
        self.scenario = scenario if scenario is not None else getattr(sim, "scenario", None)
        self.lock = threading.RLock()
        self.registers = Registers()
        self.script = ControlScript(sim, self.registers, log=self.log)
        self.stats = Stats()
        self._conns: set[Conn] = set()
        self._conns_lock = threading.Lock()
        self._input_owners: dict[str, RTDEConn] = {}
        self._listeners: dict[socket.socket, str] = {}
        self._sel: selectors.BaseSelector | None = None
        self._wake_r: socket.socket | None = None
        self._wake_w: socket.socket | None = None
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._sim_refusing = False  # the scenario's "disconnect" fault is active: connections are refused
        self._refuse_until = 0.0  # monotonic time until which connections are refused (drop_connections)
        self._refuse_kinds: tuple[str, ...] = ()
        self._pending_drop: tuple[float, float] | None = None  # (when, refuse_s): a dashboard-requested drop
        self.wait_for_client = wait_for_client
        self.realtime_priority = int(realtime_priority)
        self.realtime = False  # whether the tick thread got its real-time priority
        self.frozen = False
        """When True the simulator and the script loop are held (the stream goes on, repeating one tick)."""
        self._extra_delay_s = 0.0  # a "late_cycles" fault is active: packets leave this late
        self.outputs = RTDEOutputs(self)
        self.started = False
        self.tick_hooks: list[Callable[["FakeUR"], None]] = []
        """Called in the tick thread (lock held) after each simulator tick: test instrumentation."""

    # --------------------------------------------------------------------------------------------- lifecycle
    def log(self, msg: str) -> None:
        self._log_fn(msg)

    def start(self) -> "FakeUR":
        """Bind the three ports and start the threads. Idempotent."""
        if self.started:
            return self
        listeners = []
        try:
            for kind, port in (("rtde", self.ports.rtde), ("dashboard", self.ports.dashboard),
                               ("script", self.ports.script)):
                listeners.append((listen(self.host, port), kind))
        except FakeURError:
            for sock, _ in listeners:
                sock.close()
            raise
        self._sel = selectors.DefaultSelector()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._sel.register(self._wake_r, selectors.EVENT_READ, "wake")
        for sock, kind in listeners:
            self._listeners[sock] = kind
            self._sel.register(sock, selectors.EVENT_READ, ("listen", kind))
        self._stop.clear()
        self._threads = [threading.Thread(target=self._io_loop, name="fake-ur-io", daemon=True),
                         threading.Thread(target=self._tick_loop, name="fake-ur-tick", daemon=True)]
        for t in self._threads:
            t.start()
        self.started = True
        self.log(f"UR10e controller stand-in on {self.host} (RTDE {self.ports.rtde}, dashboard "
                 f"{self.ports.dashboard}, script {self.ports.script}) at {self.rate_hz:g} Hz")
        time.sleep(0.01)  # let the tick thread report whether it got its real-time priority
        if self.realtime_priority > 0 and not self.realtime:
            self.log("tick thread at normal priority (no permission for SCHED_FIFO): ticks may be late under load")
        return self

    def stop(self) -> None:
        """Stop the threads, close every connection and free the ports. Idempotent, never raises."""
        if not self.started:
            return
        self._stop.set()
        self._wake()
        for t in self._threads:
            if t is not threading.current_thread():
                t.join(timeout=5.0)
        with self._conns_lock:
            conns = list(self._conns)
            self._conns.clear()
        for c in conns:
            c.close()
        for sock in list(self._listeners):
            try:
                sock.close()
            except OSError:
                pass
        self._listeners.clear()
        for s in (self._wake_r, self._wake_w):
            if s is not None:
                s.close()
        if self._sel is not None:
            self._sel.close()
        self.started = False
        self.log(f"stopped after {self.stats.ticks} ticks ({self.stats.missed_cycles} late)")

    def __enter__(self) -> "FakeUR":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    def serve_forever(self) -> None:
        """Block until :meth:`stop` is called from elsewhere (or KeyboardInterrupt)."""
        self.start()
        try:
            while not self._stop.wait(0.2):
                pass
        finally:
            self.stop()

    def _wake(self) -> None:
        if self._wake_w is not None:
            try:
                self._wake_w.send(b"x")
            except OSError:
                pass

    # ------------------------------------------------------------------------------------------ test hooks
    def refusing(self, kind: str = "rtde") -> bool:
        """True while new connections of that kind are reset at once (a pulled cable)."""
        return self._sim_refusing or (kind in self._refuse_kinds and time.monotonic() < self._refuse_until)

    def drop_connections(self, kinds: tuple[str, ...] = ("rtde", "dashboard", "script"), refuse_s: float = 0.0) -> int:
        """Reset every connection of those kinds, as a pulled cable eventually does, and refuse new ones for
        ``refuse_s`` seconds (``math.inf``: until :meth:`restore_connections`); returns how many were reset."""
        if refuse_s > 0.0:
            self._refuse_until = time.monotonic() + min(refuse_s, 1e9)
            self._refuse_kinds = kinds
        with self._conns_lock:
            victims = [c for c in self._conns if c.kind in kinds]
        for c in victims:
            self._close(c, reset=True, why="dropped")
        return len(victims)

    def client_info(self) -> list[dict[str, Any]]:
        """Per RTDE client: its output frequency, decimation, field count and packets sent so far."""
        with self._conns_lock:
            conns = [c for c in self._conns if isinstance(c, RTDEConn)]
        return [{"peer": f"{c.peer[0]}:{c.peer[1]}", "frequency": c.output.frequency if c.output else 0.0,
                 "decimation": c.decimation, "outputs": len(c.output.names) if c.output else 0,
                 "input_recipes": len(c.inputs), "started": c.started, "packets": c.packets_sent}
                for c in conns]

    def restore_connections(self) -> None:
        """Accept connections again after :meth:`drop_connections` with a refusal window."""
        self._refuse_until = 0.0

    def rtde_clients(self) -> int:
        with self._conns_lock:
            return sum(1 for c in self._conns if c.kind == "rtde" and not c.closed)

    # ------------------------------------------------------------------------------------------- I/O thread
    def _io_loop(self) -> None:
        assert self._sel is not None
        # Real time too, one below the tick thread: it takes the GIL and the connection locks the tick thread
        # needs, and a normal-priority holder preempted on a loaded machine stalled the ticks (priority inversion:
        # 107 ms without a servoL seen, the watchdog stopped the program while the client was on time).
        self._set_realtime_priority(offset=-1, record=False)
        while not self._stop.is_set():
            timeout = 0.05
            now = time.monotonic()
            with self._conns_lock:
                scripts = [c for c in self._conns if isinstance(c, ScriptConn) and c.deadline is not None]
            for c in scripts:
                if c.deadline is not None and now >= c.deadline:
                    self._program_received(c)
                elif c.deadline is not None:
                    timeout = min(timeout, max(0.0, c.deadline - now))
            try:
                events = self._sel.select(timeout)
            except (OSError, ValueError):
                if self._stop.is_set():
                    return
                continue
            for key, _ in events:
                data = key.data
                if data == "wake":
                    try:
                        self._wake_r.recv(4096)  # type: ignore[union-attr]
                    except OSError:
                        pass
                elif isinstance(data, tuple):
                    self._accept(key.fileobj, data[1])  # type: ignore[arg-type]
                else:
                    self._readable(data)

    def _accept(self, lsock: socket.socket, kind: str) -> None:
        try:
            sock, peer = lsock.accept()
        except (BlockingIOError, OSError):
            return
        if self.refusing(kind):
            try:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                sock.close()
            except OSError:
                pass
            return
        conn: Conn
        if kind == "rtde":
            conn = RTDEConn(sock, peer)
        elif kind == "dashboard":
            conn = DashboardConn(sock, peer)
            conn.send((dashboard.WELCOME + "\n").encode())
        else:
            conn = ScriptConn(sock, peer)
        with self._conns_lock:
            self._conns.add(conn)
        self.stats.connections += 1
        assert self._sel is not None
        self._sel.register(sock, selectors.EVENT_READ, conn)
        if self.verbose:
            self.log(f"{kind} connection from {peer[0]}:{peer[1]}")

    def _readable(self, conn: Conn) -> None:
        if isinstance(conn, RTDEConn):
            # The tick thread also drains RTDE inputs (see _tick); one reader at a time keeps the framing.
            with conn.read_lock:
                self._read_once(conn)
        else:
            self._read_once(conn)

    def _drain_rtde(self, conn: "RTDEConn") -> None:
        """Read every input already received on ``conn`` (tick thread, before the script's cycle)."""
        if not conn.read_lock.acquire(blocking=False):
            return  # the I/O thread is reading it right now
        try:
            for _ in range(64):
                if conn.closed or not self._read_once(conn):
                    break
        finally:
            conn.read_lock.release()

    def _read_once(self, conn: Conn) -> bool:
        """One recv and the requests it completes; False when nothing was there (or the connection ended)."""
        try:
            chunk = conn.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return False
        except OSError:
            chunk = b""
        if not chunk:
            if isinstance(conn, ScriptConn) and conn.inbuf:
                self._program_received(conn)
            self._close(conn, why="closed by the client")
            return False
        conn.inbuf += chunk
        try:
            if isinstance(conn, RTDEConn):
                self._rtde_messages(conn)
            elif isinstance(conn, DashboardConn):
                self._dashboard_lines(conn)
            elif isinstance(conn, ScriptConn):
                conn.deadline = time.monotonic() + QUIET_S
        except (protocol.ProtocolError, struct.error, ValueError, IndexError) as exc:
            self.log(f"{conn.kind} client {conn.peer[0]}:{conn.peer[1]}: bad request ({exc}); closing")
            self._close(conn, why="protocol error")
            return False
        return True

    def _close(self, conn: Conn, reset: bool = False, why: str = "") -> None:
        with self._conns_lock:
            known = conn in self._conns
            self._conns.discard(conn)
        if self._sel is not None:
            try:
                self._sel.unregister(conn.sock)
            except (KeyError, ValueError, OSError):
                pass
        if isinstance(conn, RTDEConn):
            with self.lock:
                for name in conn.owned_inputs:
                    if self._input_owners.get(name) is conn:
                        del self._input_owners[name]
        conn.close(reset=reset)
        if known:
            if reset:
                self.stats.dropped += 1
            if self.verbose or reset:
                self.log(f"{conn.kind} connection {conn.peer[0]}:{conn.peer[1]} {why}")

    # ---------------------------------------------------------------------------------------------- RTDE
    def _rtde_messages(self, conn: RTDEConn) -> None:
        buf = conn.inbuf
        while len(buf) >= protocol.HEADER_SIZE:
            size, msg_type = protocol.HEADER.unpack_from(buf)
            if size < protocol.HEADER_SIZE:
                raise protocol.ProtocolError(f"message size {size}")
            if len(buf) < size:
                return
            body = bytes(buf[protocol.HEADER_SIZE:size])
            del buf[:size]
            self._rtde_message(conn, msg_type, body)

    def _rtde_message(self, conn: RTDEConn, msg_type: int, body: bytes) -> None:
        P = protocol
        if msg_type == P.DATA_PACKAGE:
            recipe = conn.inputs.get(body[0]) if body else None
            if recipe is None or len(body) != recipe.struct.size:
                return  # the real controller ignores packages for unknown recipes
            fields = recipe.unpack(body)
            now = time.monotonic()
            with self.lock:
                self.registers.write(fields, now)
            return
        if msg_type == P.REQUEST_PROTOCOL_VERSION:
            version = struct.unpack(">H", body[:2])[0] if len(body) >= 2 else 0
            ok = version in (1, 2)
            if ok:
                conn.protocol_version = version
            conn.send(P.pack_message(msg_type, bytes([1 if ok else 0])))
        elif msg_type == P.GET_URCONTROL_VERSION:
            conn.send(P.pack_message(msg_type, struct.pack(">IIII", *P.CONTROLLER_VERSION)))
        elif msg_type == P.CONTROL_PACKAGE_SETUP_OUTPUTS:
            if conn.protocol_version >= 2:
                frequency = struct.unpack(">d", body[:8])[0]
                names = P.split_names(body[8:])
            else:
                frequency, names = 125.0, P.split_names(body)
            recipe = P.make_output_recipe(1, names, frequency)
            if recipe.valid:
                if not (0.0 < frequency <= self.rate_hz) or not math.isfinite(frequency):
                    recipe = P._invalid_recipe(names, recipe.types, frequency)
                    self.log(f"output setup at {frequency:g} Hz refused (1–{self.rate_hz:g} Hz)")
                else:
                    conn.getters = [self.getter(n) for n in names]
                    conn.output = recipe
                    conn.decimation = max(1, int(round(self.rate_hz / frequency)))
            else:
                missing = [n for n, t in zip(names, recipe.types) if t == P.NOT_FOUND]
                self.log(f"output setup: unknown names {missing} (NOT_FOUND)")
            conn.send(P.pack_message(msg_type, recipe.reply()))
        elif msg_type == P.CONTROL_PACKAGE_SETUP_INPUTS:
            names = P.split_names(body)
            with self.lock:
                in_use = {n for n in names if self._input_owners.get(n, conn) is not conn}
                recipe = P.make_input_recipe(len(conn.inputs) + 1, names, in_use)
                if recipe.valid:
                    conn.inputs[recipe.recipe_id] = recipe
                    for n in names:
                        self._input_owners[n] = conn
                        conn.owned_inputs.add(n)
            if not recipe.valid:
                bad = [f"{n} ({t})" for n, t in zip(names, recipe.types) if t in (P.NOT_FOUND, P.IN_USE)]
                self.log(f"input setup refused: {', '.join(bad)}")
            conn.send(P.pack_message(msg_type, recipe.reply()))
        elif msg_type == P.CONTROL_PACKAGE_START:
            ok = conn.output is not None or bool(conn.inputs)
            conn.started = ok
            if ok and self.wait_for_client:
                self.wait_for_client = False
                self.log("first RTDE client started: the simulator runs")
            conn.send(P.pack_message(msg_type, bytes([1 if ok else 0])))
        elif msg_type == P.CONTROL_PACKAGE_PAUSE:
            conn.started = False
            conn.send(P.pack_message(msg_type, bytes([1])))
        elif msg_type == P.TEXT_MESSAGE:
            pass
        else:
            self.log(f"RTDE message type {msg_type} not understood; ignored")

    # ------------------------------------------------------------------------------------ dashboard, script
    def _dashboard_lines(self, conn: DashboardConn) -> None:
        while b"\n" in conn.inbuf:
            line, _, rest = bytes(conn.inbuf).partition(b"\n")
            conn.inbuf[:] = rest
            request = line.decode("utf-8", errors="replace").strip("\r ")
            if not request:
                continue
            with self.lock:
                reply = dashboard.answer(request, self)
            conn.send((reply + "\n").encode())
            if self.verbose:
                self.log(f"dashboard: {request!r} → {reply!r}")
            if request.lower() in ("quit", "shutdown"):
                self._close(conn, why="quit")
                return

    def dashboard_stop(self) -> None:
        self.script.stop("dashboard stop")

    def dashboard_unlock_protective_stop(self) -> bool:
        fn = getattr(self.sim, "unlock_protective_stop", None)
        return bool(fn()) if fn is not None else False

    def _program_received(self, conn: ScriptConn) -> None:
        program = conn.inbuf.decode("utf-8", errors="replace")
        conn.inbuf.clear()
        conn.deadline = None
        kind = classify(program)
        with self.lock:
            if kind == "control":
                self.script.load(program, time.monotonic())
                if self.verbose:
                    self.log(f"control script received ({len(program.splitlines())} lines)")
            elif kind == "program":
                self.script.stop("replaced by another program (not interpreted by the stand-in)")
                self.log("a URScript program other than ur_rtde's control script was sent; it is not interpreted")
            else:
                self.log(f"URScript {kind} ignored: {program.strip()[:60]!r}")

    # ------------------------------------------------------------------------------------------ tick thread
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

    # ------------------------------------------------------------------------------- dashboard extensions
    def request_drop(self, refuse_s: float) -> None:
        """Drop every connection and refuse new ones for ``refuse_s`` s, done by the tick thread 20 ms from now,
        once the dashboard's answer has left on the connection it resets."""
        self._pending_drop = (time.monotonic() + 0.02, float(refuse_s))

    def dashboard_extension(self, request: str) -> str:
        """``fakeur …`` dashboard requests (:func:`control.robot.fake_ur.extension.fakeur_request`); lock held."""
        return fakeur_request(self, request)

    def getter(self, name: str) -> Callable[[], Any]:
        """A function returning the current value of RTDE output ``name`` (resolved once per recipe)."""
        return self.outputs.getter(name)

    # --------------------------------------------------------------------------------------- introspection
    @property
    def program_running(self) -> bool:
        return self.script.runtime_state == RUNTIME_PLAYING

    @property
    def program_paused(self) -> bool:
        return self.script.runtime_state == RUNTIME_PAUSED
