"""The robot's limits every trajectory and every commanded pose is checked against, and the error a refusal raises.

Pure data, no I/O: :func:`control.config.load_robot_limits` builds a :class:`RobotLimits` from ``configs/robot.yaml``
(validating every value); :mod:`trajectories.preflight` and the excitation designer (:mod:`ident.design`) read it.
Units SI; positions are of the flange origin in the world frame ``{W}`` (``docs/reference/conventions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


class PreflightError(ValueError):
    """A trajectory or commanded pose breaks a limit. The message says which limit, where, and by how much."""


@dataclass(frozen=True)
class RobotLimits:
    """Limits every trajectory and every commanded pose is checked against before it is sent."""

    home_q: NDArray[np.float64]
    workspace_min: NDArray[np.float64]  # m, {W}, flange origin
    workspace_max: NDArray[np.float64]
    max_tcp_speed: float  # m/s
    max_tcp_acceleration: float  # m/s²
    max_tcp_angular_speed: float  # rad/s
    max_tcp_angular_acceleration: float  # rad/s²
    joint_speed_max: NDArray[np.float64]  # rad/s
    joint_position_min: NDArray[np.float64]  # rad
    joint_position_max: NDArray[np.float64]  # rad
    singularity_margin: float  # rad: elbow q3 and wrist q5 kept this far from 0 / ±π
    payload_radius: float = 0.0  # m: the mock-up's extent about the flange origin; workspace_min/max already shrunk by it
    joint_acceleration_max: NDArray[np.float64] = field(default_factory=lambda: np.full(6, 20.0))  # rad/s²

    def in_workspace(self, position: NDArray[np.float64]) -> bool:
        """Whether a flange position (m, ``{W}``) is inside the (already shrunk) workspace box."""
        return bool(np.all(position >= self.workspace_min) and np.all(position <= self.workspace_max))
