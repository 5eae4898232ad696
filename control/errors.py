"""Domain errors that a CLI reports as one line and exit code 2 (bad input) instead of a traceback (the codes are
:mod:`control.exit_codes`)."""

from __future__ import annotations

from control.config import ConfigError
from control.law.errors import LawError
from control.logs import LogError
from control.robot.interface import RobotError
from trajectories.limits import PreflightError


class OutputPathError(ValueError):
    """An output path that cannot be written, or must not be (it would replace data). Checked before work starts."""


class ViewUnavailable(RuntimeError):
    """``--view`` was asked for but the optional extra ``view`` (viser) is not installed, or the view's address is
    refused. The message says how to fix it."""


USER_ERRORS: tuple[type[BaseException], ...] = (ConfigError, LogError, RobotError, LawError, PreflightError,
                                                OutputPathError, ViewUnavailable)
