"""The UR controller's mode and safety state on the simulated UR10e, and the RTDE codes that report it. No I/O.

States: connected or not; protective stop (with when and why; unlocked no sooner than
:data:`PROTECTIVE_UNLOCK_WAIT_S` after it occurred, at rest, within the joint limits, as on an e-Series); emergency
stop (released at rest). Motion commands are accepted only while connected and neither stop holds. The arm's
deceleration on a stop is the engine's business; this module only keeps the state.
"""

from __future__ import annotations

import math

from control.robot.interface import (RUNTIME_PLAYING, RUNTIME_STOPPED, SAFETY_BIT_EMERGENCY, SAFETY_BIT_NORMAL,
                                     SAFETY_BIT_PROTECTIVE)

PROTECTIVE_UNLOCK_WAIT_S = 5.0
"""A protective stop can be unlocked no sooner than this after it occurred (s), as on a UR e-Series."""

# ur_rtde / RTDE numeric codes.
ROBOT_MODE_RUNNING = 7
SAFETY_MODE_NORMAL = 1
SAFETY_MODE_PROTECTIVE_STOP = 3
SAFETY_MODE_ROBOT_EMERGENCY_STOP = 7


class URSafetyState:
    """Connection, protective stop and emergency stop of the simulated controller."""

    __slots__ = ("protective", "protective_since", "emergency", "connected", "stop_reason")

    def __init__(self) -> None:
        self.protective = False
        self.protective_since = -math.inf
        self.emergency = False
        self.connected = True
        self.stop_reason = ""

    @property
    def can_move(self) -> bool:
        return self.connected and not self.protective and not self.emergency

    def protective_stop(self, reason: str, time: float) -> None:
        """Enter a protective stop at ``time`` (s); a stop already in force keeps its first reason and time."""
        if not self.protective:
            self.stop_reason = reason
            self.protective_since = time
        self.protective = True

    def emergency_stop(self) -> None:
        self.emergency = True
        self.stop_reason = "emergency stop"

    def may_unlock(self, time: float, at_rest: bool, within_limits: bool) -> bool:
        """Whether a protective stop may be cleared at ``time``: long enough after it, at rest, within limits."""
        if time - self.protective_since < PROTECTIVE_UNLOCK_WAIT_S - 1e-9:
            return False
        return at_rest and within_limits

    def unlock(self) -> None:
        self.protective = False
        self.stop_reason = ""

    @property
    def safety_status_bits(self) -> int:
        """RTDE ``safety_status_bits``: bit 0 normal, bit 2 protective stop, bit 7 emergency stop."""
        if self.emergency:
            return 1 << SAFETY_BIT_EMERGENCY
        if self.protective:
            return 1 << SAFETY_BIT_PROTECTIVE
        return 1 << SAFETY_BIT_NORMAL

    @property
    def safety_mode(self) -> int:
        """RTDE ``safety_mode``: 1 normal, 3 protective stop, 7 robot emergency stop."""
        if self.emergency:
            return SAFETY_MODE_ROBOT_EMERGENCY_STOP
        return SAFETY_MODE_PROTECTIVE_STOP if self.protective else SAFETY_MODE_NORMAL

    @property
    def runtime_state(self) -> int:
        """RTDE ``runtime_state``: 2 (playing) while the control script runs, 1 (stopped) after a stop or disconnect."""
        return RUNTIME_PLAYING if self.connected and not (self.protective or self.emergency) \
            else RUNTIME_STOPPED
