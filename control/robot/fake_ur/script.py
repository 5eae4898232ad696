"""The script port (30003): URScript arrives here; only ur_rtde's control script is "run" (emulated).

The real controller compiles and runs any program sent here. This stand-in recognises ur_rtde's control
script by its ``textmsg`` banner and starts :class:`control.robot.fake_ur.registers.ControlScript`; any other
top-level program replaces (stops) the running one, as on the real controller, and is not interpreted.
Secondary programs (``sec``) and bare statements do not stop the running program and are ignored.
"""

from __future__ import annotations

import re

CONTROL_SCRIPT_BANNER = "RTDE Control Script Loaded"
QUIET_S = 0.03
"""A program is complete when no byte arrived for this long (the client sends it in one burst)."""

_DEF_RE = re.compile(r"^def\s+\w+\s*\(", re.MULTILINE)
_SEC_RE = re.compile(r"^sec\s+\w+\s*\(", re.MULTILINE)


def classify(program: str) -> str:
    """``control`` (ur_rtde's control script), ``program`` (another top-level program), ``secondary`` or
    ``statement`` (anything else)."""
    if CONTROL_SCRIPT_BANNER in program:
        return "control"
    if _DEF_RE.search(program):
        return "program"
    if _SEC_RE.search(program):
        return "secondary"
    return "statement"
