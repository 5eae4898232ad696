"""A real UR10e (or the loopback stand-in ``control fake-ur``) through ur_rtde: a thin adapter, no logic."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.robot.interface import Robot, RobotError, RobotState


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
        try:
            self._rx = rtde_receive.RTDEReceiveInterface(host, rate_hz)
            self._ctrl = rtde_control.RTDEControlInterface(host, rate_hz)
        except RuntimeError as exc:
            raise RobotError(f"cannot connect to a UR controller at {host}: {exc} "
                             "(check the address, that the robot is on and in remote control)") from None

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

    def init_period(self) -> Any:
        return self._ctrl.initPeriod()

    def wait_period(self, t_start: Any) -> None:
        self._ctrl.waitPeriod(t_start)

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
        rx = self._rx
        return RobotState(
            timestamp=float(rx.getTimestamp()),
            tcp_pose=_arr(rx.getActualTCPPose()),
            tcp_speed=_arr(rx.getActualTCPSpeed()),
            tcp_force=_arr(rx.getActualTCPForce()),
            ft_raw_wrench=_arr(rx.getFtRawWrench()),
            target_tcp_pose=_arr(rx.getTargetTCPPose()),
            q=_arr(rx.getActualQ()),
            qd=_arr(rx.getActualQd()),
            protective_stopped=bool(rx.isProtectiveStopped()),
            emergency_stopped=bool(rx.isEmergencyStopped()),
            connected=self.is_connected(),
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
        return {"backend": "rtde", "host": self.host, "ur_rtde_version": version}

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
