"""What the 3D view draws, as plain geometry: the UR10e's links, the mock-up's box, the workspace box, the body's
path coloured by speed and the wrench arrows. Pure: no I/O, no viser (the server turns these into scene nodes).

Everything is in the world frame ``{W}`` (the robot base, conventions), metres; orientations are unit quaternions
``wxyz`` (viser's order).

* Links: the segments between consecutive joint origins of the project's own pinocchio model
  (:func:`trajectories.ur10e.build_model`), ending at the flange ``tool0``; each drawn as a square rod.
* Mock-up: the solid box with the payload's mass and principal moments, ``a_i = √(6 (I_j + I_k − I_i) / m)`` along
  principal axis ``i`` (a box's ``I_i = m (a_j² + a_k²) / 12``), centred at the CoM ``p + R c`` and turned by
  ``R·E`` (``E`` the eigenvectors of ``I_c`` in ``{T}``, right-handed).
* Speed colours: a linear blue → red ramp over ``[0, v_max]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from control.payload import InertialParams
from trajectories.frames import rotvec_to_matrix
from trajectories.ur10e import build_model

MIN_BOX_EDGE_M = 0.02
"""Shortest edge drawn for the mock-up (m): moments that describe no real box still give a visible one."""


def quaternion_wxyz(rotation: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion ``[w, x, y, z]`` of a rotation matrix (viser's order; pinocchio's is ``xyzw``)."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs()  # x, y, z, w
    return np.array([q[3], q[0], q[1], q[2]])


def pose_matrix(pose: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(R, p)`` of a ``[x, y, z, rx, ry, rz]`` pose (m, rotation vector in rad)."""
    v = np.asarray(pose, dtype=float)
    return rotvec_to_matrix(v[3:]), v[:3].copy()


class ArmGeometry:
    """The UR10e's joint origins for a joint vector, from the project's kinematic model. Not thread-safe."""

    def __init__(self) -> None:
        self.model = build_model()
        self.data = self.model.createData()
        self.tool = self.model.getFrameId("tool0")

    def points(self, q: ArrayLike) -> NDArray[np.float64]:
        """(7, 3): the six joint origins then the flange origin (m, ``{W}``)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        pts = [self.data.oMi[j].translation.copy() for j in range(1, self.model.njoints)]
        pts.append(self.data.oMf[self.tool].translation.copy())
        return np.array(pts)


@dataclass(frozen=True)
class Rod:
    """A square rod from ``start`` to ``end``: the box ``(width, width, length)`` at ``centre`` turned by ``wxyz``."""

    centre: NDArray[np.float64]
    wxyz: NDArray[np.float64]
    length: float


def rod_between(start: ArrayLike, end: ArrayLike) -> Rod:
    """The rod whose local z axis runs from ``start`` to ``end`` (m); a zero-length one keeps the identity turn."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    d = b - a
    length = float(np.linalg.norm(d))
    if length < 1e-9:
        return Rod(a, np.array([1.0, 0.0, 0.0, 0.0]), 0.0)
    rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), d / length).matrix()
    return Rod(0.5 * (a + b), quaternion_wxyz(rot), length)


def arm_rods(points: ArrayLike) -> list[Rod]:
    """One rod per link between consecutive :meth:`ArmGeometry.points` (zero-length links included, length 0)."""
    p = np.asarray(points, dtype=float)
    return [rod_between(p[i], p[i + 1]) for i in range(len(p) - 1)]


@dataclass(frozen=True)
class MockupShape:
    """The mock-up's box in ``{T}``: edge lengths along its principal axes and those axes (columns, right-handed)."""

    dimensions: NDArray[np.float64]  # (3,) m
    axes: NDArray[np.float64]  # (3, 3) columns = principal axes in {T}
    com: NDArray[np.float64]  # (3,) m in {T}


def mockup_shape(payload: InertialParams) -> MockupShape:
    """The solid box of the payload's mass and principal moments (module docstring)."""
    moments, axes = np.linalg.eigh(payload.inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    i1, i2, i3 = moments
    squares = 6.0 / max(payload.mass, 1e-9) * np.array([i2 + i3 - i1, i1 + i3 - i2, i1 + i2 - i3])
    dims = np.sqrt(np.clip(squares, MIN_BOX_EDGE_M**2, None))
    return MockupShape(dims, axes, payload.com.copy())


def mockup_pose(shape: MockupShape, flange_pose: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World ``(centre, wxyz)`` of the mock-up box when the flange is at ``flange_pose`` (CoM ``p + R c``)."""
    rot, pos = pose_matrix(flange_pose)
    return pos + rot @ shape.com, quaternion_wxyz(rot @ shape.axes)


def box_edges(lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """(12, 2, 3): the edges of the axis-aligned box ``[lower, upper]`` (m) as line segments."""
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    corners = np.array([[(hi if (k >> i) & 1 else lo)[i] for i in range(3)] for k in range(8)])
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
    return np.array([[corners[a], corners[b]] for a, b in edges])


def speed_colours(speed: ArrayLike, v_max: float) -> NDArray[np.float64]:
    """(N, 3) RGB in [0, 1]: blue at rest to red at ``v_max`` (m/s) and above."""
    s = np.clip(np.asarray(speed, dtype=float) / max(v_max, 1e-12), 0.0, 1.0)
    s = np.nan_to_num(s)
    return np.column_stack([s, 0.25 * np.ones_like(s), 1.0 - s])


def path_segments(points: ArrayLike) -> NDArray[np.float64]:
    """(N−1, 2, 3): a polyline as consecutive segments (what viser's line-segment node takes)."""
    p = np.asarray(points, dtype=float)
    return np.stack([p[:-1], p[1:]], axis=1)


def arrow(origin: ArrayLike, vector: ArrayLike, scale: float) -> NDArray[np.float64]:
    """(1, 2, 3): the segment from ``origin`` (m) along ``vector·scale`` (e.g. N × m/N)."""
    o = np.asarray(origin, dtype=float)
    return np.array([[o, o + scale * np.asarray(vector, dtype=float)]])
