"""Coast detection (Section 3): intervals of free drift after the operator lets go.

A coast starts at the first step where the force confirmation counter drops below saturation (``N_conf``) after
having been saturated, and lasts until it saturates again (or the log ends). Coasts shorter than
``min_duration_s`` (1 s in the paper) are brief contact interruptions, not coasts. Pure: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class CoastSegment:
    """Rows ``[start, stop)`` of a log that form one coast."""

    start: int
    stop: int
    start_s: float
    duration_s: float


def coast_segments(
    time_s: ArrayLike,
    force_counter: ArrayLike,
    confirmation_steps: int,
    min_duration_s: float = 1.0,
) -> tuple[list[CoastSegment], list[CoastSegment]]:
    """Coasts in a log, and the too-short ones (returned apart so a report can say why they were left out).

    Args:
        time_s: sample times (s), increasing.
        force_counter: the force confirmation counter per sample (steps).
        confirmation_steps: ``N_conf`` at the log's rate.
        min_duration_s: shortest coast kept (s).
    """
    t = np.asarray(time_s, dtype=float)
    saturated = np.asarray(force_counter, dtype=float) >= confirmation_steps
    n = len(t)
    coasts: list[CoastSegment] = []
    short: list[CoastSegment] = []
    # Falling edges: saturated at k-1, not at k.
    starts = np.flatnonzero(saturated[:-1] & ~saturated[1:]) + 1
    for start in starts:
        later = np.flatnonzero(saturated[start:])
        stop = int(start + later[0]) if later.size else n
        duration = float(t[stop - 1] - t[start]) + (float(np.median(np.diff(t))) if n > 1 else 0.0)
        seg = CoastSegment(int(start), stop, float(t[start]), duration)
        (coasts if duration >= min_duration_s else short).append(seg)
    return coasts, short
