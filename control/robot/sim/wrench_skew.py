"""The wrench–motion skew of the simulated sensor (``sensor.wrench_skew_s``). Pure computation, no I/O.

A real F/T sensor's samples reach the controller on their own path; nothing published says they are taken at the
instant of the encoder sample they are reported with (UR publishes no figure for it). With a skew ``s`` the
reading of instant ``t`` is the sensor's own sample of ``t − s`` — the true flange wrench in the sensor frame ``{T}``
then, ``w_T(t − s) = Bᵀ(t − s)·w(t − s)`` — put into world axes with the flange rotation of ``t`` as the controller
does with the pose it has: ``w_read(t) = B(t)·w_T(t − s)``, ``B = blockdiag(R, R)``. Between ticks the sample is
linear in time. Everything after it (bias, noise, zeroing, payload compensation) is the sensor model as before.
"""

from __future__ import annotations

import bisect

import numpy as np
from numpy.typing import NDArray


class WrenchSkew:
    """History of the true wrench in ``{T}``, one entry per evaluated tick, read ``skew_s`` late.

    Args:
        skew_s: the skew ``s`` (s, > 0).  tick_s: the tick (s): how much history is kept.
    """

    def __init__(self, skew_s: float, tick_s: float) -> None:
        self.skew_s = float(skew_s)
        self._keep = int(np.ceil(self.skew_s / tick_s)) + 4
        self._times: list[float] = []
        self._samples: list[NDArray[np.float64]] = []

    def record(self, t: float, rot: NDArray[np.float64], wrench: NDArray[np.float64]) -> None:
        """The true flange wrench of instant ``t`` (world axes, about the TCP) with the flange rotation ``R``."""
        if self._times and t <= self._times[-1]:
            return  # the same instant read again (a zeroing right after the tick's reading)
        self._times.append(float(t))
        self._samples.append(np.concatenate([rot.T @ wrench[:3], rot.T @ wrench[3:]]))
        if len(self._times) > self._keep:
            del self._times[0], self._samples[0]

    def read(self, t: float, rot: NDArray[np.float64]) -> NDArray[np.float64]:
        """``B(t)·w_T(t − s)``: the sample of ``t − s`` (linear between recorded instants; the oldest one before the
        history starts), in world axes with the rotation of ``t``."""
        times, samples = self._times, self._samples
        when = t - self.skew_s
        i = bisect.bisect_right(times, when + 1e-12)
        if i <= 0:
            w_t = samples[0]
        elif i >= len(times):
            w_t = samples[-1]
        else:
            t0, t1 = times[i - 1], times[i]
            f = (when - t0) / (t1 - t0)
            w_t = samples[i - 1] + max(0.0, f) * (samples[i] - samples[i - 1])
        return np.concatenate([rot @ w_t[:3], rot @ w_t[3:]])
