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
does. The tick thread's cycle is :mod:`control.robot.fake_ur.tick`; the answers to complete requests on the three
ports are :mod:`control.robot.fake_ur.requests`; the RTDE outputs are :mod:`control.robot.fake_ur.outputs`; the
``fakeur …`` dashboard extension is :mod:`control.robot.fake_ur.extension`.

Use it as a context manager::

    with FakeUR(load_scenario()) as ur:          # binds 127.0.0.1 and starts ticking
        rx = rtde_receive.RTDEReceiveInterface("127.0.0.1")
"""

from __future__ import annotations

import collections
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
from control.robot.fake_ur.requests import PortRequests
from control.robot.fake_ur.registers import RUNTIME_PAUSED, RUNTIME_PLAYING, ControlScript, Registers
from control.robot.fake_ur.script import QUIET_S
from control.robot.fake_ur.tick import RESYNC_S, TickThread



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


class FakeUR(TickThread):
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
        self.requests = PortRequests(self)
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
                    self.requests.program_received(c)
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
                self.requests.program_received(conn)
            self._close(conn, why="closed by the client")
            return False
        conn.inbuf += chunk
        try:
            if isinstance(conn, RTDEConn):
                self.requests.rtde_messages(conn)
            elif isinstance(conn, DashboardConn) and not self.requests.dashboard_lines(conn):
                self._close(conn, why="quit")
                return False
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
            self.requests.release_inputs(conn)
        conn.close(reset=reset)
        if known:
            if reset:
                self.stats.dropped += 1
            if self.verbose or reset:
                self.log(f"{conn.kind} connection {conn.peer[0]}:{conn.peer[1]} {why}")

    # ------------------------------------------------------------------------------------ dashboard hooks
    def dashboard_stop(self) -> None:
        self.script.stop("dashboard stop")

    def dashboard_unlock_protective_stop(self) -> bool:
        fn = getattr(self.sim, "unlock_protective_stop", None)
        return bool(fn()) if fn is not None else False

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
