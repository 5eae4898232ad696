"""The operator's pushes on the mock-up (scenario ``pushes``): the external wrench at each instant. No I/O.

``w_ext(t) = Σ s(t)·[F, (R·p) × F + τ]`` (world axes, about the TCP) over the pushes active at ``t``, with ``s`` a
half sine or 1 over ``[start_s, start_s + duration_s)``, ``p`` the push point in ``{T}`` (default the CoM) and ``R``
the flange rotation.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from control.config import Push
from control.payload import external_wrench_at_tcp
from control.robot.sim.faults import TIME_EPS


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

    def wrench(self, t: float, rot: NDArray[np.float64]) -> NDArray[np.float64]:
        """The summed external wrench at ``t`` (s) for the flange rotation ``rot`` (N, N·m)."""
        total = np.zeros(6)
        for push in self.pushes:
            dt = t - push.start_s
            if dt < -TIME_EPS or dt >= push.duration_s - TIME_EPS:
                continue
            dt = max(dt, 0.0)
            s = math.sin(math.pi * dt / push.duration_s) if push.profile == "half_sine" else 1.0
            point = self._com if push.point is None else push.point
            total += s * external_wrench_at_tcp(push.force, point, rot)
            total[3:] += s * np.asarray(push.torque, dtype=float)
        return total
