"""``control run --view`` in a process of its own: the viser server and all drawing run in a child process, so the
real-time loop never waits for them. Process, pipe and thread I/O; no math.

Why a process: in the loop's process the viser server's event loop and the drawing hold the GIL for milliseconds at
a time (serialising the path, the plot and the arm for the websocket), and the loop waits for it: with the view in
a thread, the loop's p99.9 period was 2–3× the view-off figure (benchmarks/closed_loop.py --view).

The loop's side costs one ``deque.append`` per period (:class:`control.view.feed.LiveFeed`). A forwarder thread in
the loop's process wakes at :data:`REFRESH_HZ`, drains the feed, converts only the samples worth drawing
(:func:`control.view.live.forwarded`: the newest and one per 0.1 s) and sends them down a pipe. The child draws
them (:class:`control.view.live.LiveDrawer`). A child that is slow or stalled by its browsers only fills the pipe;
the forwarder then drops what it cannot send (:attr:`LiveViewProcess.unsent`), and the loop never notices. The
child ignores Ctrl-C (the parent stops it) and exits when the parent's end of the pipe closes, so it cannot outlive
a killed ``control run``.
"""

from __future__ import annotations

import select
import signal
import socket
import subprocess
import sys
import threading
from multiprocessing.connection import Connection
from typing import Any

from control.errors import ViewUnavailable
from control.view.feed import LiveFeed

REFRESH_HZ = 30.0
"""How often the forwarder sends the newest samples to the view (Hz)."""
START_TIMEOUT_S = 60.0
"""How long the view's process may take to import viser and bind its port (s)."""


def _serve(conn: Connection) -> None:
    """The child: a :class:`ViewServer` and a :class:`LiveDrawer`, driven by messages from the parent (the first
    one carries the server's arguments)."""
    import os

    os.nice(10)  # below the loop's process: on a busy machine the scheduler runs the loop first
    from control.view.live import LiveDrawer
    from control.view.server import ViewServer

    try:
        payload, workspace_min, workspace_max, host, port, allow_remote = conn.recv()
        view = ViewServer(payload, workspace_min, workspace_max, host=host, port=port, allow_remote=allow_remote,
                          title="control run")
        drawer = LiveDrawer(view)
    except Exception as exc:  # noqa: BLE001 - reported to the parent as one line
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", view.url, view.port))
    try:
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError):  # the parent is gone
                break
            kind = msg[0]
            if kind == "samples":
                drawer.draw(*msg[1:])
            elif kind == "stop_message":
                drawer.show_stop(msg[1])
            elif kind == "wait":
                conn.send(("waited", view.wait_for_browser(msg[1])))
            elif kind == "status":
                conn.send(("status", drawer.drawn, drawer.panels.stop.value, view.clients()))
            elif kind == "quit":
                break
    finally:
        view.stop()


class LiveViewProcess:
    """The loop's end of the live view: :attr:`feed` for the loop, the child process that serves the page.

    Args:
        payload: the mock-up drawn (its CoM and principal axes).
        workspace_min, workspace_max: the workspace box (m, world).
        host, port, allow_remote: where the page is served (see :func:`control.view.server.check_view_address`).
    """

    def __init__(self, payload: Any, workspace_min: Any, workspace_max: Any, host: str, port: int,
                 allow_remote: bool) -> None:
        # A fresh interpreter (not a fork of a process that holds a robot connection, and not multiprocessing's
        # spawn, which would import the caller's main script again), talking over a socket pair.
        parent_sock, child_sock = socket.socketpair()
        # The child inherits a blocked SIGINT (kept across exec): a Ctrl-C meant for the run never reaches it, and a
        # Ctrl-C that arrives meanwhile is delivered to this process once unblocked.
        in_main = threading.current_thread() is threading.main_thread()
        if in_main:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            self._proc = subprocess.Popen([sys.executable, "-m", "control.view.live_process", str(child_sock.fileno())],
                                          pass_fds=(child_sock.fileno(),), stdin=subprocess.DEVNULL)
        finally:
            if in_main:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
            child_sock.close()
        self._conn = Connection(parent_sock.detach())
        self._conn.send((payload, workspace_min, workspace_max, host, port, allow_remote))
        if not self._conn.poll(START_TIMEOUT_S):
            self._kill()
            raise ViewUnavailable(f"the view's process did not start within {START_TIMEOUT_S:g} s")
        try:
            answer = self._conn.recv()
        except EOFError:
            self._kill()
            raise ViewUnavailable("the view's process ended before it served the page (its error is above)") from None
        if answer[0] != "ready":
            self._kill()
            raise ViewUnavailable(f"the view could not start: {answer[1]}")
        self.url: str = answer[1]
        self.port: int = int(answer[2])
        self.feed = LiveFeed()
        self.late = 0
        self.sent = 0
        self.unsent = 0  # messages dropped because the view's process was not reading
        self._last_kept_t: float | None = None
        self._stop_sent = False
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, name="control-view-forwarder", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------------------------------- forwarding
    def _run(self) -> None:
        period = 1.0 / REFRESH_HZ
        while not self._done.wait(period):
            self.forward()

    def forward(self) -> None:
        """Send what the loop queued since the last call (and the stop reason once there is one)."""
        from control.view.live import forwarded

        with self._lock:
            items = self.feed.drain()
            if items:
                self.late += sum(1 for item in items if item[5])
                kept, newest = forwarded(items, self._last_kept_t)
                if kept:
                    self._last_kept_t = kept[-1].t
                self._send(("samples", kept, newest, self.late, self.feed.dropped))
            if self.feed.stop_message is not None and not self._stop_sent:
                self._stop_sent = self._send(("stop_message", self.feed.stop_message))

    def _send(self, msg: tuple[Any, ...]) -> bool:
        """Send unless the view's process has stopped reading (its socket buffer full): then drop the message."""
        try:
            if not select.select([], [self._conn.fileno()], [], 0.0)[1]:
                self.unsent += 1
                return False
            self._conn.send(msg)
        except (OSError, ValueError):  # the view's process is gone: the run goes on without it
            return False
        self.sent += 1
        return True

    def _ask(self, msg: tuple[Any, ...], timeout_s: float) -> tuple[Any, ...] | None:
        with self._lock:
            if not self._send(msg):
                return None
            return self._conn.recv() if self._conn.poll(timeout_s) else None

    # ------------------------------------------------------------------------------------------- queries
    def wait_for_browser(self, seconds: float) -> bool:
        """Wait up to ``seconds`` until a browser has drawn the scene; True if one has."""
        answer = self._ask(("wait", float(seconds)), float(seconds) + 10.0)
        return bool(answer and answer[1])

    def status(self) -> tuple[int, str, int] | None:
        """``(frames drawn, the stop field's text, browsers connected)`` as the view's process sees them."""
        answer = self._ask(("status",), 10.0)
        return None if answer is None else (int(answer[1]), str(answer[2]), int(answer[3]))

    # ------------------------------------------------------------------------------------------- ending
    def close(self) -> None:
        """Stop forwarding after a last send (the stop reason included); the page stays up until :meth:`stop`."""
        self._done.set()
        self._thread.join(timeout=2.0)
        self.forward()

    def stop(self) -> None:
        """Close the page: the view's process ends (killed if it does not within 5 s)."""
        self.close()
        with self._lock:
            self._send(("quit",))
            self._conn.close()
        try:
            self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._kill()

    def _kill(self) -> None:
        self._proc.kill()
        self._proc.wait(timeout=5.0)


def open_live_view(payload: Any, workspace_min: Any, workspace_max: Any, host: str, port: int,
                   allow_remote: bool) -> LiveViewProcess:
    """Serve the live view from its own process; the loop writes into ``.feed``."""
    return LiveViewProcess(payload, workspace_min, workspace_max, host, port, allow_remote)


if __name__ == "__main__":  # the view's process: python -m control.view.live_process FD
    _serve(Connection(int(sys.argv[1])))
