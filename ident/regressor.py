"""The wrench regressor of a rigid payload on the F/T sensor, and weighted normal equations built from it.

Sensor model (conventions: world axes, torque about the TCP, controller payload zero)::

    w = [F; τ] = Y(R, a_o, ω, α) · θ + noise,      θ = [π (10); b_T (6)]

with ``π = [m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` about the flange origin (pinocchio order,
``{T}`` axes; kg, kg·m, kg·m²) and ``b_T`` a constant sensor bias (N, N·m) expressed in the sensor frame ``{T}``,
so that in world axes it reads ``blockdiag(R, R)·b_T`` (for translation-only data this is a constant world bias).

Derivation. With ``h_w = R·m·c`` and ``I_o,w = R I_o Rᵀ`` (inertia about the flange origin) the Newton–Euler
equations of the payload, reaction on the flange, are::

    F = m (g − a_o) − α × h_w − ω × (ω × h_w)                              (N)
    τ = h_w × (g − a_o) − I_o,w α − ω × (I_o,w ω)                           (N·m, about the TCP)

Expressed in ``{T}`` with ``γ = Rᵀ(g − a_o)``, ``ω_T = Rᵀω``, ``α_T = Rᵀα`` both are linear in π::

    F_T = γ·m − (S(α_T) + S(ω_T)²)·h
    τ_T = −S(γ)·h − (L(α_T) + S(ω_T)·L(ω_T))·[Ixx, Ixy, Iyy, Ixz, Iyz, Izz]

where ``S`` is the cross-product matrix and ``L(v)`` is defined by ``I·v = L(v)·[Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``::

    L(v) = [[vx, vy, 0,  vz, 0,  0 ],
            [0,  vx, vy, 0,  vz, 0 ],
            [0,  0,  0,  vx, vy, vz]]

and the world-axis regressor is ``Y = blockdiag(R, R) · [Y_T | 1₆]`` (the last 6 columns are the bias).

The information matrix of a data set for a design (what an optimal-excitation designer maximises) is
``A = Σ_k Yₖᵀ W Yₖ`` with ``W = diag(1/σ_j²)`` the per-channel noise weights: see :class:`NormalEquations`.

Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import GRAVITY

N_INERTIAL = 10
"""Inertial parameters in θ (pinocchio order, about the flange origin)."""
N_BIAS = 6
"""Sensor-bias parameters in θ: ``[b_F (N), b_τ (N·m)]`` in ``{T}``."""
N_PARAMS = N_INERTIAL + N_BIAS

PARAMETER_NAMES: tuple[str, ...] = (
    "m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz",
    "bFx", "bFy", "bFz", "btx", "bty", "btz",
)
"""Names of the 16 columns of :func:`wrench_regressor`."""

CHANNELS: tuple[str, ...] = ("Fx", "Fy", "Fz", "tx", "ty", "tz")


def _to_tcp(r: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Rᵀ v`` per sample, written out per component (much faster than batched tiny matmuls)."""
    return r[:, 0, :] * v[:, 0:1] + r[:, 1, :] * v[:, 1:2] + r[:, 2, :] * v[:, 2:3]


def regressor_channels(
    rotation: ArrayLike,
    accel_origin: ArrayLike,
    omega: ArrayLike,
    alpha: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    bias: bool = True,
) -> NDArray[np.float64]:
    """:func:`wrench_regressor` laid out channel-major, ``(6, N, p)``: each channel's block is contiguous, which
    is what the normal equations need. Same arguments and content."""
    r = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
    n = r.shape[0]
    a = np.asarray(accel_origin, dtype=float).reshape(n, 3)
    w = np.asarray(omega, dtype=float).reshape(n, 3)
    al = np.asarray(alpha, dtype=float).reshape(n, 3)
    g = np.asarray(gravity, dtype=float).reshape(3)
    gx, gy, gz = np.moveaxis(_to_tcp(r, g[None, :] - a), 1, 0)  # γ = Rᵀ(g − a_o)
    wx, wy, wz = np.moveaxis(_to_tcp(r, w), 1, 0)  # ω_T
    ax, ay, az = np.moveaxis(_to_tcp(r, al), 1, 0)  # α_T
    p = N_PARAMS if bias else N_INERTIAL
    yt = np.zeros((6, n, p))
    # Force rows: γ·m − (S(α_T) + S(ω_T)²)·h, with S(ω)² = ωωᵀ − |ω|²·1.
    yt[0, :, 0], yt[1, :, 0], yt[2, :, 0] = gx, gy, gz
    yt[0, :, 1] = wy * wy + wz * wz
    yt[0, :, 2] = az - wx * wy
    yt[0, :, 3] = -ay - wx * wz
    yt[1, :, 1] = -az - wx * wy
    yt[1, :, 2] = wx * wx + wz * wz
    yt[1, :, 3] = ax - wy * wz
    yt[2, :, 1] = ay - wx * wz
    yt[2, :, 2] = -ax - wy * wz
    yt[2, :, 3] = wx * wx + wy * wy
    # Torque rows: −S(γ)·h − (L(α_T) + S(ω_T)·L(ω_T))·[Ixx, Ixy, Iyy, Ixz, Iyz, Izz].
    yt[3, :, 2], yt[3, :, 3] = gz, -gy
    yt[4, :, 1], yt[4, :, 3] = -gz, gx
    yt[5, :, 1], yt[5, :, 2] = gy, -gx
    # L(α) columns (Ixx, Ixy, Iyy, Ixz, Iyz, Izz): x-row [ax, ay, 0, az, 0, 0], y-row [0, ax, ay, 0, az, 0],
    # z-row [0, 0, 0, ax, ay, az]. S(ω)L(ω) = ω × (columns of L(ω)), written out.
    yt[3, :, 4] = -ax
    yt[3, :, 5] = -ay + wz * wx
    yt[3, :, 6] = wz * wy
    yt[3, :, 7] = -az - wy * wx
    yt[3, :, 8] = -wy * wy + wz * wz
    yt[3, :, 9] = -wy * wz
    yt[4, :, 4] = -wz * wx
    yt[4, :, 5] = -ax - wz * wy
    yt[4, :, 6] = -ay
    yt[4, :, 7] = wx * wx - wz * wz
    yt[4, :, 8] = -az + wx * wy
    yt[4, :, 9] = wx * wz
    yt[5, :, 4] = wy * wx
    yt[5, :, 5] = wy * wy - wx * wx
    yt[5, :, 6] = -wx * wy
    yt[5, :, 7] = -ax + wy * wz
    yt[5, :, 8] = -ay - wx * wz
    yt[5, :, 9] = -az
    if bias:
        for j in range(6):
            yt[j, :, N_INERTIAL + j] = 1.0
    # World axes: both the force and the torque rows rotate by R.
    y = np.empty_like(yt)
    for blk in (0, 3):
        for i in range(3):
            y[blk + i] = (r[:, i, 0, None] * yt[blk] + r[:, i, 1, None] * yt[blk + 1]
                          + r[:, i, 2, None] * yt[blk + 2])
    return y


def wrench_regressor(
    rotation: ArrayLike,
    accel_origin: ArrayLike,
    omega: ArrayLike,
    alpha: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    bias: bool = True,
) -> NDArray[np.float64]:
    """Regressor ``Y`` with ``w = Y·θ`` for each sample (world axes, torque about the TCP).

    Args:
        rotation: ``R`` of ``{T}`` in ``{W}``, shape ``(N, 3, 3)`` (or ``(3, 3)`` for one sample).
        accel_origin: classical acceleration of the flange origin ``a_o`` (m/s², world), ``(N, 3)``.
        omega: angular velocity ``ω`` (rad/s, world), ``(N, 3)``.
        alpha: angular acceleration ``α`` (rad/s², world), ``(N, 3)``.
        gravity: gravity (m/s², world).
        bias: include the 6 sensor-bias columns (``{T}`` bias rotated into the world).

    Returns:
        ``(N, 6, 16)`` (``(N, 6, 10)`` without bias); rows ``[Fx, Fy, Fz, τx, τy, τz]``, columns
        :data:`PARAMETER_NAMES`. A single sample in gives ``(1, 6, ·)``.
    """
    return np.ascontiguousarray(np.moveaxis(regressor_channels(rotation, accel_origin, omega, alpha, gravity, bias), 0, 1))


@dataclass
class NormalEquations:
    """Per-channel sums that determine every weighted least-squares fit of ``w = Y·θ``.

    For channel ``j`` (``Fx … τz``): ``A_j = Σ_k Y_kjᵀ Y_kj`` (16×16), ``b_j = Σ_k Y_kjᵀ w_kj`` and
    ``c_j = Σ_k w_kj²``. With per-channel weights ``q_j = 1/σ_j²`` the weighted cost is
    ``χ²(θ) = Σ_j q_j (θᵀA_jθ − 2 b_jᵀθ + c_j)``, its minimiser solves ``(Σ q_j A_j) θ = Σ q_j b_j`` and
    ``(Σ q_j A_j)⁻¹`` is the covariance of θ. Keeping channels apart lets the weights be chosen after the data
    were accumulated, in one pass, in chunks, without holding the ``(N, 6, 16)`` regressor.

    ``b_raw``/``c_raw`` optionally hold the same sums for a second measurement of the same samples (the
    unfiltered wrench), whose residual estimates the white sensor noise.
    """

    n_params: int = N_PARAMS
    a: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    b: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    c: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    b_raw: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    c_raw: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    samples: int = 0

    def __post_init__(self) -> None:
        p = self.n_params
        if self.a is None:
            self.a = np.zeros((6, p, p))
            self.b = np.zeros((6, p))
            self.c = np.zeros(6)
            self.b_raw = np.zeros((6, p))
            self.c_raw = np.zeros(6)

    def add(self, y: NDArray[np.float64], wrench: ArrayLike, wrench_raw: ArrayLike | None = None) -> None:
        """Accumulate samples: ``y`` ``(N, 6, p)`` from :func:`wrench_regressor`, ``wrench`` ``(N, 6)`` (N, N·m)."""
        w = np.asarray(wrench, dtype=float).reshape(-1, 6)
        wr = w if wrench_raw is None else np.asarray(wrench_raw, dtype=float).reshape(-1, 6)
        for j in range(6):
            yj = np.ascontiguousarray(y[:, j, :])
            self.a[j] += yj.T @ yj
            self.b[j] += yj.T @ w[:, j]
            self.c[j] += float(w[:, j] @ w[:, j])
            self.b_raw[j] += yj.T @ wr[:, j]
            self.c_raw[j] += float(wr[:, j] @ wr[:, j])
        self.samples += y.shape[0]

    def add_channels(self, yc: NDArray[np.float64], wrench: ArrayLike, wrench_raw: ArrayLike | None = None) -> None:
        """Like :meth:`add` with the channel-major ``(6, N, p)`` regressor of :func:`regressor_channels`."""
        w = np.asarray(wrench, dtype=float).reshape(-1, 6)
        wr = w if wrench_raw is None else np.asarray(wrench_raw, dtype=float).reshape(-1, 6)
        for j in range(6):
            yj = yc[j]
            self.a[j] += yj.T @ yj
            self.b[j] += w[:, j] @ yj
            self.c[j] += float(w[:, j] @ w[:, j])
            self.b_raw[j] += wr[:, j] @ yj
            self.c_raw[j] += float(wr[:, j] @ wr[:, j])
        self.samples += yc.shape[1]

    def merge(self, other: "NormalEquations") -> None:
        """Add another data set's sums (e.g. another log)."""
        self.a += other.a
        self.b += other.b
        self.c += other.c
        self.b_raw += other.b_raw
        self.c_raw += other.c_raw
        self.samples += other.samples

    def information(self, weights: ArrayLike) -> NDArray[np.float64]:
        """``Σ_j q_j A_j``: the information matrix for per-channel weights ``q_j = 1/σ_j²``."""
        return np.einsum("j,jkl->kl", np.asarray(weights, dtype=float), self.a)

    def rhs(self, weights: ArrayLike) -> NDArray[np.float64]:
        """``Σ_j q_j b_j``."""
        return np.asarray(weights, dtype=float) @ self.b

    def rss(self, theta: ArrayLike, raw: bool = False) -> NDArray[np.float64]:
        """Residual sum of squares per channel at ``θ`` (of the raw measurement when ``raw``)."""
        t = np.asarray(theta, dtype=float)
        b, c = (self.b_raw, self.c_raw) if raw else (self.b, self.c)
        quad = np.einsum("k,jkl,l->j", t, self.a, t)
        return np.maximum(quad - 2.0 * (b @ t) + c, 0.0)

    def chi2(self, theta: ArrayLike, weights: ArrayLike) -> float:
        """Weighted cost ``Σ_j q_j RSS_j(θ)``."""
        return float(np.asarray(weights, dtype=float) @ self.rss(theta))


def information_matrix(
    rotation: ArrayLike,
    accel_origin: ArrayLike,
    omega: ArrayLike,
    alpha: ArrayLike,
    noise_std: ArrayLike = (0.3, 0.3, 0.3, 0.02, 0.02, 0.02),
    bias: bool = True,
    chunk: int = 50_000,
) -> NDArray[np.float64]:
    """Fisher information ``Σ_k Y_kᵀ diag(1/σ²) Y_k`` of a motion (16×16, or 10×10 without bias).

    For trajectory design: its inverse is the covariance of the WLS estimate under white noise ``σ``
    (N, N·m per channel). Accumulated in chunks of ``chunk`` samples.
    """
    r = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
    a = np.asarray(accel_origin, dtype=float).reshape(-1, 3)
    w = np.asarray(omega, dtype=float).reshape(-1, 3)
    al = np.asarray(alpha, dtype=float).reshape(-1, 3)
    q = 1.0 / np.asarray(noise_std, dtype=float) ** 2
    p = N_PARAMS if bias else N_INERTIAL
    info = np.zeros((p, p))
    for s in range(0, r.shape[0], chunk):
        yc = regressor_channels(r[s:s + chunk], a[s:s + chunk], w[s:s + chunk], al[s:s + chunk], bias=bias)
        for j in range(6):
            info += q[j] * (yc[j].T @ yc[j])
    return info
