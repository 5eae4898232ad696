"""The operator's pushes on the mock-up (scenario ``pushes``): the external wrench at each instant. No I/O.

``w_ext(t) = Σ s(t)·[F, (R·p) × F + τ]`` (world axes, about the TCP) over the pushes active at ``t``, with ``s`` over
``[start_s, start_s + duration_s)`` (``u`` the fraction of the push elapsed, ``T`` its duration) one of

* ``half_sine``: ``sin(π u)``, impulse ``(2/π)·T·F``;
* ``raised_cosine``: ``(1 − cos(2π u))/2``, impulse ``T·F/2``, zero slope at both ends (a hand's smooth push);
* ``constant``: 1, impulse ``T·F``;

``p`` the push point in ``{T}`` (default the CoM) and ``R`` the flange rotation. About the CoM the push's torque is
``R·(p − c) × F + τ``.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from control.config import Push
from control.payload import external_wrench_at_tcp
from control.robot.sim.faults import TIME_EPS


def push_shape(profile: str, u: float) -> float:
    """The push's force fraction ``s(u)`` at the fraction ``u ∈ [0, 1)`` of its duration (module docstring)."""
    if profile == "half_sine":
        return math.sin(math.pi * u)
    if profile == "raised_cosine":
        return 0.5 * (1.0 - math.cos(2.0 * math.pi * u))
    return 1.0


class OperatorPushes:
    """The scenario's pushes on a mock-up whose CoM is ``com`` (m, in {T})."""

    def __init__(self, pushes: Sequence[Push], com: NDArray[np.float64]) -> None:
        self.pushes: tuple[Push, ...] = tuple(pushes)
        self._com = com

    def set_com(self, com: NDArray[np.float64]) -> None:
        """The mock-up's CoM after a body was attached: a push without a ``point`` goes through the new one."""
        self._com = np.asarray(com, dtype=float).copy()

    def __bool__(self) -> bool:
        return bool(self.pushes)

    def acting_within(self, t0: float, t1: float) -> bool:
        """Whether a push acts at some instant of ``[t0, t1]`` (s): outside, :meth:`wrench` is zero throughout."""
        return any(p.start_s - TIME_EPS <= t1 and t0 < p.start_s + p.duration_s - TIME_EPS for p in self.pushes)

    def wrench(self, t: float, rot: NDArray[np.float64]) -> NDArray[np.float64]:
        """The summed external wrench at ``t`` (s) for the flange rotation ``rot`` (N, N·m)."""
        total = np.zeros(6)
        for push in self.pushes:
            dt = t - push.start_s
            if dt < -TIME_EPS or dt >= push.duration_s - TIME_EPS:
                continue
            dt = max(dt, 0.0)
            s = push_shape(push.profile, dt / push.duration_s)
            point = self._com if push.point is None else push.point
            total += s * external_wrench_at_tcp(push.force, point, rot)
            total[3:] += s * np.asarray(push.torque, dtype=float)
        return total
