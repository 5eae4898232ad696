"""ur_rtde's blocking calls under a deadline, with the main thread free to act on Ctrl-C and SIGTERM (threads, fd 2).

Why: ur_rtde's non-real-time commands (``moveJ``, ``setPayload``, ``zeroFtSensor``, ``servoStop``,
``stopScript``) wait inside C++ until the control script signals "done", and that wait has no end while the
controller's data stream is frozen (measured on ``control fake-ur`` after ``fakeur freeze``: ``servoStop`` returned
only at the thaw, 20–50 s later). Python runs signal handlers in the main thread between bytecodes only, so a main
thread inside that C++ wait ignores Ctrl-C and SIGTERM. These calls release the GIL (measured: a Python thread
kept running during a 2 s ``servoStop``), so :func:`call_watched` runs each one in a daemon thread while the main
thread waits in slices of one control period, watching the data's freshness and the signals; a call whose data went
stale is left behind (:func:`abandoned_calls`), and the command ends without it.

ur_rtde also writes its own messages (``connect: Connection refused``, ``RTDE control script is not running!``)
to the process's fd 2, before and between the command's own lines. :class:`NativeStderr` points fd 2 at a
temporary file while connected and keeps the text for the log's sidecar.

I/O: threads and file descriptors only (no network of its own).
"""

from __future__ import annotations

import io
import os
import sys
import tempfile
import threading
import time
from typing import Any, Callable

_ABANDONED: list[str] = []
"""Calls left running in their thread (process-wide): the process must then end without waiting for them."""


_RETIRED: list[object] = []
"""Disconnected ur_rtde interfaces, kept: their destructors hold the GIL for 0.5 s each (measured, ur_rtde 1.6.5),
in which no signal handler runs."""


def abandoned_calls() -> list[str]:
    """The ur_rtde calls given up on in this process, oldest first."""
    return list(_ABANDONED)


def retire(*interfaces: object) -> None:
    """Keep disconnected interfaces alive to the end of the process (see :data:`_RETIRED`)."""
    _RETIRED.extend(i for i in interfaces if i is not None)


def exit_hard() -> bool:
    """Whether the process should end with ``os._exit`` once its logs are closed (``control.cli.common.run_cli``):
    a call still waits in its thread (interpreter shutdown would wait for it or unwind through it), or retired
    interfaces would spend their destructors' seconds at shutdown."""
    return bool(_ABANDONED or _RETIRED)


def wait_all(calls: list["Call"], max_s: float) -> None:
    """Wait up to ``max_s`` (s) for ``calls`` running side by side; those still running are abandoned."""
    deadline = time.monotonic() + max_s
    for call in calls:
        call.done.wait(max(0.0, deadline - time.monotonic()))
        call.abandon()


class Call:
    """One ur_rtde call in its own daemon thread: :attr:`done` once it returned or raised."""

    def __init__(self, what: str, fn: Callable[..., Any], args: tuple[Any, ...]) -> None:
        self.what = what
        self.done = threading.Event()
        self.result: Any = None
        self.error: BaseException | None = None
        self.started = time.monotonic()
        self._thread = threading.Thread(target=self._run, args=(fn, args), name=f"ur_rtde {what}", daemon=True)
        self._thread.start()

    def _run(self, fn: Callable[..., Any], args: tuple[Any, ...]) -> None:
        try:
            self.result = fn(*args)
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting thread
            self.error = exc
        finally:
            self.done.set()

    def abandon(self) -> None:
        if not self.done.is_set():
            _ABANDONED.append(self.what)


def call_watched(what: str, fn: Callable[..., Any], args: tuple[Any, ...], *, slice_s: float,
                 stale: Callable[[], str | None], max_s: float | None = None,
                 register: Callable[[Call], None] | None = None) -> tuple[Call, str | None]:
    """Run ``fn(*args)`` in a thread and wait for it in slices of ``slice_s`` (s) with the main thread in Python.

    Returns ``(call, None)`` when it returned (its :attr:`Call.result`; an exception it raised is raised here),
    or ``(call, why)`` when it was given up: ``stale()`` said the data stopped (its sentence), or ``max_s`` passed.
    A signal's handler raising during the wait propagates at once (the call is then marked abandoned when it is
    still running; the caller decides what else to send). ``register`` gets the call as soon as it started."""
    call = Call(what, fn, args)
    if register is not None:
        register(call)
    try:
        while not call.done.wait(slice_s):
            why = stale()
            if why is None and max_s is not None and time.monotonic() - call.started > max_s:
                why = f"no answer within {max_s:g} s"
            if why is not None:
                call.abandon()
                return call, why
    except BaseException:
        call.abandon()
        raise
    if call.error is not None:
        raise call.error
    return call, None


class NativeStderr:
    """While connected, fd 2 points at a temporary file and C++ writes there (ur_rtde's receive threads print at
    any moment: ``RTDEReceiveInterface boost system Exception: Connection reset``); Python's ``sys.stderr``, when
    it is the process's fd 2, is moved to a copy of the original descriptor, so the command's own lines still reach
    the terminal and come first. :meth:`lines` is what C++ wrote so far."""

    def __init__(self) -> None:
        self._saved: int | None = None
        self._sink: Any = None
        self._python: Any = None

    def start(self) -> None:
        if self._saved is not None:
            return
        try:
            sys.stderr.flush()
            python_is_fd2 = sys.stderr.fileno() == 2
        except (OSError, ValueError, AttributeError):  # a captured or closed stream: fd 2 is not Python's
            python_is_fd2 = False
        self._sink = tempfile.TemporaryFile()
        self._saved = saved = os.dup(2)  # recorded before fd 2 moves, so stop() can always put it back
        os.dup2(self._sink.fileno(), 2)
        if python_is_fd2:
            self._python = sys.stderr
            sys.stderr = io.TextIOWrapper(io.FileIO(os.dup(saved), "w"), encoding=sys.stderr.encoding,
                                          errors="backslashreplace", line_buffering=True, write_through=True)

    def stop(self) -> None:
        """Put fd 2 and ``sys.stderr`` back (idempotent); :meth:`lines` keeps what was captured."""
        if self._saved is None:
            return
        if self._python is not None:
            try:
                sys.stderr.flush()
            except (OSError, ValueError):
                pass
            replaced, sys.stderr, self._python = sys.stderr, self._python, None
            replaced.close()
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._saved = None

    def lines(self) -> list[str]:
        if self._sink is None:
            return []
        self._sink.seek(0)
        text = self._sink.read().decode("utf-8", errors="replace")
        self._sink.seek(0, os.SEEK_END)
        return [line.strip() for line in text.splitlines() if line.strip()]
