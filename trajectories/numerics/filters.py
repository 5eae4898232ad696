"""The zero-phase low-pass filter the identification and the analyses share. Pure math: no I/O.

A Butterworth filter run forward and backward (``sosfiltfilt``): no delay, DC gain 1, the response ``|H(f)|²`` of an
order-:data:`FILTER_ORDER` Butterworth at the cut-off. The same filter goes on the wrench and on the motion, so the
measurement and the regressor see the same frequency response.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import butter, sosfiltfilt

from trajectories.numerics.defaults import DEFAULT_CUTOFF_HZ, FILTER_ORDER



def lowpass(x: ArrayLike, rate_hz: float, cutoff_hz: float = DEFAULT_CUTOFF_HZ, order: int = FILTER_ORDER) -> NDArray[np.float64]:
    """Zero-phase Butterworth low-pass along axis 0 (``sosfiltfilt``); DC gain 1, no delay.

    The effective response is ``|H(f)|²`` of an order-``order`` Butterworth at ``cutoff_hz``.
    """
    arr = np.asarray(x, dtype=float)
    if cutoff_hz >= 0.5 * rate_hz:
        return arr.copy()
    sos = butter(order, cutoff_hz, btype="low", fs=rate_hz, output="sos")
    padlen = min(arr.shape[0] - 1, int(3 * rate_hz / cutoff_hz))
    return sosfiltfilt(sos, arr, axis=0, padlen=padlen)


def edge_samples(rate_hz: float, cutoff_hz: float) -> int:
    """Samples dropped at each end: the filter's edge transient after two differentiations, ``2.5/f_c``
    (measured: below 0.1 % of the signal after that), and at least 5."""
    return max(5, int(np.ceil(2.5 * rate_hz / cutoff_hz)))
