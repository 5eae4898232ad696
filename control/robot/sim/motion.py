"""What every arm motion model shares: the motion modes, the joint-limit checks, and the flange's instant from the
joints (one pinocchio pass). No I/O.

The flange's instant: ``R``, ``p``, the twist ``[v, ω]`` and the classical acceleration ``[a_o, α]`` of the TCP
frame from ``(q, q̇, q̈)`` (world axes, ``LOCAL_WORLD_ALIGNED``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from trajectories.ur10e import UR10eModel

IDLE, SERVO, MOVE, STOP = "idle", "servo", "move", "stop"


class JointLimitError(Exception):
    """A commanded target lies beyond a joint position limit: the engine answers with a protective stop."""


class ArmInstant(NamedTuple):
    """The flange at one instant: ``R``, ``p`` (views into the kinematics: use at once), ``[v, ω]``, ``[a_o, α]``
    (world axes, classical), the true wrench on the flange (the mock-up and the pushes, about the TCP) and the
    pushes' external wrench alone (ground truth)."""

    rot: NDArray[np.float64]
    pos: NDArray[np.float64]
    twist: NDArray[np.float64]
    accel: NDArray[np.float64]
    wrench: NDArray[np.float64]
    external: NDArray[np.float64]


def flange_motion(kin: UR10eModel, q: NDArray[np.float64], qd: NDArray[np.float64], qdd: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(R, p, [v, ω], [a_o, α])`` of the flange for ``(q, q̇, q̈)`` (rad, rad/s, rad/s²), one pinocchio pass.

    ``R`` and ``p`` are views into ``kin.data`` (overwritten by the next pinocchio pass: use them at once); the
    twist and the acceleration are fresh arrays.
    """
    acc = kin.tcp_acceleration(q, qd, qdd)
    placement = kin.data.oMf[kin.tool_frame]
    velocity = pin.getFrameVelocity(kin.model, kin.data, kin.tool_frame, pin.LOCAL_WORLD_ALIGNED)
    # Motion.vector is a view with no reference to its Motion: copy while `velocity` is alive.
    twist = velocity.vector.copy()
    return placement.rotation, placement.translation, twist, acc


class JointLimits:
    """The UR10e's joint position ranges and speed limits (rad, rad/s), as plain lists for the per-tick checks."""

    def __init__(self, kin: UR10eModel) -> None:
        self.pos_min = np.asarray(kin.limits.position_min, dtype=float)
        self.pos_max = np.asarray(kin.limits.position_max, dtype=float)
        self.speed_max = np.asarray(kin.limits.speed_max, dtype=float)
        self.pos_min_list = self.pos_min.tolist()
        self.pos_max_list = self.pos_max.tolist()
        self.speed_max_list = self.speed_max.tolist()

    def within(self, q: NDArray[np.float64]) -> bool:
        """Every joint within its position range."""
        return not ((q < self.pos_min).any() or (q > self.pos_max).any())

    def within_positions(self, q: NDArray[np.float64]) -> bool:
        """As :meth:`within`, in plain floats (cheaper for one 6-vector in the servo's µs budget)."""
        lo, hi = self.pos_min_list, self.pos_max_list
        return all(lo[i] <= x <= hi[i] for i, x in enumerate(q.tolist()))

    def violation(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> str:
        """Why joints ``q, q̇`` are beyond a position range or faster than a speed limit ("" when they are not)."""
        # Plain floats: one pass over 6 joints costs less than the numpy comparisons it replaces.
        lo, hi, vmax = self.pos_min_list, self.pos_max_list, self.speed_max_list
        for i, (x, xd) in enumerate(zip(q.tolist(), qd.tolist())):
            if x < lo[i] or x > hi[i]:
                return f"joint {i + 1} position limit: q = {x:.4f} rad"
            if xd > vmax[i] or xd < -vmax[i]:
                return f"joint {i + 1} speed limit: |q̇| = {abs(xd):.3f} > {vmax[i]:.3f} rad/s"
        return ""
