"""Which backend a command gets: :func:`open_robot`, the one place that decides whether anything connects to a robot.

Nothing connects to a robot unless the user names its address (``--robot HOST``); otherwise the simulator.
No I/O here beyond what the chosen backend does when it connects.
"""

from __future__ import annotations

from typing import Any

from control.robot.interface import Robot


def open_robot(host: str | None, scenario: Any = None, rate_hz: float = 500.0, realtime: bool = False) -> Robot:
    """The backend for a command: the simulator unless the user named a robot address.

    Args:
        host: ``--robot HOST``; ``None`` means the simulator.
        scenario: a :class:`control.config.Scenario` (simulator only; default scenario when ``None``).
        rate_hz: the rate the caller will run its loop at (used for pacing).
        realtime: pace the simulator at wall-clock speed.
    """
    if host:
        from control.robot.rtde import RTDERobot

        return RTDERobot(host, rate_hz=rate_hz)
    from control.robot.sim.backend import SimRobot
    from control.config import load_scenario

    return SimRobot(scenario if scenario is not None else load_scenario(), rate_hz=rate_hz, realtime=realtime)
