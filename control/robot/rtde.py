"""A real UR10e (or the loopback stand-in ``control fake-ur``) through ur_rtde: a thin adapter (network I/O).

One :meth:`RTDERobot.state` is one controller cycle. ur_rtde's receive thread applies a data package as a whole,
but each getter is a separate call, so a package landing between two getters would mix cycles (pose of one, wrench
of the next). The state is read twice between two reads of ``timestamp`` and read again unless all agree
(measured at load 12: 4 of 1500 states torn with the timestamps alone, as ur_rtde writes a package field by field).
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.robot.interface import SAFETY_BIT_EMERGENCY, SAFETY_BIT_PROTECTIVE, Robot, RobotError, RobotState
from control.robot.priority import LOOP_PRIORITY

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
        try:
            threads_before = _thread_ids()
            self._rx = rtde_receive.RTDEReceiveInterface(host, RECEIVE_FREQUENCY)
            self._ctrl = rtde_control.RTDEControlInterface(host, rate_hz)
        except RuntimeError as exc:
            raise RobotError(f"cannot connect to a UR controller at {host}: {exc} "
                             "(check the address, that the robot is on and in remote control)") from None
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

    def servo_stop(self, deceleration: float = 10.0) -> bool:
        if not self.is_connected():  # ur_rtde would block in its reconnect loop (a pulled cable)
            return False
        return bool(self._ctrl.servoStop(deceleration))

    def move_l(self, pose: ArrayLike, speed: float = 0.25, acceleration: float = 1.2, asynchronous: bool = False) -> bool:
        return bool(self._ctrl.moveL(list(map(float, pose)), speed, acceleration, asynchronous))

    def move_j(self, q: ArrayLike, speed: float = 1.05, acceleration: float = 1.4, asynchronous: bool = False) -> bool:
        return bool(self._ctrl.moveJ(list(map(float, q)), speed, acceleration, asynchronous))

    def set_payload(self, mass: float, cog: ArrayLike) -> bool:
        return bool(self._ctrl.setPayload(float(mass), list(map(float, cog))))

    def zero_ft_sensor(self) -> bool:
        return bool(self._ctrl.zeroFtSensor())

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
        return bool(self._ctrl.setWatchdog(min_frequency))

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
        return RobotState(
            timestamp=float(stamp), tcp_pose=_arr(pose), tcp_speed=_arr(speed), tcp_force=_arr(force),
            ft_raw_wrench=_arr(raw), target_tcp_pose=_arr(target), q=_arr(q), qd=_arr(qd),
            # the bits ur_rtde's isProtectiveStopped() / isEmergencyStopped() test, from the same package
            protective_stopped=bool(int(safety) >> SAFETY_BIT_PROTECTIVE & 1),
            emergency_stopped=bool(int(safety) >> SAFETY_BIT_EMERGENCY & 1),
            connected=connected,
        )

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
        for iface in (getattr(self, "_ctrl", None), getattr(self, "_rx", None)):
            if iface is None:
                continue
            try:
                if iface is self._ctrl and iface.isConnected():  # stopScript would block when disconnected
                    iface.stopScript()
                iface.disconnect()
            except RuntimeError:
                pass
