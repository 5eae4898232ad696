"""The mock-up as a rigid payload: inertial parameters and the wrench it exerts on the flange.

One definition of the inertial-parameter conventions (``docs/reference/conventions.md``):

* Users see mass ``m`` (kg), CoM ``c`` (m, ``{T}``) and inertia ``I_c`` (kg·m², about the CoM, ``{T}`` axes).
* Regressors use pinocchio's 10-vector about the flange origin
  ``π = [m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` with ``I_o = I_c + m·S(c)ᵀS(c)``.
  Convert only through :meth:`InertialParams.to_vector` / :meth:`InertialParams.from_vector`.

Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import GRAVITY, skew

INERTIAL_PARAMETER_NAMES: tuple[str, ...] = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Names of the 10 inertial parameters π of :meth:`InertialParams.to_vector`, pinocchio's order (about the flange
origin); the regressor's columns (:data:`ident.regressor.PARAMETER_NAMES`) start with them."""

PAPER_NOISE_STD = np.array([0.3, 0.3, 0.3, 0.02, 0.02, 0.02])
"""The paper's F/T sensor noise floor, 1σ per ``{T}`` channel (N, N·m): 0.9 N and 0.06 N·m at 3σ."""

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
        io = inertia_from_six(v[4:10])
        s = skew(com)
        return cls(mass, com, io - mass * (s.T @ s))

    def principal(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Principal moments (ascending, kg·m²) and axes (columns, ``{T}`` axes, right-handed)."""
        moments, axes = np.linalg.eigh(self.inertia)
        if np.linalg.det(axes) < 0.0:
            axes[:, 2] = -axes[:, 2]
        return moments, axes

    def pseudo_inertia(self) -> NDArray[np.float64]:
        """4×4 pseudo-inertia of these parameters (:func:`pseudo_inertia`)."""
        return pseudo_inertia(self.to_vector())

    def is_physically_consistent(self, tolerance: float = 0.0) -> bool:
        """True when the pseudo-inertia is positive definite (smallest eigenvalue > ``tolerance``).

        At ``tolerance`` 0 it is decided without eigenvalues, in plain floats (cheap enough for the control loop,
        where the online identification's switch checks each new body): ``J = [[Σ_c + m·c·cᵀ, m·c], [m·cᵀ, m]]``
        is positive definite exactly when ``m > 0`` and its Schur complement ``Σ_c = ½·tr(I_c)·1 − I_c`` is, which
        Sylvester's leading minors decide."""
        if not (np.all(np.isfinite(self.inertia)) and np.all(np.isfinite(self.com)) and np.isfinite(self.mass)):
            return False
        if tolerance != 0.0:
            return bool(np.linalg.eigvalsh(self.pseudo_inertia())[0] > tolerance)
        if not self.mass > 0.0:
            return False
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = self.inertia.tolist()
        half = 0.5 * (ixx + iyy + izz)
        a, b, c = half - ixx, half - iyy, half - izz  # Σ_c = [[a, −ixy, −ixz], [−ixy, b, −iyz], [−ixz, −iyz, c]]
        minor2 = a * b - ixy * ixy
        det = a * (b * c - iyz * iyz) + ixy * (-ixy * c - iyz * ixz) - ixz * (ixy * iyz + b * ixz)
        return a > 0.0 and minor2 > 0.0 and det > 0.0


def combined_body(*bodies: InertialParams) -> InertialParams:
    """Rigidly joined bodies as one: their π vectors about the flange origin add (mass, first moment ``m·c`` and
    inertia about the origin are sums over the bodies' mass elements), so ``m = Σ m_i``, ``c = Σ m_i c_i / m`` and
    ``I_c`` by the parallel-axis theorem."""
    return InertialParams.from_vector(np.sum([b.to_vector() for b in bodies], axis=0))


def inertia_from_six(six: ArrayLike) -> NDArray[np.float64]:
    """The symmetric 3×3 inertia of its six entries in π's order, ``[Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (kg·m²)."""
    v = np.asarray(six, dtype=float).reshape(6)
    return np.array([[v[0], v[1], v[3]], [v[1], v[2], v[4]], [v[3], v[4], v[5]]])


def pseudo_inertia(pi: ArrayLike) -> NDArray[np.float64]:
    """4×4 pseudo-inertia ``J = [[Σ, h], [hᵀ, m]]`` of a 10-vector π (:data:`INERTIAL_PARAMETER_NAMES`), with
    ``Σ = ½·tr(I_o)·1 − I_o`` and ``h = m·c`` (kg, kg·m, kg·m²; no division by the mass, so π need not be a body).
    π is physically consistent exactly when ``J`` is positive definite."""
    v = np.asarray(pi, dtype=float).reshape(10)
    io = inertia_from_six(v[4:10])
    j = np.zeros((4, 4))
    j[:3, :3] = 0.5 * np.trace(io) * np.eye(3) - io
    j[:3, 3] = j[3, :3] = v[1:4]
    j[3, 3] = v[0]
    return j


def cross3(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    """``a × b`` of two 3-vectors in plain floats: numpy's per-call overhead on 3-vectors dominates the
    simulator's tick and the improved push phase's step."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


def gravity_wrench(mass: float, com_tcp: ArrayLike, rotation: ArrayLike, gravity: ArrayLike = GRAVITY) -> NDArray[np.float64]:
    """Static reading of a payload on the flange: ``[m·g, (R·c) × m·g]`` (N, N·m; world axes, about the TCP).

    This is also what the UR controller subtracts for a configured payload ``(mass, com_tcp)``.
    """
    g = np.asarray(gravity, dtype=float)
    c_w = np.asarray(rotation, dtype=float) @ np.asarray(com_tcp, dtype=float)
    if c_w.shape != (3,):  # stacked rotations (N, 3, 3)
        force = np.broadcast_to(mass * g, c_w.shape)
        return np.concatenate([force, np.cross(c_w, force)], axis=-1)
    f0, f1, f2 = (mass * g).tolist()
    c0, c1, c2 = c_w.tolist()
    return np.array([f0, f1, f2, c1 * f2 - c2 * f1, c2 * f0 - c0 * f2, c0 * f1 - c1 * f0])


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
    # Plain-float arithmetic: the same formulas as the docstring, written out because numpy's per-call overhead on
    # 3-vectors dominates every 2 ms tick of the simulator (benchmarks/sim_step.py).
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(rotation, dtype=float).tolist()
    cx, cy, cz = params.com.tolist()
    (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = params.inertia.tolist()
    w0, w1, w2 = np.asarray(omega, dtype=float).tolist()
    l0, l1, l2 = np.asarray(alpha, dtype=float).tolist()
    a0, a1, a2 = np.asarray(accel_origin, dtype=float).tolist()
    g0, g1, g2 = np.asarray(gravity, dtype=float).tolist()
    m = params.mass
    # c_w = R c
    c0 = r00 * cx + r01 * cy + r02 * cz
    c1 = r10 * cx + r11 * cy + r12 * cz
    c2 = r20 * cx + r21 * cy + r22 * cz
    # ω × c_w, then ω × (ω × c_w)
    u0, u1, u2 = w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0
    # a_c = a_o + α × c_w + ω × (ω × c_w)
    ac0 = a0 + (l1 * c2 - l2 * c1) + (w1 * u2 - w2 * u1)
    ac1 = a1 + (l2 * c0 - l0 * c2) + (w2 * u0 - w0 * u2)
    ac2 = a2 + (l0 * c1 - l1 * c0) + (w0 * u1 - w1 * u0)
    f0, f1, f2 = m * (g0 - ac0), m * (g1 - ac1), m * (g2 - ac2)

    def i_world(x0: float, x1: float, x2: float) -> tuple[float, float, float]:
        """``I_w x = R (I_c (Rᵀ x))``."""
        y0 = r00 * x0 + r10 * x1 + r20 * x2
        y1 = r01 * x0 + r11 * x1 + r21 * x2
        y2 = r02 * x0 + r12 * x1 + r22 * x2
        z0 = i00 * y0 + i01 * y1 + i02 * y2
        z1 = i10 * y0 + i11 * y1 + i12 * y2
        z2 = i20 * y0 + i21 * y1 + i22 * y2
        return (r00 * z0 + r01 * z1 + r02 * z2, r10 * z0 + r11 * z1 + r12 * z2, r20 * z0 + r21 * z1 + r22 * z2)

    ia0, ia1, ia2 = i_world(l0, l1, l2)
    iw0, iw1, iw2 = i_world(w0, w1, w2)
    # τ = c_w × F − (I_w α + ω × I_w ω)
    t0 = (c1 * f2 - c2 * f1) - (ia0 + (w1 * iw2 - w2 * iw1))
    t1 = (c2 * f0 - c0 * f2) - (ia1 + (w2 * iw0 - w0 * iw2))
    t2 = (c0 * f1 - c1 * f0) - (ia2 + (w0 * iw1 - w1 * iw0))
    wrench = np.array([f0, f1, f2, t0, t1, t2])
    if external_wrench is not None:
        wrench += np.asarray(external_wrench, dtype=float)
    return wrench


_NO_GRAVITY = np.zeros(3)


def inertial_reaction(params: InertialParams, rotation: ArrayLike, accel_origin: ArrayLike, omega: ArrayLike,
                      alpha: ArrayLike) -> NDArray[np.float64]:
    """The wrench the payload's own inertia takes out of a push (world axes, torque about the TCP).

    ``w = [m a_c, c_w × m a_c + I_w α + ω × I_w ω]``: :func:`sensor_wrench` without gravity, negated. With the UR
    payload configured to ``params`` the sensor reads ``w_ext − w``; adding ``w`` back gives the external wrench.
    Arguments as :func:`sensor_wrench`.
    """
    return -sensor_wrench(params, rotation, accel_origin, omega, alpha, gravity=_NO_GRAVITY)


def external_wrench_at_tcp(force_world: ArrayLike, point_tcp: ArrayLike, rotation: ArrayLike) -> NDArray[np.float64]:
    """A force applied at a point of the mock-up, as a wrench about the TCP: ``[F, (R·p) × F]`` (world axes)."""
    f = np.asarray(force_world, dtype=float)
    r_w = np.asarray(rotation, dtype=float) @ np.asarray(point_tcp, dtype=float)
    if f.shape != (3,) or r_w.shape != (3,):  # stacked samples (N, 3)
        return np.concatenate([f, np.cross(r_w, f)], axis=-1)
    return np.concatenate([f, cross3(r_w.tolist(), f.tolist())])
