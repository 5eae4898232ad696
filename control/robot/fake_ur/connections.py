"""The fake UR controller's sockets (does I/O): the three ports, the loopback-only bind check, the listening
socket, and one accepted connection per client with a buffered, non-blocking writer (a client that lets
:data:`MAX_BACKLOG_BYTES` pile up is dropped, as the real controller drops one that stops reading).
"""

from __future__ import annotations

import collections
import ipaddress
import socket
import struct
import threading
from dataclasses import dataclass
from typing import Any, Callable, Deque

from control.robot.fake_ur.protocol import Recipe

RTDE_PORT, DASHBOARD_PORT, SCRIPT_PORT = 30004, 29999, 30003
MAX_BACKLOG_BYTES = 1 << 20
"""A client that lets this much output pile up (≈ 2 s of the receive interface's stream) is dropped."""


@dataclass(frozen=True)
class Ports:
    rtde: int = RTDE_PORT
    dashboard: int = DASHBOARD_PORT
    script: int = SCRIPT_PORT


DEFAULT_PORTS = Ports()


class FakeURError(RuntimeError):
    """The stand-in cannot start (address refused, port taken). The message says how to fix it."""


def check_bind_address(host: str, allow_remote: bool = False) -> str:
    """``host`` as an IP address to bind; anything but loopback needs ``allow_remote``."""
    addr = "127.0.0.1" if host == "localhost" else host
    try:
        ip = ipaddress.ip_address(addr)
    except ValueError:
        raise FakeURError(f"--host {host!r} is not an IP address (give 127.0.0.1 or another numeric address)") from None
    if not ip.is_loopback and not allow_remote:
        raise FakeURError(f"refusing to serve a robot controller on {host}, which is not a loopback address: anyone "
                          "on that network could drive it (pass --allow-remote if that is really what you want)")
    if ip.version != 4:
        raise FakeURError(f"--host {host!r}: ur_rtde connects over IPv4; give an IPv4 address")
    return addr


def listen(host: str, port: int) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise FakeURError(f"cannot listen on {host}:{port} ({exc.strerror}); is another controller (or fake-ur) "
                          "already running on this address?") from None
    sock.listen(8)
    sock.setblocking(False)
    return sock


class Conn:
    """One accepted connection with a buffered, non-blocking writer (thread-safe)."""

    kind = "conn"

    def __init__(self, sock: socket.socket, peer: Any) -> None:
        self.sock = sock
        self.peer = peer
        self.inbuf = bytearray()
        self._out = bytearray()
        self._send_lock = threading.Lock()
        self.closed = False
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def send(self, data: bytes) -> bool:
        """Queue and try to write; False when the connection is (now) unusable."""
        with self._send_lock:
            if self.closed:
                return False
            self._out += data
            return self._flush_locked()

    def flush(self) -> bool:
        with self._send_lock:
            return False if self.closed else self._flush_locked()

    def _flush_locked(self) -> bool:
        while self._out:
            try:
                n = self.sock.send(self._out)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self.closed = True
                return False
            del self._out[:n]
        if len(self._out) > MAX_BACKLOG_BYTES:
            self.closed = True
            return False
        return True

    @property
    def pending(self) -> int:
        return len(self._out)

    def close(self, reset: bool = False) -> None:
        with self._send_lock:
            self.closed = True
            try:
                if reset:  # RST, as when a cable is pulled and the stack gives up: the peer sees an error at once
                    self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                self.sock.close()
            except OSError:
                pass


class RTDEConn(Conn):
    kind = "rtde"

    def __init__(self, sock: socket.socket, peer: Any) -> None:
        super().__init__(sock, peer)
        self.protocol_version = 1
        self.output: Recipe | None = None
        self.getters: list[Callable[[], Any]] = []
        self.decimation = 1
        self.inputs: dict[int, Recipe] = {}
        self.started = False
        self.owned_inputs: set[str] = set()
        self.delayed: Deque[tuple[float, bytes]] = collections.deque()
        self.packets_sent = 0
        self.read_lock = threading.Lock()


class DashboardConn(Conn):
    kind = "dashboard"


class ScriptConn(Conn):
    kind = "script"

    def __init__(self, sock: socket.socket, peer: Any) -> None:
        super().__init__(sock, peer)
        self.deadline: float | None = None
