"""``control run --view`` in a process of its own: the viser server, the reading of the loop's samples and all
drawing run in a child process, so the real-time loop never waits for them. Process and socket I/O; no math.

Why a process: in the loop's process the viser server's event loop and the drawing hold the GIL for milliseconds at
a time (serialising the path, the plot and the arm for the websocket), and the loop waits for it: with the view in
a thread, the loop's p99.9 period grows to a multiple of the view-off figure (benchmarks/closed_loop.py --view). A forwarding
thread left in the loop's process cost it the same kind of tail at 500 Hz, so there is none: the loop writes each
period into a :class:`control.view.feed.SampleRing` (a file mapping both processes share) and the child reads it
at :data:`REFRESH_HZ`. A slow or stalled child, or browser, only makes the child skip records.

The socket pair carries the start-up arguments and the few requests (wait for a browser, status, the stop
reason, quit). The child runs at nice 10 unless the loop may run at real-time priority, ignores Ctrl-C (the parent stops it) and exits when the parent's end of
the socket closes, so it cannot outlive a killed ``control run``.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from typing import Any

from control.child_process import start_child
from control.errors import ViewUnavailable
from control.view.feed import SampleRing

REFRESH_HZ = 30.0
"""How often the view's process reads the ring and redraws (Hz)."""
START_TIMEOUT_S = 60.0
"""How long the view's process may take to import viser and bind its port (s)."""


def _serve(conn: Connection) -> None:
    """The child: a :class:`ViewServer` and a :class:`LiveDrawer` fed from the ring, and the parent's requests
    (the first message carries the server's arguments and the ring's file descriptor)."""
    import os

    from control.robot.priority import realtime_permitted

    # A loop that may run at real-time priority is ahead of this process whatever its niceness; one that may not
    # (no CAP_SYS_NICE) competes with it, so the view then steps back. Niced while the loop is real-time, the view
    # would only lose to the browser that draws it (and show a run in a handful of frames).
    if not realtime_permitted():
        os.nice(10)
    from control.view.live import LiveDrawer, kept_samples
    from control.view.server import ViewServer

    try:
        payload, workspace_min, workspace_max, host, port, allow_remote, ring_fd, capacity = conn.recv()
        ring = SampleRing(capacity, fd=ring_fd)
        view = ViewServer(payload, workspace_min, workspace_max, host=host, port=port, allow_remote=allow_remote,
                          title="control run")
        drawer = LiveDrawer(view)
    except Exception as exc:  # noqa: BLE001 - reported to the parent as one line
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", view.url, view.port))
    state = {"since": 0, "late": 0, "dropped": 0, "last_kept_t": None}

    def refresh() -> None:
        records, state["since"], lost = ring.read_new(state["since"])
        state["dropped"] += lost
        if len(records):
            state["late"] += int(records[:, -2].sum())  # the overrun flags
            kept, newest = kept_samples(records, state["last_kept_t"])
            if kept:
                state["last_kept_t"] = kept[-1].t
            if newest is not None:
                drawer.draw(kept, newest, state["late"], state["dropped"])

    period = 1.0 / REFRESH_HZ
    next_draw = time.monotonic()
    try:
        while True:
            try:
                if conn.poll(max(0.0, next_draw - time.monotonic())):
                    msg = conn.recv()
                    kind = msg[0]
                    if kind == "quit":
                        break
                    if kind == "stop_message":
                        refresh()  # the last periods first, then why the loop stopped
                        drawer.show_stop(msg[1])
                    elif kind == "wait":
                        conn.send(("waited", view.wait_for_browser(msg[1])))
                    elif kind == "status":
                        refresh()
                        conn.send(("status", drawer.drawn, drawer.panels.stop.value, view.clients(), state["since"]))
                    continue
            except (EOFError, OSError):  # the parent is gone
                break
            next_draw = time.monotonic() + period
            refresh()
    finally:
        view.stop()
        ring.close()


class LiveViewProcess:
    """The loop's end of the live view: :attr:`feed` (the ring the loop writes), the child process that serves
    the page.

    Args:
        payload: the mock-up drawn (its CoM and principal axes).
        workspace_min, workspace_max: the workspace box (m, world).
        host, port, allow_remote: where the page is served (see :func:`control.view.server.check_view_address`).
    """

    def __init__(self, payload: Any, workspace_min: Any, workspace_max: Any, host: str, port: int,
                 allow_remote: bool) -> None:
        self.feed = SampleRing()
        self._proc, self._conn = start_child("control.view.live_process", (self.feed.fd,))
        self._lock = threading.Lock()
        self._stop_sent = False
        self._conn.send((payload, workspace_min, workspace_max, host, port, allow_remote, self.feed.fd,
                         self.feed.capacity))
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

    def _ask(self, msg: tuple[Any, ...], timeout_s: float | None) -> tuple[Any, ...] | None:
        with self._lock:
            try:
                self._conn.send(msg)
                if timeout_s is None:
                    return None
                return self._conn.recv() if self._conn.poll(timeout_s) else None
            except (OSError, ValueError, EOFError):  # the view's process is gone: the run goes on without it
                return None

    def wait_for_browser(self, seconds: float) -> bool:
        """Wait up to ``seconds`` until a browser has drawn the scene; True if one has."""
        answer = self._ask(("wait", float(seconds)), float(seconds) + 10.0)
        return bool(answer and answer[1])

    def status(self) -> tuple[int, str, int, int] | None:
        """``(frames drawn, the stop field's text, browsers connected, records read)`` as the view's process sees
        them."""
        answer = self._ask(("status",), 10.0)
        return None if answer is None else (int(answer[1]), str(answer[2]), int(answer[3]), int(answer[4]))

    def close(self) -> None:
        """Show the stop reason (once the loop has given one, :meth:`SampleRing.finish`); the page stays up until
        :meth:`stop`."""
        if self.feed.stop_message is not None and not self._stop_sent:
            self._ask(("stop_message", self.feed.stop_message), None)
            self._stop_sent = True

    def stop(self) -> None:
        """Close the page: the view's process ends (killed if it does not within 5 s)."""
        self.close()
        self._ask(("quit",), None)
        with self._lock:
            self._conn.close()
        try:
            self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._kill()
        self.feed.close()

    def _kill(self) -> None:
        self._proc.kill()
        self._proc.wait(timeout=5.0)
        self.feed.close()


def open_live_view(payload: Any, workspace_min: Any, workspace_max: Any, host: str, port: int,
                   allow_remote: bool) -> LiveViewProcess:
    """Serve the live view from its own process; the loop writes into ``.feed``."""
    return LiveViewProcess(payload, workspace_min, workspace_max, host, port, allow_remote)


if __name__ == "__main__":  # the view's process: python -m control.view.live_process FD
    _serve(Connection(int(sys.argv[1])))
