"""The one robot interface the project uses: the subset of ur_rtde it needs, behind interchangeable backends.

Backends: :mod:`control.robot.sim.backend` (the default, a simulated UR10e with an F/T sensor) and
:mod:`control.robot.rtde` (a real UR10e, or the loopback stand-in, through ur_rtde). Nothing connects to a
robot unless the user names its address (``--robot HOST``); :func:`control.robot.registry.open_robot` is the one
place that decides.

Units are SI; poses are ur_rtde poses ``[x, y, z, rx, ry, rz]``; wrenches are world axes, torque about the TCP.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

# RTDE safety_status_bits (RTDE guide): bit 0 normal, bit 2 protective stop, bit 6 emergency stop (system),
# bit 7 emergency stop (robot side).
SAFETY_BIT_NORMAL = 0
SAFETY_BIT_PROTECTIVE = 2
SAFETY_BIT_EMERGENCY = 7
SAFETY_BIT_SYSTEM_EMERGENCY = 6
# RTDE runtime_state (the program's state).
RUNTIME_STOPPING, RUNTIME_STOPPED, RUNTIME_PLAYING, RUNTIME_PAUSING, RUNTIME_PAUSED, RUNTIME_RESUMING = range(6)


class RobotError(RuntimeError):
    """A robot command failed or the robot is not in a state to move. The message says why."""


class StaleData(RobotError):
    """The robot's data stopped advancing (or stopped arriving) while a command waited for the controller."""


STALE_PERIODS = 6
"""Control periods without a new controller timestamp after which every robot-path command stops: the data it
would act on, and the answers it waits for, no longer arrive (a stalled stream, network or controller)."""
STALE_MIN_S = 0.04
"""...but never sooner than this (s): at 500 Hz six periods are 12 ms, and the stand-in's stream on a loaded
2-core machine (load 7) paused that long with nothing frozen (a calibration stopped on it in 1 of 100 cases);
``control run``'s NaN and missing-wrench runs use the same 40 ms."""


def stale_limit_s(rate_hz: float) -> float:
    """How long (s) the controller's timestamp may stand still before a command at ``rate_hz`` stops:
    :data:`STALE_PERIODS` periods, at least :data:`STALE_MIN_S` (48 ms at 125 Hz, 40 ms at 500 Hz)."""
    return max(STALE_PERIODS / float(rate_hz), STALE_MIN_S)


@dataclass
class RobotState:
    """One consistent read of everything the loops use."""

    timestamp: float  # s, controller time
    tcp_pose: NDArray[np.float64]  # [x, y, z, rx, ry, rz]
    tcp_speed: NDArray[np.float64]  # [v (m/s), ω (rad/s)], world
    tcp_force: NDArray[np.float64]  # actual_TCP_force: payload-compensated wrench
    ft_raw_wrench: NDArray[np.float64]  # not payload-compensated
    target_tcp_pose: NDArray[np.float64]
    q: NDArray[np.float64]  # rad
    qd: NDArray[np.float64]  # rad/s
    protective_stopped: bool
    emergency_stopped: bool
    connected: bool
    true_external_wrench: NDArray[np.float64] | None = None  # simulator ground truth only


class Robot(abc.ABC):
    """What a backend provides. Method names are ur_rtde's in snake_case; semantics are ur_rtde's."""

    name: str = "robot"

    # ---- motion
    @abc.abstractmethod
    def servo_l(self, pose: ArrayLike, speed: float, acceleration: float, time: float, lookahead: float,
                gain: float) -> bool:
        """Stream one Cartesian target: IK of ``pose`` then joint-space servoing for ``time`` s."""

    @abc.abstractmethod
    def servo_stop(self, deceleration: float = 10.0) -> bool:
        """Leave servo mode, decelerating the joints at ``deceleration`` (rad/s²)."""

    @abc.abstractmethod
    def move_l(self, pose: ArrayLike, speed: float = 0.25, acceleration: float = 1.2, asynchronous: bool = False) -> bool:
        """Linear move of the TCP to ``pose`` (m/s, m/s²)."""

    @abc.abstractmethod
    def move_j(self, q: ArrayLike, speed: float = 1.05, acceleration: float = 1.4, asynchronous: bool = False) -> bool:
        """Joint move to ``q`` (rad/s, rad/s²)."""

    @abc.abstractmethod
    def set_payload(self, mass: float, cog: ArrayLike) -> bool:
        """Configure the payload the controller compensates in ``actual_TCP_force`` (kg, m in ``{T}``)."""

    @abc.abstractmethod
    def zero_ft_sensor(self) -> bool:
        """Re-zero the F/T sensor at the current reading."""

    # ---- pacing and watchdog
    @abc.abstractmethod
    def init_period(self) -> Any:
        """Start of a control cycle; pass the result to :meth:`wait_period`."""

    @abc.abstractmethod
    def wait_period(self, t_start: Any) -> None:
        """Wait until the control period that started at ``t_start`` is over."""

    def set_watchdog(self, min_frequency: float) -> bool:
        return True

    def kick_watchdog(self) -> bool:
        return True

    # ---- state
    @abc.abstractmethod
    def state(self) -> RobotState:
        """Read everything at once."""

    def is_protective_stopped(self) -> bool:
        return self.state().protective_stopped

    def is_emergency_stopped(self) -> bool:
        return self.state().emergency_stopped

    @abc.abstractmethod
    def is_connected(self) -> bool:
        """False once the connection is lost (ur_rtde getters would keep returning stale values)."""

    def stale_data(self) -> str | None:
        """Why the data stopped (not advanced for longer than :func:`stale_limit_s`, in one sentence), or
        ``None`` while it arrives. A backend whose state is computed on demand (the simulator) is never stale."""
        return None

    def session_notes(self) -> dict[str, Any]:
        """What the backend noted while connected, for the log's sidecar (the client library's own messages,
        stops sent another way); empty when nothing happened."""
        return {}

    @abc.abstractmethod
    def describe(self) -> dict[str, Any]:
        """What this backend is, for the log sidecar (backend, host or scenario, versions)."""

    def ground_truth(self) -> dict[str, Any] | None:
        """Simulator only: true payload parameters and sensor bias, for the sidecar. ``None`` on hardware."""
        return None

    def disconnect(self) -> None:
        """Release the connection (idempotent)."""

    def __enter__(self) -> "Robot":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.disconnect()


REFUSAL_CAUSE_WAIT_PERIODS = 5
"""After a refused motion command, control periods to wait for the state to show why (protective or emergency
stop, lost connection): over RTDE the safety bits arrive a cycle or two after the controller starts refusing."""


def state_after_refusal(robot: Robot, shows_cause: Callable[[RobotState], bool],
                        periods: int = REFUSAL_CAUSE_WAIT_PERIODS) -> RobotState:
    """The robot's state once it shows the cause of a refused command (``shows_cause``), or after ``periods``
    control periods without one; the caller then says why it stopped."""
    st = robot.state()
    for _ in range(periods):
        if shows_cause(st):
            break
        t0 = robot.init_period()
        robot.wait_period(t0)
        st = robot.state()
    return st
