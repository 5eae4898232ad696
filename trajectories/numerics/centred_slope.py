"""Accelerations for the online estimator, causally, from the sampled speed: a centred least-squares slope.

Over a window of ``W = 2h + 1`` samples of a speed ``v`` (m/s or rad/s, world) at spacing ``dt`` (s) the slope at the
window's centre is::

    a_c = Σ_{k=−h}^{h} k·v_{c+k} / (dt · Σ k²)

exact for a speed that is a quadratic in time (the quadratic term is even and cancels), with noise 1σ
``σ_v / (dt·√(Σ k²))``. The estimate is available ``h`` samples late, so everything else the regressor takes (the
rotation, ω, the wrench) is delayed by the same ``h`` samples: the sample handed out is the window's centre, and
the identification sees a consistent, slightly late, record (20 ms at 500 Hz and ``h = 10``: irrelevant to the
parameters, which are constant).

Pure math: no I/O.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

HALF_SPAN_S = 0.02
"""``h·dt`` (s): the window spans 40 ms whatever the rate. Longer, the slope smooths over the kinks of the motion a
grasped part's weight gives the body before it is identified (the velocity cap, the rewind): over 168 ms at 125 Hz
(``h = 10``) that misfit reached 3.4 N RMS and put the new CoM 15–20 mm off at 3 s; shorter, the noise
``σ_v/(dt·√(Σk²))`` of a noisy measured speed grows (IV keeps it unbiased; the residual widens the σ)."""
DEFAULT_HALF_WINDOW = 10
"""``h`` (samples) of the default window: 21 samples, 40 ms at 500 Hz (:data:`HALF_SPAN_S`)."""


def half_window_for(rate_hz: float) -> int:
    """``h`` for a rate (Hz): :data:`HALF_SPAN_S` in samples, at least 2 (5 samples: 2 at 125 Hz, 10 at 500 Hz)."""
    return max(2, int(round(HALF_SPAN_S * float(rate_hz))))


class CentredSlope:
    """Feed ``(speed (k,), payload)`` per sample; get ``(slope (k,), payload of the centre sample)`` once ``2h + 1``
    samples are in, else None. ``payload`` is whatever must stay aligned with the slope (rotation, ω, wrench)."""

    def __init__(self, dt: float, half_window: int = DEFAULT_HALF_WINDOW) -> None:
        if dt <= 0 or half_window < 1:
            raise ValueError(f"need dt > 0 and half_window ≥ 1, got {dt}, {half_window}")
        self.half_window = half_window
        k = np.arange(-half_window, half_window + 1, dtype=float)
        self._weights = k / (dt * float(k @ k))
        self._speeds: deque[NDArray[np.float64]] = deque(maxlen=2 * half_window + 1)
        self._payloads: deque[object] = deque(maxlen=2 * half_window + 1)

    def reset(self) -> None:
        """Forget the window (after a gap in the samples: the slope would straddle it)."""
        self._speeds.clear()
        self._payloads.clear()

    def push(self, speed: NDArray[np.float64], payload: object) -> tuple[NDArray[np.float64], object] | None:
        self._speeds.append(np.asarray(speed, dtype=float))
        self._payloads.append(payload)
        if len(self._speeds) < self._speeds.maxlen:  # type: ignore[operator]
            return None
        return self._weights @ np.asarray(self._speeds), self._payloads[self.half_window]
