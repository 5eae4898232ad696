"""Which backend a command gets: :func:`open_robot`, the one place that decides whether anything connects to a robot.

Nothing connects to a robot unless the user names its address (``--robot HOST``); otherwise the simulator.

The registry fills itself at import with the backends whose modules import (qpsolvers-style): ``sim``
(:mod:`control.robot.sim.backend`) and ``rtde`` (:mod:`control.robot.rtde`; ur_rtde itself is imported when it
connects). A backend module imports the interface, never this registry, so the robot layer has no cycle. No I/O
here beyond what the chosen backend does when it connects.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable

from control.config import Scenario, load_scenario
from control.robot.interface import Robot, RobotError

BackendFactory = Callable[..., Robot]

BACKENDS: dict[str, BackendFactory] = {}
"""Installed backends by name: ``factory(target, rate_hz=…, realtime=…)`` with ``target`` the host (``rtde``) or
the scenario (``sim``)."""

_KNOWN = {"sim": ("control.robot.sim.backend", "SimRobot"), "rtde": ("control.robot.rtde", "RTDERobot")}


def _fill() -> None:
    for name, (module, cls) in _KNOWN.items():
        try:
            BACKENDS[name] = getattr(importlib.import_module(module), cls)
        except ImportError:  # not installed: the registry lists only what can run
            continue


def open_robot(host: str | None, scenario: Scenario | None = None, rate_hz: float = 500.0,
               realtime: bool = False) -> Robot:
    """The backend for a command: the simulator unless the user named a robot address.

    Args:
        host: ``--robot HOST``; ``None`` means the simulator.
        scenario: the simulator's scenario (simulator only; default scenario when ``None``).
        rate_hz: the rate the caller will run its loop at (used for pacing).
        realtime: pace the simulator at wall-clock speed.
    """
    if host is not None and not host.strip():
        raise RobotError("the robot address is empty: name the controller (--robot HOST), or give no address for "
                         "the simulator")
    name = "rtde" if host else "sim"
    factory = BACKENDS.get(name)
    if factory is None:
        raise RobotError(f"the {name} backend is not installed (module {_KNOWN[name][0]} does not import); "
                         "reinstall the project with pip install -e .")
    if host:
        return factory(host, rate_hz=rate_hz)
    target: Any = scenario if scenario is not None else load_scenario()
    return factory(target, rate_hz=rate_hz, realtime=realtime)


_fill()
