"""Ctrl-C and SIGTERM for every command: one exception, and a shield that keeps a stop from being cut short.

Standard library only, so the CLIs can install the handlers before their heavy imports (numpy, pinocchio,
casadi take about a second): a signal at any moment of a command then ends it with one line and exit 130, never
a traceback or the silent 143 of an unhandled SIGTERM. No I/O (:func:`resurface` only holds back CasADi's
warning about the interrupt from stderr).

The rule for motion: the first signal interrupts (:class:`Interrupted`, a ``KeyboardInterrupt``); from that
moment, and inside :func:`shield` (the controlled stop: ``servo_stop``, closing the log), further signals are
only counted. A second Ctrl-C therefore can never skip ``servo_stop`` or leave a sidecar at ``recording``.
A loop that polls a stop flag instead (``control run``) uses :func:`shielded` to ignore signals while it stops.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from types import FrameType
from typing import Callable, Iterator, TextIO, TypeVar

T = TypeVar("T")

SIGNAL_REASONS: dict[int, tuple[str, str]] = {
    signal.SIGINT: ("interrupted", "interrupted by Ctrl-C (SIGINT)"),
    signal.SIGTERM: ("terminated", "terminated by SIGTERM"),
}
"""Per handled signal: (stop code, reason for the user and the sidecar)."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM. ``code`` is ``interrupted`` or ``terminated``; ``str()`` is the reason."""

    def __init__(self, code: str = "interrupted", reason: str = "interrupted by Ctrl-C (SIGINT)") -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason


_MARK = "_ur_floating_signal_handler"


class _State:
    """Process-wide: whether signals are held off, and how many arrived meanwhile."""

    depth = 0  # >0: inside shield(), or after the first interrupt
    ignored = 0
    raised: Interrupted | None = None  # the first interrupt of this command, for resurface()


def shielded() -> bool:
    """True while signals must not interrupt (a stop in progress)."""
    return _State.depth > 0


def ignored_signals() -> int:
    """How many signals arrived while shielded (reported, never acted upon)."""
    return _State.ignored


def note_ignored() -> None:
    """Count a signal that arrived while shielded (for handlers of their own, like ``control run``'s)."""
    _State.ignored += 1


def interrupt(signum: int) -> None:
    """Raise :class:`Interrupted` for ``signum`` and hold off every further signal (a handler's body).

    The shield goes up before the raise, so a second signal 1 ms later finds it up, whatever code the first
    one's exception is unwinding through, and it stays up until the command has ended (the user asked it to
    stop; a third Ctrl-C has nothing left to add). :func:`restore` by the outermost installer lowers it."""
    if _State.depth > 0:
        _State.ignored += 1
        return
    _State.depth = 1
    code, reason = SIGNAL_REASONS.get(signum, ("interrupted", f"interrupted by signal {signum}"))
    _State.raised = Interrupted(code, reason)
    raise _State.raised


class _WithoutInterruptWarning:
    """A stderr that, once a signal has interrupted the call, drops what the call still writes: CasADi's warning
    about the exception it caught (``WARNING("KeyboardInterruptException")``, written a few characters at a time)."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        if _State.raised is not None:
            return len(text)
        return self._stream.write(text)

    def __getattr__(self, name: str) -> object:
        return getattr(self._stream, name)


def resurface(call: Callable[..., T], /, *args: object, **kwargs: object) -> T:
    """``call(*args, **kwargs)``, raising again an interrupt that the call swallowed.

    For C libraries that run Python's signal handlers and catch what they raise: CasADi's ``nlpsol`` logs
    ``KeyboardInterruptException`` and returns with status ``NonIpopt_Exception_Thrown``, so a Ctrl-C or SIGTERM
    during a 40 s excitation design would otherwise be lost and the command would finish with exit 0."""
    before = _State.raised
    if before is not None:
        # An interrupt was raised and this command is still running: something between then and now caught it
        # (a library that swallows what a signal handler raises). Do not start another long call: raise it again.
        raise before
    _State.raised = None
    stderr = sys.stderr
    sys.stderr = _WithoutInterruptWarning(stderr)  # the one line the command prints is the interrupt's own
    try:
        result = call(*args, **kwargs)
    finally:
        sys.stderr = stderr
        swallowed, _State.raised = _State.raised, _State.raised or before
    if swallowed is not None:
        raise swallowed
    return result


REDELIVER_S = 0.02
"""Delay before a signal that arrived during an import is delivered again (s)."""


def _importing(frame: FrameType | None) -> bool:
    """Whether the interrupted code runs inside an ``import`` statement."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _handler(signum: int, frame: FrameType | None) -> None:
    if _State.depth == 0 and _importing(frame):
        # An exception raised inside an import can come out as something else (numpy's C code turns it into an
        # ImportError, a traceback): deliver the signal again in a moment, once the import is over.
        timer = threading.Timer(REDELIVER_S, os.kill, (os.getpid(), signum))
        timer.daemon = True
        timer.start()
        return
    interrupt(signum)


def pending() -> Interrupted | None:
    """The interrupt raised in this command that nothing has acted on yet, if any (:func:`run_cli` checks it when
    a command returns: a signal swallowed on the way still ends the command with exit 130)."""
    return _State.raised


def acknowledge() -> None:
    """The interrupt was the command's expected end (``control view``: serve until Ctrl-C), not a stop: forget it
    (the shield stays up)."""
    _State.raised = None


def reset() -> None:
    """Lower the shield and forget the count (a new command starts)."""
    _State.depth = 0
    _State.ignored = 0
    _State.raised = None


def hold() -> None:
    """Raise the shield for good (a command that has finished and is about to exit).

    In the main thread the two signals are also ignored at the OS level from here on: the interpreter's own
    shutdown puts the default handlers back before it exits, and a late second Ctrl-C would then kill the process
    (exit −2 instead of the 130 already decided), after every file was closed but against the promise."""
    _State.depth = max(_State.depth, 1)
    if threading.current_thread() is threading.main_thread():
        for sig in SIGNAL_REASONS:
            signal.signal(sig, signal.SIG_IGN)


@contextlib.contextmanager
def shield() -> Iterator[None]:
    """Signals only counted inside (the controlled stop); on leaving, the shield is as it was before, unless a
    signal was counted inside: the user asked to stop while the command stopped, so, as after a first interrupt,
    the shield stays up to the command's end (its release and last lines are not cut short, its exit is the one
    decided) and :func:`stop_was_asked` tells a next motion not to start."""
    _State.depth += 1
    before = _State.ignored
    try:
        yield
    finally:
        _State.depth -= 1
        if _State.ignored > before:
            _State.depth = max(_State.depth, 1)


def stop_was_asked() -> Interrupted | None:
    """The interrupt for a signal counted during an earlier stop of this command (a next sweep must not start),
    or ``None``."""
    if _State.ignored == 0:
        return None
    return _State.raised or Interrupted("interrupted", "interrupted by Ctrl-C or SIGTERM during the previous stop")


def install(handler: Callable[[int, FrameType | None], None] | None = None) -> dict[int, object]:
    """Install ``handler`` (default: :func:`interrupt`) for SIGINT and SIGTERM; returns the previous handlers.
    Main thread only (elsewhere signals cannot be handled): returns ``{}`` there."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    chosen = handler or _handler
    setattr(getattr(chosen, "__func__", chosen), _MARK, True)  # so restore() can tell ours from the caller's
    return {sig: signal.signal(sig, chosen) for sig in SIGNAL_REASONS}


def restore(previous: dict[int, object]) -> None:
    """Put back what :func:`install` returned. The outermost installer (whose predecessor is not one of ours)
    also lowers the shield: what comes after (a test, ``control demo``'s next stage) starts afresh."""
    for sig, handler in previous.items():
        signal.signal(sig, handler)  # type: ignore[arg-type]
    if previous and not getattr(previous.get(signal.SIGINT), _MARK, False):
        reset()


@contextlib.contextmanager
def handlers(handler: Callable[[int, FrameType | None], None] | None = None) -> Iterator[None]:
    """:func:`install` for the duration of a block (in-process callers and tests get the same behaviour as the
    CLIs)."""
    previous = install(handler)
    try:
        yield
    finally:
        restore(previous)
