"""The F/T sensor's systematic errors that the payload model does not explain, and their correction.

Pure math, no I/O. The paper's Section 5 asks for "a learned correction capable of capturing ... the residual drag";
this is its linear-in-parameters form. Per channel ``j`` of the reading in the sensor frame ``{T}`` (``Fx, Fy, Fz``
in N, ``τx, τy, τz`` in N·m)::

    e_j(q̇, ĝ_T) = Σ_i C_ji·tanh(q̇_i/ε) + Σ_i V_ji·q̇_i + Σ_k G_jk·ĝ_T,k          ĝ_T = Rᵀ g/|g|

* ``C`` (6×6; N, N·m): Coulomb-like errors that follow the sign of joint ``i``'s speed (the joints' friction seen
  through the arm's internal force estimation); ``ε`` (rad/s) smooths the sign;
* ``V`` (6×6; N·s/rad, N·m·s/rad): viscous errors in each joint speed (near one pose they also carry a drag
  ``−k·v`` of the flange, since ``v = J·q̇``);
* ``G`` (6×3; N, N·m per unit gravity direction): configuration-dependent offsets. Some of its entries span what
  the payload's own gravity does: on the force rows the diagonal (``m·|g|·ĝ_T`` is a mass), on the torque rows the
  off-diagonal (``h × |g|ĝ_T`` with ``h = m·c`` is a first moment). With them in the model the fit
  (``ident fit --sensor-correction``, jointly) can tell the payload from such an offset only by the motion's
  accelerations, and its σ of the mass and CoM says so; without them a diagonal offset (a gravity compensation
  that depends on the configuration) would be taken for mass with a σ that it misses by many σ.

The feature vector of one sample is ``z = [tanh(q̇/ε) (6), q̇ (6), ĝ_T (3)]`` (15) and ``e = K·z`` with
``K = [C | V | G]`` (6×15). In world axes (torque about the TCP, as ``actual_TCP_force``) the correction of a reading
``w`` is ``w' = w − B·e``, ``B = blockdiag(R, R)``, ``R`` the flange rotation. A controller whose bias was
calibrated at rest at rotation ``R₀`` subtracts ``B·e(q̇, ĝ_T) − B₀·e(0, ĝ_T0)`` (:class:`SensorCorrector`), since
the bias already holds the correction's value at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import mul
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import GRAVITY

N_JOINTS = 6
N_FEATURES = 2 * N_JOINTS + 3
"""Features per sample: ``tanh(q̇/ε)`` (6), ``q̇`` (6), ``ĝ_T`` (3)."""
FEATURE_NAMES: tuple[str, ...] = tuple(f"sign(qd{i + 1})" for i in range(6)) + tuple(f"qd{i + 1}" for i in range(6)) \
    + ("gx", "gy", "gz")
DEFAULT_VELOCITY_TOLERANCE = 0.01  # rad/s: ε, well under the joint speeds of a sweep or a coast (≳ 0.03 rad/s)


_GRAVITY_DIR = tuple(float(x) for x in np.asarray(GRAVITY, dtype=float) / float(np.linalg.norm(GRAVITY)))


def gravity_direction_tcp(rotation: ArrayLike) -> NDArray[np.float64]:
    """``ĝ_T = Rᵀ g/|g|`` for rotations ``(…, 3, 3)`` (flange in world): the unit gravity direction in ``{T}``."""
    r = np.asarray(rotation, dtype=float)
    return np.einsum("...ij,i->...j", r, np.asarray(_GRAVITY_DIR))


def tcp_wrench_to_world(rotation: ArrayLike, wrench_tcp: ArrayLike) -> NDArray[np.float64]:
    """``B·w`` per row: wrenches ``(N, 6)`` in each row's ``{T}`` axes into world axes, ``B = blockdiag(R, R)``."""
    r = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
    w = np.asarray(wrench_tcp, dtype=float).reshape(-1, 6)
    return np.hstack([np.einsum("nij,nj->ni", r, w[:, :3]), np.einsum("nij,nj->ni", r, w[:, 3:])])


def features(joint_speed: ArrayLike, gravity_tcp: ArrayLike, velocity_tolerance: float) -> NDArray[np.float64]:
    """``z`` per sample ``(N, 15)`` from joint speeds ``(N, 6)`` (rad/s) and ``ĝ_T`` ``(N, 3)``."""
    qd = np.asarray(joint_speed, dtype=float).reshape(-1, N_JOINTS)
    g = np.asarray(gravity_tcp, dtype=float).reshape(-1, 3)
    return np.hstack([np.tanh(qd / velocity_tolerance), qd, g])


@dataclass(frozen=True, eq=False)
class SensorCorrection:
    """A fitted correction: ``K = [C | V | G]`` (6×15), ``ε`` (rad/s), and
    whether ``control run`` applies it (``apply``; validation reports the residual with and without either way).

    ``std`` (6×15, NaN where not a parameter or not determined) is the fit's 1σ and ``provenance`` what it was fitted
    from, both kept for the record."""

    coefficients: NDArray[np.float64]
    velocity_tolerance: float = DEFAULT_VELOCITY_TOLERANCE
    apply: bool = True
    std: NDArray[np.float64] | None = None
    provenance: dict | None = None  # type: ignore[type-arg]  # what it was fitted from (ident fit writes it)

    def __post_init__(self) -> None:
        k = np.asarray(self.coefficients, dtype=float).reshape(6, N_FEATURES).copy()
        if not np.all(np.isfinite(k)):
            raise ValueError("the correction's coefficients must be finite")
        if not (self.velocity_tolerance > 0.0 and math.isfinite(self.velocity_tolerance)):
            raise ValueError(f"velocity_tolerance must be > 0 rad/s, got {self.velocity_tolerance!r}")
        object.__setattr__(self, "coefficients", k)

    @property
    def coulomb(self) -> NDArray[np.float64]:
        return self.coefficients[:, :N_JOINTS]

    @property
    def viscous(self) -> NDArray[np.float64]:
        return self.coefficients[:, N_JOINTS:2 * N_JOINTS]

    @property
    def gravity(self) -> NDArray[np.float64]:
        return self.coefficients[:, 2 * N_JOINTS:]

    def error_tcp(self, joint_speed: ArrayLike, rotation: ArrayLike) -> NDArray[np.float64]:
        """``e`` ``(N, 6)`` in ``{T}`` (N, N·m) for joint speeds ``(N, 6)`` and flange rotations ``(N, 3, 3)``."""
        z = features(joint_speed, gravity_direction_tcp(rotation), self.velocity_tolerance)
        return z @ self.coefficients.T

    def error_world(self, joint_speed: ArrayLike, rotation: ArrayLike) -> NDArray[np.float64]:
        """``B·e`` ``(N, 6)`` in world axes (torque about the TCP), what :meth:`corrected` subtracts."""
        r = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
        return tcp_wrench_to_world(r, self.error_tcp(joint_speed, r))

    def corrected(self, wrench: ArrayLike, joint_speed: ArrayLike, rotation: ArrayLike) -> NDArray[np.float64]:
        """``w − B·e`` for world-axis readings ``(N, 6)``."""
        return np.asarray(wrench, dtype=float).reshape(-1, 6) - self.error_world(joint_speed, rotation)


class SensorCorrector:
    """The controller's per-step form of :class:`SensorCorrection` in plain floats (deterministic, a few µs).

    Args:
        correction: the fitted model.
        rotation0: the flange rotation (row-major 9 floats) where the bias was calibrated at rest.
    """

    __slots__ = ("_rows", "_eps", "_rest")

    def __init__(self, correction: SensorCorrection, rotation0: Sequence[float]) -> None:
        self._rows = tuple(tuple(float(x) for x in row) for row in correction.coefficients)
        self._eps = float(correction.velocity_tolerance)
        self._rest = (0.0,) * 6
        self._rest = self.world((0.0,) * 6, rotation0)

    def world(self, qd: Sequence[float], r: Sequence[float]) -> tuple[float, ...]:
        """``B·e(q̇, Rᵀĝ) − B₀·e(0, R₀ᵀĝ)`` (N, N·m; world axes) for joint speeds ``qd`` and rotation ``r``."""
        gx, gy, gz = _GRAVITY_DIR
        g_t = (r[0] * gx + r[3] * gy + r[6] * gz, r[1] * gx + r[4] * gy + r[7] * gz, r[2] * gx + r[5] * gy + r[8] * gz)
        eps = self._eps
        z = tuple(math.tanh(v / eps) for v in qd) + tuple(qd) + g_t
        e = [sum(map(mul, row, z)) for row in self._rows]
        f = (r[0] * e[0] + r[1] * e[1] + r[2] * e[2], r[3] * e[0] + r[4] * e[1] + r[5] * e[2],
             r[6] * e[0] + r[7] * e[1] + r[8] * e[2])
        t = (r[0] * e[3] + r[1] * e[4] + r[2] * e[5], r[3] * e[3] + r[4] * e[4] + r[5] * e[5],
             r[6] * e[3] + r[7] * e[4] + r[8] * e[5])
        b = self._rest
        return (f[0] - b[0], f[1] - b[1], f[2] - b[2], t[0] - b[3], t[1] - b[4], t[2] - b[5])
