"""The law's own error type: the pure law does not know the robot layer; the runner maps these to its stop
reasons and the CLIs report them as one line (``control.errors.USER_ERRORS``)."""

from __future__ import annotations


class LawError(ValueError):
    """The law cannot go on with this input (the message says what was wrong and how to fix it)."""


class BiasCalibrationError(LawError):
    """The static bias could not be calibrated: the wrench varied too much at rest (someone touching), or bad data."""
