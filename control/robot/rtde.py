"""A real UR10e (or the loopback stand-in ``control fake-ur``) through ur_rtde: a thin adapter (network I/O).

One :meth:`RTDERobot.state` is one controller cycle. ur_rtde's receive thread applies a data package as a whole,
but each getter is a separate call, so a package landing between two getters would mix cycles (pose of one, wrench
of the next). The state is read twice between two reads of ``timestamp`` and read again unless all agree
(measured at load 12: 4 of 1500 states torn with the timestamps alone, as ur_rtde writes a package field by field).

Deadlines on what it receives: before ur_rtde connects, :func:`control.robot.rtde_probe.probe` checks that the
controller answers, is not driven by another client and streams advancing data; every command that waits for the
control script runs under :func:`control.robot.rtde_calls.call_watched`, given up once the data has not advanced
for :func:`~control.robot.interface.stale_limit_s` (6 periods, at least 40 ms); a stop that could not be confirmed
that way is sent again as the dashboard's ``stop`` (port 29999), which ends the control script and so the motion. ur_rtde's own
stderr lines go to :attr:`RTDERobot.native_stderr` (the sidecar's ``ur_rtde_messages``).
"""

from __future__ import annotations

import os
import socket
import time
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control import interrupts
from control.robot.interface import (SAFETY_BIT_EMERGENCY, SAFETY_BIT_PROTECTIVE, Robot, RobotError, RobotState,
                                     StaleData, stale_limit_s)
from control.robot.priority import LOOP_PRIORITY
from control.robot.rtde_calls import Call, NativeStderr, call_watched, retire, wait_all
from control.robot.rtde_probe import probe

SNAPSHOT_TRIES = 50
"""Reads of the whole state before one is accepted although a package landed during it: at 500 Hz a read
(≈ 0.2 ms) overlaps a package boundary one time in ten; on a loaded machine (load 12, other real-time threads
preempting this one) five tries in a row did, 8 times in 1500 reads."""
RECEIVE_FREQUENCY = -1.0
"""The receive interface's stream rate: ur_rtde's -1 is the controller's own (500 Hz on an e-Series), whatever the
loop's rate, so a 125 Hz loop reads a sample at most 2 ms old and never the same sample twice."""
RECEIVE_THREAD_PRIORITY = LOOP_PRIORITY + 5
"""SCHED_FIFO priority of ur_rtde's receive threads (applied when the OS grants it), above the loop's
(:func:`control.robot.priority.realtime_priority`): a getter waits on the mutex the receive thread holds while
it applies a package, so a receive thread preempted there would hold a real-time loop up (priority inversion;
measured: 75 ms computes at load 12 with the loop real-time and the receive thread not)."""
COMMAND_MAX_S = 3.0
"""Longest wait for a command that does not move the arm (setPayload, zeroFtSensor) while the data is fresh (s):
the script answers within a few 2 ms cycles."""
STOP_MAX_S = 2.0
"""Longest wait for servoStop or stopScript while the data is fresh (s): a stop at 5 rad/s² from the loop's speeds
takes well under a second."""
DISCONNECT_MAX_S = 1.0
"""Longest wait for both interfaces to close, side by side (s): ur_rtde takes 0.5 s for each (measured)."""
DASHBOARD_PORT = 29999
DASHBOARD_TIMEOUT_S = 0.3
"""Longest wait for the dashboard's welcome and its answer to ``stop`` (s)."""


def _thread_ids() -> set[int]:
    """This process's thread ids (Linux ``/proc``; empty elsewhere)."""
    try:
        return {int(t) for t in os.listdir("/proc/self/task")}
    except OSError:  # pragma: no cover - not Linux
        return set()


def _raise_priority(thread_ids: set[int], priority: int) -> int | None:
    """Put ``thread_ids`` at SCHED_FIFO ``priority``; the priority when granted for all, else ``None``."""
    if not thread_ids or not hasattr(os, "sched_setscheduler"):
        return None
    try:
        for tid in thread_ids:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except OSError:  # not permitted (no CAP_SYS_NICE), or the thread ended
        return None
    return priority


def _arr(x: Any) -> NDArray[np.float64]:
    return np.asarray(x, dtype=float)


class RTDERobot(Robot):
    """``rtde_control.RTDEControlInterface`` + ``rtde_receive.RTDEReceiveInterface`` on ``host``."""

    name = "rtde"

    def __init__(self, host: str, rate_hz: float = 500.0) -> None:
        try:
            import rtde_control
            import rtde_receive
        except ImportError as exc:  # pragma: no cover - ur-rtde is a dependency
            raise RobotError(f"ur_rtde is not installed ({exc}); pip install ur-rtde") from None
        self.host = host
        self.rate_hz = rate_hz
        self._period = 1.0 / float(rate_hz)
        self.native_stderr = NativeStderr()
        self._busy: Call | None = None  # the last command sent; still running when it was given up
        self._last_stamp = -1.0
        self._last_advance = time.monotonic()
        self.stop_notes: list[str] = []
        self._closed = False
        probe(host)  # interruptible, and refuses a busy or frozen controller before ur_rtde holds the GIL
        self.native_stderr.start()
        try:
            threads_before = _thread_ids()
            self._rx = rtde_receive.RTDEReceiveInterface(host, RECEIVE_FREQUENCY)
            self._ctrl = rtde_control.RTDEControlInterface(host, rate_hz)
        except BaseException as exc:
            self.native_stderr.stop()
            retire(getattr(self, "_rx", None))  # its destructor would hold the GIL for 0.5 s (see rtde_calls)
            if not isinstance(exc, RuntimeError):
                raise
            said = "; ".join(self.native_stderr.lines())
            raise RobotError(f"cannot connect to a UR controller at {host}: {exc}"
                             + (f" (ur_rtde: {said})" if said else "")
                             + " (check the address, that the robot is on and in remote control)") from None
        # ur_rtde's rt_priority argument leaves its threads at normal priority (1.6.5, measured): set them here.
        self.receive_thread_priority = _raise_priority(_thread_ids() - threads_before, RECEIVE_THREAD_PRIORITY)

    # ---- motion
    def servo_l(self, pose: ArrayLike, speed: float, acceleration: float, time: float, lookahead: float,
                gain: float) -> bool:
        try:
            return bool(self._ctrl.servoL(list(map(float, pose)), speed, acceleration, time, lookahead, gain))
        except RuntimeError:  # the connection dropped mid-call: False, and is_connected() says why
            if self.is_connected():
                raise
            return False

    # ---- commands that wait for the control script
    def _command(self, what: str, fn: Callable[..., Any], *args: Any, max_s: float | None) -> bool:
        """``fn(*args)`` under :func:`call_watched`; :class:`StaleData` when the data stopped meanwhile, a
        :class:`RobotError` when the script did not answer within ``max_s`` or an earlier command still runs."""
        if self._busy is not None and not self._busy.done.is_set():
            raise RobotError(f"{what} not sent: {self._busy.what} still waits for the controller")
        call, why = call_watched(what, fn, args, slice_s=self._period, stale=self.stale_data, max_s=max_s,
                                 register=self._started)
        if why is None:
            return bool(call.result)
        if why.startswith("no answer"):
            raise RobotError(f"{what}: the controller gave {why}")
        raise StaleData(f"{why} during {what}")

    def _started(self, call: Call) -> None:
        self._busy = call

    def servo_stop(self, deceleration: float = 10.0) -> bool:
        """servoStop, confirmed by the controller; when it cannot be (the data stopped, an earlier command still
        waits, the connection is lost) the dashboard's ``stop`` is sent instead and False returned: the motion
        ends with the script, but nothing confirmed the deceleration (:attr:`stop_notes` say what was sent)."""
        if not self.is_connected():  # ur_rtde would block in its reconnect loop (a pulled cable)
            self._dashboard_stop("servoStop not sent: the RTDE connection is lost")
            return False
        try:
            if self._command("servoStop", self._ctrl.servoStop, deceleration, max_s=STOP_MAX_S):
                return True
            self.stop_notes.append("servoStop refused by the controller")
            return False
        except RobotError as exc:
            said = str(exc)
            sent = said.startswith("servoStop not sent")
            self._dashboard_stop(said if sent else f"servoStop sent, not confirmed ({said})")
            # A script that stopped ends the command left waiting: give it a moment, so the release finds it done.
            if self._busy is not None:
                self._busy.done.wait(DASHBOARD_TIMEOUT_S)
            return False

    def _dashboard_stop(self, note: str) -> None:
        """The dashboard's ``stop`` (the program, and so the arm, stops), within :data:`DASHBOARD_TIMEOUT_S`."""
        try:
            with socket.create_connection((self.host, DASHBOARD_PORT), timeout=DASHBOARD_TIMEOUT_S) as sock:
                reader = sock.makefile("rb")
                reader.readline()  # welcome
                sock.sendall(b"stop\n")
                answer = reader.readline().decode("utf-8", errors="replace").strip()
            self.stop_notes.append(f"{note}; dashboard stop answered {answer!r}")
        except OSError as exc:
            self.stop_notes.append(f"{note}; dashboard stop failed ({exc})")

    def move_l(self, pose: ArrayLike, speed: float = 0.25, acceleration: float = 1.2, asynchronous: bool = False) -> bool:
        return self._command("moveL", self._ctrl.moveL, list(map(float, pose)), speed, acceleration, asynchronous,
                             max_s=None)

    def move_j(self, q: ArrayLike, speed: float = 1.05, acceleration: float = 1.4, asynchronous: bool = False) -> bool:
        return self._command("moveJ", self._ctrl.moveJ, list(map(float, q)), speed, acceleration, asynchronous,
                             max_s=None)

    def set_payload(self, mass: float, cog: ArrayLike) -> bool:
        return self._command("setPayload", self._ctrl.setPayload, float(mass), list(map(float, cog)),
                             max_s=COMMAND_MAX_S)

    def zero_ft_sensor(self) -> bool:
        return self._command("zeroFtSensor", self._ctrl.zeroFtSensor, max_s=COMMAND_MAX_S)

    def init_period(self) -> float:
        """Start of a control cycle: ``time.monotonic()`` (s)."""
        return time.monotonic()

    def wait_period(self, t_start: Any) -> None:
        """Sleep until ``1/rate_hz`` after ``t_start``. Not ur_rtde's ``waitPeriod``, which spins through the end
        of each period: at real-time priority that spin is real-time CPU time (a quarter of a core at 125 Hz),
        and with the stand-in's threads on the same two cores it ran the kernel's real-time budget
        (``sched_rt_runtime_us``, 95 %) out, stalling every real-time thread for the rest of the second (48 ms
        without a new state). A real-time thread wakes from a sleep within tens of µs."""
        delay = float(t_start) + self._period - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)

    def set_watchdog(self, min_frequency: float) -> bool:
        return self._command("setWatchdog", self._ctrl.setWatchdog, min_frequency, max_s=COMMAND_MAX_S)

    def kick_watchdog(self) -> bool:
        try:
            return bool(self._ctrl.kickWatchdog())
        except RuntimeError:  # the connection dropped mid-call
            if self.is_connected():
                raise
            return False

    # ---- state
    def state(self) -> RobotState:
        """One controller cycle's fields (see the module docstring): re-read while ``timestamp`` changed during
        the read, at most :data:`SNAPSHOT_TRIES` times."""
        rx = self._rx
        connected = self.is_connected()
        def read() -> tuple[Any, ...]:
            return (rx.getActualTCPPose(), rx.getActualTCPSpeed(), rx.getActualTCPForce(), rx.getFtRawWrench(),
                    rx.getTargetTCPPose(), rx.getActualQ(), rx.getActualQd(), rx.getSafetyStatusBits())

        for _ in range(SNAPSHOT_TRIES):
            stamp = rx.getTimestamp()
            fields = read()
            # Twice: ur_rtde writes a package field by field (timestamp first), so a package still being applied
            # when the first timestamp is read changes some field between the two reads.
            if read() == fields and rx.getTimestamp() == stamp:
                break
        pose, speed, force, raw, target, q, qd, safety = fields
        self._note_stamp(float(stamp))
        return RobotState(
            timestamp=float(stamp), tcp_pose=_arr(pose), tcp_speed=_arr(speed), tcp_force=_arr(force),
            ft_raw_wrench=_arr(raw), target_tcp_pose=_arr(target), q=_arr(q), qd=_arr(qd),
            # the bits ur_rtde's isProtectiveStopped() / isEmergencyStopped() test, from the same package
            protective_stopped=bool(int(safety) >> SAFETY_BIT_PROTECTIVE & 1),
            emergency_stopped=bool(int(safety) >> SAFETY_BIT_EMERGENCY & 1),
            connected=connected,
        )

    def _note_stamp(self, stamp: float) -> float:
        """Record the controller timestamp just read; returns the wall-clock time since it last advanced (s)."""
        now = time.monotonic()
        if stamp != self._last_stamp:
            self._last_stamp, self._last_advance = stamp, now
        return now - self._last_advance

    def stale_data(self) -> str | None:
        """Why the data cannot be trusted: not advanced for longer than :func:`stale_limit_s`, or the
        receive connection lost; ``None`` while it is fresh."""
        try:
            if not self._rx.isConnected():
                return "the RTDE data stopped (connection lost)"
            age = self._note_stamp(float(self._rx.getTimestamp()))
        except RuntimeError as exc:
            return f"the RTDE data stopped ({exc})"
        limit = stale_limit_s(self.rate_hz)
        if age > limit:
            return (f"the robot's data stopped: timestamp frozen for {age * 1e3:.0f} ms "
                    f"(limit {limit * 1e3:.0f} ms at {self.rate_hz:g} Hz)")
        return None

    def session_notes(self) -> dict[str, Any]:
        notes: dict[str, Any] = {}
        said = self.native_stderr.lines()
        if said:
            notes["ur_rtde_messages"] = said
        if self.stop_notes:
            notes["stop_notes"] = list(self.stop_notes)
        return notes

    def is_connected(self) -> bool:
        try:
            return bool(self._rx.isConnected()) and bool(self._ctrl.isConnected())
        except RuntimeError:
            return False

    def describe(self) -> dict[str, Any]:
        import importlib.metadata

        try:
            version = importlib.metadata.version("ur-rtde")
        except importlib.metadata.PackageNotFoundError:  # pragma: no cover
            version = "unknown"
        return {"backend": "rtde", "host": self.host, "ur_rtde_version": version,
                "receive_thread_priority": self.receive_thread_priority}

    def disconnect(self) -> None:
        """stopScript, then both interfaces closed side by side, each under a deadline (ur_rtde's disconnect takes
        0.5 s per interface, measured); with a command still running in its thread the control interface is left
        as it is (a second call into it would race that one) and the process ends without it."""
        if self._closed:
            return
        self._closed = True
        ctrl, rx = getattr(self, "_ctrl", None), getattr(self, "_rx", None)
        stuck = self._busy is not None and not self._busy.done.is_set()
        closing: list[Call] = []
        # Shielded: the outcome is decided; a signal now would only cut the release short (and is counted).
        with interrupts.shield():
            try:
                if ctrl is not None and not stuck and ctrl.isConnected():
                    # (not connected, ur_rtde's stopScript and disconnect would wait in its reconnect loop)
                    _, why = call_watched("stopScript", ctrl.stopScript, (), slice_s=self._period,
                                          stale=self.stale_data, max_s=STOP_MAX_S)
                    if why is None:
                        closing.append(Call("disconnect (control)", ctrl.disconnect, ()))
                if rx is not None and rx.isConnected():
                    closing.append(Call("disconnect (receive)", rx.disconnect, ()))
                wait_all(closing, DISCONNECT_MAX_S)
            except RuntimeError:
                pass
            finally:
                retire(ctrl, rx)
                self.native_stderr.stop()
