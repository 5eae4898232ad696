"""The mock-up as a rigid payload: inertial parameters and the wrench it exerts on the flange.

One definition of the inertial-parameter conventions (``shared/docs/conventions.md``):

* Users see mass ``m`` (kg), CoM ``c`` (m, ``{T}``) and inertia ``I_c`` (kg·m², about the CoM, ``{T}`` axes).
* Regressors use pinocchio's 10-vector about the flange origin
  ``π = [m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` with ``I_o = I_c + m·S(c)ᵀS(c)``.
  Convert only through :meth:`InertialParams.to_vector` / :meth:`InertialParams.from_vector`.

Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import GRAVITY, skew

PARAMETER_NAMES: tuple[str, ...] = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Names of the 10 inertial parameters in pinocchio's order (about the flange origin)."""


@dataclass(frozen=True)
class InertialParams:
    """Mass (kg), CoM in ``{T}`` (m) and inertia about the CoM in ``{T}`` axes (kg·m²)."""

    mass: float
    com: NDArray[np.float64]
    inertia: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "com", np.asarray(self.com, dtype=float).reshape(3))
        inertia = np.asarray(self.inertia, dtype=float)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        if inertia.shape != (3, 3):
            raise ValueError(f"inertia must be a 3×3 matrix or 3 diagonal moments, got shape {inertia.shape}")
        object.__setattr__(self, "inertia", 0.5 * (inertia + inertia.T))

    def inertia_origin(self) -> NDArray[np.float64]:
        """Inertia about the flange origin, ``{T}`` axes: ``I_o = I_c + m·S(c)ᵀS(c)`` (kg·m²)."""
        s = skew(self.com)
        return self.inertia + self.mass * (s.T @ s)

    def to_vector(self) -> NDArray[np.float64]:
        """Pinocchio-ordered 10-vector about the flange origin (see module docstring)."""
        io = self.inertia_origin()
        h = self.mass * self.com
        return np.array([self.mass, h[0], h[1], h[2], io[0, 0], io[0, 1], io[1, 1], io[0, 2], io[1, 2], io[2, 2]])

    @classmethod
    def from_vector(cls, pi: ArrayLike) -> "InertialParams":
        """Inverse of :meth:`to_vector`. Requires ``m ≠ 0``."""
        v = np.asarray(pi, dtype=float).reshape(10)
        mass = v[0]
        if mass == 0.0:
            raise ValueError("cannot recover a CoM from a zero mass")
        com = v[1:4] / mass
        io = np.array([[v[4], v[5], v[7]], [v[5], v[6], v[8]], [v[7], v[8], v[9]]])
        s = skew(com)
        return cls(mass, com, io - mass * (s.T @ s))

    def principal(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Principal moments (ascending, kg·m²) and axes (columns, ``{T}`` axes, right-handed)."""
        moments, axes = np.linalg.eigh(self.inertia)
        if np.linalg.det(axes) < 0.0:
            axes[:, 2] = -axes[:, 2]
        return moments, axes

    def pseudo_inertia(self) -> NDArray[np.float64]:
        """4×4 pseudo-inertia ``J = [[Σ, h], [hᵀ, m]]``, ``Σ = ½·tr(I_o)·1 − I_o``, ``h = m·c``."""
        io = self.inertia_origin()
        sigma = 0.5 * np.trace(io) * np.eye(3) - io
        h = self.mass * self.com
        j = np.zeros((4, 4))
        j[:3, :3] = sigma
        j[:3, 3] = h
        j[3, :3] = h
        j[3, 3] = self.mass
        return j

    def is_physically_consistent(self, tolerance: float = 0.0) -> bool:
        """True when the pseudo-inertia is positive definite (smallest eigenvalue > ``tolerance``)."""
        if not (np.all(np.isfinite(self.inertia)) and np.all(np.isfinite(self.com)) and np.isfinite(self.mass)):
            return False
        return bool(np.linalg.eigvalsh(self.pseudo_inertia())[0] > tolerance)


def gravity_wrench(mass: float, com_tcp: ArrayLike, rotation: ArrayLike, gravity: ArrayLike = GRAVITY) -> NDArray[np.float64]:
    """Static reading of a payload on the flange: ``[m·g, (R·c) × m·g]`` (N, N·m; world axes, about the TCP).

    This is also what the UR controller subtracts for a configured payload ``(mass, com_tcp)``.
    """
    g = np.asarray(gravity, dtype=float)
    c_w = np.asarray(rotation, dtype=float) @ np.asarray(com_tcp, dtype=float)
    force = mass * g
    return np.concatenate([force, np.cross(c_w, force)])


def sensor_wrench(
    params: InertialParams,
    rotation: ArrayLike,
    accel_origin: ArrayLike,
    omega: ArrayLike,
    alpha: ArrayLike,
    external_wrench: ArrayLike | None = None,
    gravity: ArrayLike = GRAVITY,
) -> NDArray[np.float64]:
    """Wrench the payload exerts on the flange (world axes, torque about the TCP), payload not compensated.

    With ``c_w = R c``, ``I_w = R I_c Rᵀ`` and CoM acceleration ``a_c = a_o + α × c_w + ω × (ω × c_w)``:

    * ``F = m (g − a_c) + F_ext``  (N)
    * ``τ = c_w × m (g − a_c) − (I_w α + ω × I_w ω) + τ_ext``  (N·m), ``τ_ext`` about the TCP.

    Args:
        params: the payload's inertial parameters.
        rotation: ``R`` of ``{T}`` in ``{W}``.
        accel_origin: classical acceleration of the flange origin ``a_o`` (m/s², world).
        omega: angular velocity ``ω`` (rad/s, world).
        alpha: angular acceleration ``α`` (rad/s², world).
        external_wrench: ``[F_ext, τ_ext]`` applied to the payload by the world (world axes, about the TCP).
        gravity: gravity vector (m/s², world).
    """
    rm = np.asarray(rotation, dtype=float)
    w = np.asarray(omega, dtype=float)
    al = np.asarray(alpha, dtype=float)
    c_w = rm @ params.com
    i_w = rm @ params.inertia @ rm.T
    a_c = np.asarray(accel_origin, dtype=float) + np.cross(al, c_w) + np.cross(w, np.cross(w, c_w))
    f_inertial = params.mass * (np.asarray(gravity, dtype=float) - a_c)
    torque = np.cross(c_w, f_inertial) - (i_w @ al + np.cross(w, i_w @ w))
    wrench = np.concatenate([f_inertial, torque])
    if external_wrench is not None:
        wrench = wrench + np.asarray(external_wrench, dtype=float)
    return wrench


def external_wrench_at_tcp(force_world: ArrayLike, point_tcp: ArrayLike, rotation: ArrayLike) -> NDArray[np.float64]:
    """A force applied at a point of the mock-up, as a wrench about the TCP: ``[F, (R·p) × F]`` (world axes)."""
    f = np.asarray(force_world, dtype=float)
    r_w = np.asarray(rotation, dtype=float) @ np.asarray(point_tcp, dtype=float)
    return np.concatenate([f, np.cross(r_w, f)])
