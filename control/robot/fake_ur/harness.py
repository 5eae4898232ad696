"""Run the stand-in for tests and benchmarks: in a subprocess (for ur_rtde clients in this process) or in-process.

Why two ways: ur_rtde's Python constructors hold the GIL while they wait for the controller's answers, so an
``RTDEControlInterface`` built in the same process as an in-process :class:`FakeUR` would deadlock. Use

* :class:`FakeURProcess` when this process talks ur_rtde (the tests of the receive and control interfaces);
* :class:`control.robot.fake_ur.server.FakeUR` directly when the clients are other processes (CLI end-to-end runs),
  which also gives direct access to the simulator.

Both always clean up: the context managers stop the server even when the body raises, and return only once the
fixed ports can be bound again.
"""

from __future__ import annotations

import json
import os
import selectors
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

from control.robot.fake_ur.server import DEFAULT_PORTS, Ports

READY_LINE = "fake-ur ready"
"""Printed (and flushed) by ``control fake-ur`` on stdout once the three ports listen: what
:class:`FakeURProcess` (any supervising process) waits for."""



def _die_with_parent() -> None:
    """In the child, before exec: SIGTERM when the parent dies, so a crashed test run never leaves a stand-in
    holding the fixed ports (Linux ``PR_SET_PDEATHSIG``)."""
    import ctypes

    PR_SET_PDEATHSIG = 1
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:  # pragma: no cover - not glibc
        pass


def ports_free(host: str = "127.0.0.1", ports: Ports = DEFAULT_PORTS) -> bool:
    """True when all three ports can be bound on ``host`` (nobody listens on them)."""
    for port in (ports.rtde, ports.dashboard, ports.script):
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError:
            return False
        finally:
            sock.close()
    return True


def wait_ports_free(host: str = "127.0.0.1", ports: Ports = DEFAULT_PORTS, timeout: float = 10.0) -> bool:
    """Wait until :func:`ports_free` (another stand-in finishing); False on timeout."""
    deadline = time.monotonic() + timeout
    while not ports_free(host, ports):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def dashboard_request(request: str, host: str = "127.0.0.1", port: int = DEFAULT_PORTS.dashboard,
                      timeout: float = 5.0) -> str:
    """Send one dashboard line and return the answer line (without the newline)."""
    with socket.create_connection((host, port), timeout=timeout) as sock:
        reader = sock.makefile("rb")
        reader.readline()  # welcome
        sock.sendall((request.strip() + "\n").encode())
        line = reader.readline()
        reader.close()
    if not line:
        raise ConnectionError(f"the dashboard at {host}:{port} closed without answering {request!r}")
    return line.decode("utf-8", errors="replace").rstrip("\r\n")


def fakeur_json(verb: str, host: str = "127.0.0.1") -> dict[str, Any]:
    """A ``fakeur`` dashboard extension answering JSON (``state``, ``truth``, ``stats``)."""
    answer: dict[str, Any] = json.loads(dashboard_request(f"fakeur {verb}", host))
    return answer


class FakeURProcess:
    """``control fake-ur`` as a child process, started and stopped by a context manager.

    Args:
        scenario: path of a scenario YAML (``None``: the default scenario).
        rate_hz: controller rate.
        extra_args: more command-line arguments.
        startup_timeout: seconds to wait for the ready line.
    """

    def __init__(self, scenario: str | Path | None = None, rate_hz: float = 500.0, host: str = "127.0.0.1",
                 extra_args: Sequence[str] = (), startup_timeout: float = 30.0) -> None:
        self.scenario = scenario
        self.rate_hz = rate_hz
        self.host = host
        self.extra_args = list(extra_args)
        self.startup_timeout = startup_timeout
        self.proc: subprocess.Popen[bytes] | None = None
        self._log = tempfile.NamedTemporaryFile(prefix="fake-ur-", suffix=".log", delete=False)
        self.log_path = Path(self._log.name)

    def command(self) -> list[str]:
        cmd = [sys.executable, "-m", "control.cli", "fake-ur", "--host", self.host, "--rate", f"{self.rate_hz:g}"]
        if self.scenario is not None:
            cmd += ["--scenario", str(self.scenario)]
        return cmd + self.extra_args

    def start(self) -> "FakeURProcess":
        if not wait_ports_free(self.host):
            raise RuntimeError("the RTDE/dashboard/script ports on 127.0.0.1 are taken (another fake-ur or "
                               "controller is running); loopback tests must run one at a time")
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(self.command(), stdout=subprocess.PIPE, stderr=self._log, env=env,
                                     preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
        assert self.proc.stdout is not None
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        deadline = time.monotonic() + self.startup_timeout
        buf = b""
        try:
            while READY_LINE.encode() not in buf:
                left = deadline - time.monotonic()
                if left <= 0 or self.proc.poll() is not None:
                    self.stop()
                    raise RuntimeError(f"control fake-ur did not start: {self.log_text()[-2000:]}")
                if sel.select(min(left, 0.2)):
                    chunk = os.read(self.proc.stdout.fileno(), 4096)
                    if not chunk:
                        continue
                    buf += chunk
        finally:
            sel.close()
        return self

    def stop(self) -> int | None:
        """SIGTERM, then SIGKILL after 10 s; waits for the ports to be free. Returns the exit code."""
        proc, self.proc = self.proc, None
        code = None
        if proc is not None:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=10.0)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout=5.0)
            code = proc.returncode
            if proc.stdout is not None:
                proc.stdout.close()
        self._log.flush()
        wait_ports_free(self.host, timeout=10.0)
        return code

    def log_text(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def dashboard(self, request: str) -> str:
        return dashboard_request(request, self.host)

    def state(self) -> dict[str, Any]:
        return fakeur_json("state", self.host)

    def stats(self) -> dict[str, Any]:
        return fakeur_json("stats", self.host)

    def __enter__(self) -> "FakeURProcess":
        return self.start()

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        self.stop()
        self._log.close()
        if exc_type is None:  # keep the stand-in's log only when something went wrong
            self.log_path.unlink(missing_ok=True)
        else:
            print(f"fake-ur log kept: {self.log_path}", file=sys.stderr)
