"""The dashboard server (port 29999): a welcome line, then one answer line per request line.

Only what ur_rtde and an operator's usual requests need; answers are worded like PolyScope 5's.
"""

from __future__ import annotations

from typing import Any, Protocol

from control.robot.fake_ur.protocol import POLYSCOPE_VERSION_LINE
from control.robot.fake_ur.registers import RUNTIME_NAMES
from control.robot.interface import RUNTIME_PAUSED, RUNTIME_PLAYING

WELCOME = "Connected: Universal Robots Dashboard Server"
SERIAL_NUMBER = "20255000000"


class ControllerView(Protocol):
    """What the dashboard reads from and asks of the controller (the server provides it, lock held)."""

    script: Any  # registers.ControlScript
    sim: Any

    def dashboard_stop(self) -> None: ...

    def dashboard_unlock_protective_stop(self) -> bool: ...

    def dashboard_extension(self, request: str) -> str: ...


ROBOT_MODE_NAMES = {-1: "NO_CONTROLLER", 0: "DISCONNECTED", 1: "CONFIRM_SAFETY", 2: "BOOTING", 3: "POWER_OFF",
                    4: "POWER_ON", 5: "IDLE", 6: "BACKDRIVE", 7: "RUNNING", 8: "UPDATING_FIRMWARE"}
SAFETY_MODE_NAMES = {1: "NORMAL", 2: "REDUCED", 3: "PROTECTIVE_STOP", 4: "RECOVERY", 5: "SAFEGUARD_STOP",
                     6: "SYSTEM_EMERGENCY_STOP", 7: "ROBOT_EMERGENCY_STOP", 8: "VIOLATION", 9: "FAULT",
                     10: "VALIDATE_JOINT_ID", 11: "UNDEFINED_SAFETY_MODE", 12: "AUTOMATIC_MODE_SAFEGUARD_STOP",
                     13: "SYSTEM_THREE_POSITION_ENABLING_STOP"}


def answer(request: str, ctl: ControllerView) -> str:
    """The dashboard's one-line answer to ``request`` (without the newline)."""
    req = request.strip()
    low = req.lower()
    script = ctl.script
    if low.startswith("fakeur"):
        return ctl.dashboard_extension(req)
    if low == "polyscopeversion":
        return POLYSCOPE_VERSION_LINE
    if low == "version":
        return POLYSCOPE_VERSION_LINE.split()[1]
    if low == "get serial number":
        return SERIAL_NUMBER
    if low == "get robot model":
        return "UR10"
    if low == "is in remote control":
        return "true"
    if low == "programstate":
        state = RUNTIME_NAMES.get(script.runtime_state, "STOPPED")
        return f"{state} rtde_control" if script.runtime_state in (RUNTIME_PLAYING, RUNTIME_PAUSED) else state
    if low == "running":
        return f"Program running: {'true' if script.running else 'false'}"
    if low == "robotmode":
        return f"Robotmode: {ROBOT_MODE_NAMES.get(int(ctl.sim.robot_mode), 'RUNNING')}"
    if low in ("safetymode", "safetystatus"):
        key = "Safetymode" if low == "safetymode" else "Safetystatus"
        return f"{key}: {SAFETY_MODE_NAMES.get(int(ctl.sim.safety_mode), 'NORMAL')}"
    if low == "stop":
        ctl.dashboard_stop()
        return "Stopped"
    if low == "pause":
        return "Failed to execute: pause" if not script.running else "Pausing program"
    if low == "play":
        return "Starting program" if script.resume() else "Failed to execute: play"
    if low == "unlock protective stop":
        return "Protective stop releasing" if ctl.dashboard_unlock_protective_stop() else \
            "Cannot unlock protective stop until 5s after occurrence. Always inspect cause of protective stop before unlocking"
    if low == "close safety popup":
        return "closing safety popup"
    if low == "close popup":
        return "closing popup"
    if low.startswith("popup"):
        return "showing popup"
    if low == "power on":
        return "Powering on"
    if low == "power off":
        return "Powering off"
    if low == "brake release":
        return "Brake releasing"
    if low == "get loaded program":
        return "Loaded program: <unnamed>"
    if low == "isprogramsaved":
        return "true <unnamed>"
    if low == "get operational mode":
        return "NONE"
    if low == "is in remote control":
        return "true"
    if low.startswith("addtolog"):
        return "Added log message"
    if low == "restart safety":
        return "Restarting safety"
    if low in ("quit", "shutdown"):
        return "Disconnected" if low == "quit" else "Shutting down"
    return f"could not understand: '{req}'"
