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

The fit works in the sensor frame: ``w_T = blockdiag(Rᵀ, Rᵀ)·w = [Y_T | 1₆]·θ + noise_T``, which is where the
sensor's noise lives (per sensor channel), and which spares rotating the regressor. The information matrix of
a data set for a design (what an optimal-excitation designer maximises) is ``A = Σ_k Y_T,kᵀ W Y_T,k`` with
``W = diag(1/σ_j²)`` the per-channel noise weights: :func:`information_matrix`, :class:`NormalEquations`.

Pure math: no I/O.
"""

from __future__ import annotations

import math

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.payload import INERTIAL_PARAMETER_NAMES
from trajectories.frames import GRAVITY, world_to_tcp_batch

N_INERTIAL = 10
"""Inertial parameters in θ (pinocchio order, about the flange origin)."""
N_BIAS = 6
"""Sensor-bias parameters in θ: ``[b_F (N), b_τ (N·m)]`` in ``{T}``."""
N_PARAMS = N_INERTIAL + N_BIAS

BIAS_PARAMETER_NAMES: tuple[str, ...] = ("bFx", "bFy", "bFz", "btx", "bty", "btz")
PARAMETER_NAMES: tuple[str, ...] = INERTIAL_PARAMETER_NAMES + BIAS_PARAMETER_NAMES
"""Names of the 16 columns of :func:`wrench_regressor`: π (:data:`control.payload.INERTIAL_PARAMETER_NAMES`), b_T."""
PARAMETER_UNITS: tuple[str, ...] = ("kg",) + ("kg·m",) * 3 + ("kg·m²",) * 6 + ("N",) * 3 + ("N·m",) * 3
"""Units of :data:`PARAMETER_NAMES`."""

CHANNELS: tuple[str, ...] = ("Fx", "Fy", "Fz", "tx", "ty", "tz")


def tcp_regressor_rows(
    rotation: ArrayLike,
    accel_origin: ArrayLike,
    omega: ArrayLike,
    alpha: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    bias: bool = True,
) -> NDArray[np.float64]:
    """Sensor-frame regressor ``[Y_T | 1₆]`` laid out ``(6, p, N)``: ``w_T = blockdiag(Rᵀ, Rᵀ)·w = Y_T·θ``.

    Row ``j`` (channel ``Fx … τz`` in ``{T}``) is a contiguous ``(p, N)`` block, so the normal equations are one
    BLAS product per channel. Same arguments as :func:`wrench_regressor`.
    """
    r = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
    n = r.shape[0]
    a = np.asarray(accel_origin, dtype=float).reshape(n, 3)
    w = np.asarray(omega, dtype=float).reshape(n, 3)
    al = np.asarray(alpha, dtype=float).reshape(n, 3)
    g = np.asarray(gravity, dtype=float).reshape(3)
    gx, gy, gz = world_to_tcp_batch(r, g[None, :] - a).T  # γ = Rᵀ(g − a_o)
    wx, wy, wz = world_to_tcp_batch(r, w).T  # ω_T
    ax, ay, az = world_to_tcp_batch(r, al).T  # α_T
    p = N_PARAMS if bias else N_INERTIAL
    y = np.zeros((6, p, n))
    # Force rows: γ·m − (S(α_T) + S(ω_T)²)·h, with S(ω)² = ωωᵀ − |ω|²·1.
    y[0, 0], y[1, 0], y[2, 0] = gx, gy, gz
    wxx, wyy, wzz, wxy, wxz, wyz = wx * wx, wy * wy, wz * wz, wx * wy, wx * wz, wy * wz
    y[0, 1], y[0, 2], y[0, 3] = wyy + wzz, az - wxy, -ay - wxz
    y[1, 1], y[1, 2], y[1, 3] = -az - wxy, wxx + wzz, ax - wyz
    y[2, 1], y[2, 2], y[2, 3] = ay - wxz, -ax - wyz, wxx + wyy
    # Torque rows: −S(γ)·h − (L(α_T) + S(ω_T)·L(ω_T))·[Ixx, Ixy, Iyy, Ixz, Iyz, Izz]; S(ω)L(ω) is ω × (columns
    # of L(ω)), written out.
    y[3, 2], y[3, 3] = gz, -gy
    y[4, 1], y[4, 3] = -gz, gx
    y[5, 1], y[5, 2] = gy, -gx
    y[3, 4], y[3, 5], y[3, 6], y[3, 7], y[3, 8], y[3, 9] = -ax, -ay + wxz, wyz, -az - wxy, wzz - wyy, -wyz
    y[4, 4], y[4, 5], y[4, 6], y[4, 7], y[4, 8], y[4, 9] = -wxz, -ax - wyz, -ay, wxx - wzz, -az + wxy, wxz
    y[5, 4], y[5, 5], y[5, 6], y[5, 7], y[5, 8], y[5, 9] = wxy, wyy - wxx, -wxy, -ax + wyz, -ay - wxz, -az
    if bias:
        for j in range(6):
            y[j, N_INERTIAL + j] = 1.0
    return y


def regressor_channels(
    rotation: ArrayLike,
    accel_origin: ArrayLike,
    omega: ArrayLike,
    alpha: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    bias: bool = True,
) -> NDArray[np.float64]:
    """:func:`wrench_regressor` laid out channel-major, ``(6, N, p)`` (world axes). Same arguments and content."""
    r = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
    yt = tcp_regressor_rows(r, accel_origin, omega, alpha, gravity, bias)
    y = np.empty_like(yt)
    # World axes: both the force and the torque rows rotate by R.
    for blk in (0, 3):
        for i in range(3):
            y[blk + i] = r[None, :, i, 0] * yt[blk] + r[None, :, i, 1] * yt[blk + 1] + r[None, :, i, 2] * yt[blk + 2]
    return np.transpose(y, (0, 2, 1))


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

    def add_rows(self, rows: NDArray[np.float64], wrench: ArrayLike, wrench_raw: ArrayLike | None = None) -> None:
        """Like :meth:`add` with the row-major ``(6, p, N)`` regressor of :func:`tcp_regressor_rows` and the
        wrench in the same frame (:func:`trajectories.frames.wrench_world_to_tcp`)."""
        w = np.asarray(wrench, dtype=float).reshape(-1, 6)
        wr = w if wrench_raw is None else np.asarray(wrench_raw, dtype=float).reshape(-1, 6)
        for j in range(6):
            yj = rows[j]
            self.a[j] += yj @ yj.T
            self.b[j] += yj @ w[:, j]
            self.c[j] += float(w[:, j] @ w[:, j])
            self.b_raw[j] += yj @ wr[:, j]
            self.c_raw[j] += float(wr[:, j] @ wr[:, j])
        self.samples += rows.shape[2]

    def merge(self, other: "NormalEquations") -> None:
        """Add another data set's sums (e.g. another log)."""
        self.a += other.a
        self.b += other.b
        self.c += other.c
        self.b_raw += other.b_raw
        self.c_raw += other.c_raw
        self.samples += other.samples

    def without_offsets(self) -> "NormalEquations":
        """The same data with each channel's offset (the bias parameter ``10 + j`` of channel ``j``, whose regressor
        column is 1) concentrated out: per channel the Schur complement on that column,
        ``A' = A − A_{:,o} A_{o,:}/A_{oo}``, ``b' = b − A_{:,o} b_o/A_{oo}``, ``c' = c − b_o²/A_{oo}`` (``A_{oo} = N``).
        Merging these per log fits one bias per log: the minimiser and the covariance of the inertial parameters are
        those of the joint fit with a separate bias for every log (the bias columns of the result are zero, so the
        bias parameters come out as not determined; :meth:`offsets` gives each log's)."""
        if self.n_params != N_PARAMS:
            raise ValueError(f"offsets are the bias parameters 10…15: these equations have {self.n_params} parameters")
        out = NormalEquations(self.n_params)
        out.samples = self.samples
        if self.samples == 0:
            return out
        for j in range(6):
            o = N_INERTIAL + j
            a, n = self.a[j], self.a[j][o, o]
            col = a[:, o].copy()
            out.a[j] = a - np.outer(col, col) / n
            out.b[j] = self.b[j] - col * (self.b[j][o] / n)
            out.c[j] = self.c[j] - self.b[j][o] ** 2 / n
            out.b_raw[j] = self.b_raw[j] - col * (self.b_raw[j][o] / n)
            out.c_raw[j] = self.c_raw[j] - self.b_raw[j][o] ** 2 / n
        return out

    def offsets(self, theta: ArrayLike, cov: ArrayLike | None = None,
                noise_std: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each channel's least-squares offset for this data at the inertial parameters of ``θ`` (its bias entries
        ignored): ``β_j = (b_{j,o} − A_{j,o,:10} θ_{:10}) / N`` (N, N·m, sensor frame), and its 1σ from the noise
        ``σ_j/√N`` and the inertial covariance ``cov`` (10×10 or larger) carried through ``A_{j,o,:10}/N``."""
        t = np.asarray(theta, dtype=float)[:N_INERTIAL]
        beta, std = np.full(6, np.nan), np.full(6, np.nan)
        if self.samples == 0:
            return beta, std
        for j in range(6):
            o = N_INERTIAL + j
            n = self.a[j][o, o]
            g = self.a[j][o, :N_INERTIAL] / n
            beta[j] = self.b[j][o] / n - g @ t
            var = 0.0
            if noise_std is not None:
                var += float(np.asarray(noise_std, dtype=float)[j]) ** 2 / n
            if cov is not None:
                c = np.asarray(cov, dtype=float)[:N_INERTIAL, :N_INERTIAL]
                var += float(g @ np.nan_to_num(c) @ g)
            std[j] = math.sqrt(var) if (noise_std is not None or cov is not None) else np.nan
        return beta, std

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
    """Fisher information ``Σ_k Y_T,kᵀ diag(1/σ²) Y_T,k`` of a motion (16×16, or 10×10 without bias).

    For trajectory design: its inverse is the covariance of the WLS estimate that ``ident fit`` computes, under
    white sensor noise ``σ`` per sensor-frame channel (N, N·m). Accumulated in chunks of ``chunk`` samples.
    """
    r = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
    a = np.asarray(accel_origin, dtype=float).reshape(-1, 3)
    w = np.asarray(omega, dtype=float).reshape(-1, 3)
    al = np.asarray(alpha, dtype=float).reshape(-1, 3)
    q = 1.0 / np.asarray(noise_std, dtype=float) ** 2
    p = N_PARAMS if bias else N_INERTIAL
    info = np.zeros((p, p))
    for s in range(0, r.shape[0], chunk):
        rows = tcp_regressor_rows(r[s:s + chunk], a[s:s + chunk], w[s:s + chunk], al[s:s + chunk], bias=bias)
        for j in range(6):
            info += q[j] * (rows[j] @ rows[j].T)
    return info
