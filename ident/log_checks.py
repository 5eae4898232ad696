"""Checks every fit makes of a log it reads: its sample rate and the hash recorded beside the result. Reads files
(the hash); no math."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from control.logs import LogData, LogError

MAX_NAN_FRACTION = 0.01
"""At most this fraction of a log's rows may be NaN (they are dropped); more is a recording problem."""


def sha256_file(path: Path, block: int = 1 << 22) -> str:
    """The file's SHA-256 (hex): the fit records what it read."""
    h = hashlib.sha256()
    with path.open("rb") as handle:
        while True:
            chunk = handle.read(block)
            if not chunk:
                break
            h.update(chunk)
    return h.hexdigest()



def check_rate(log: LogData) -> float:
    """The log's sample rate (Hz, from the median period); one :class:`LogError` for too short a log or mixed rates."""
    t = log.time
    n = len(t)
    if n < 2:
        raise LogError(log.path, f"is too short: {n} sample(s)")
    dt = np.diff(t)
    rate = float(1.0 / np.median(dt))
    # A rate change inside one file (two recordings glued together, a changed frequency) breaks the filter.
    blocks = np.array_split(dt, min(10, max(1, len(dt) // 50)))
    meds = np.array([np.median(b) for b in blocks if len(b)])
    if meds.max() > 1.2 * meds.min():
        raise LogError(log.path, f"mixes sample rates ({1 / meds.max():.4g} Hz to {1 / meds.min():.4g} Hz in parts of "
                       "the file)", "record one rate per file, or split the file")
    return rate
