"""Mass, CoM and sensor bias from static poses (the gravity-only model of :mod:`trajectories.static_poses`).

Per pose ``k`` the hold's samples are averaged in the sensor frame: ``w̄_k = mean_i Rᵢᵀ-rotated wrench`` (N, N·m,
``{T}``), with ``γ̄_k = mean_i Rᵢᵀ g``. The model is linear in ``θ_s = [m, h_x, h_y, h_z, b_F (3), b_τ (3)]``::

    F̄_k = γ̄_k·m + b_F,        τ̄_k = −S(γ̄_k)·h + b_τ

Each mean's standard error allows for coloured noise: ``se² = s²·τ_j/n`` with ``s²`` the hold's own variance and
``τ_j`` the channel's integrated autocorrelation time pooled over all holds (one sensor; a single 2 s hold under
a 4 Hz low-pass has only ~25 independent samples, too few for its own τ; :func:`ident.covariance.correlation_times`).
Weighted least squares with ``1/se²``; the covariance ``(AᵀWA)⁻¹`` is scaled by the Birge ratio
``max(1, χ²/(n_rows − 10))`` so that a misfit between poses (the arm's deflection, a sensor that drifted) widens
the 1σ instead of being ignored. ``c = h/m`` with its 1σ by first-order propagation.

Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ident.covariance import correlation_times
from ident.regressor import N_INERTIAL, N_PARAMS
from trajectories.frames import GRAVITY

STATIC_INDEX = np.array([0, 1, 2, 3] + list(range(N_INERTIAL, N_PARAMS)))
"""Where ``θ_s`` sits in the fit's 16-vector ``[π (10), b (6)]``: m, m·c and the bias."""


@dataclass
class PoseMean:
    """One static pose's averages (``{T}``)."""

    gravity: NDArray[np.float64]  # γ̄ (3,), m/s²
    wrench: NDArray[np.float64]  # w̄ (6,), N, N·m
    std_error: NDArray[np.float64]  # (6,) of w̄
    samples: int


@dataclass
class StaticFit:
    theta: NDArray[np.float64]  # (10,) [m, h (3), b (6)]
    cov: NDArray[np.float64]  # (10, 10)
    birge: float  # √(χ²/dof) before the floor at 1
    poses: int

    @property
    def mass(self) -> float:
        return float(self.theta[0])

    @property
    def com(self) -> NDArray[np.float64]:
        return self.theta[1:4] / self.theta[0]

    @property
    def bias(self) -> NDArray[np.float64]:
        return self.theta[4:]

    def com_cov(self) -> NDArray[np.float64]:
        """Covariance of ``c = h/m`` (m²): ``J Σ Jᵀ`` with ``∂c/∂m = −h/m²``, ``∂c/∂h = 1/m``."""
        m, h = self.theta[0], self.theta[1:4]
        jac = np.hstack([(-h / m**2)[:, None], np.eye(3) / m])
        return jac @ self.cov[:4, :4] @ jac.T


def pose_means(holds: list[tuple[NDArray[np.float64], NDArray[np.float64]]]) -> list[PoseMean]:
    """Average each hold ``(rotation (n, 3, 3), wrench in {T} (n, 6))``; standard errors with the pooled τ."""
    centred = [w - w.mean(axis=0) for _, w in holds]
    tau = correlation_times(centred) if min(len(w) for w in centred) > 8 else np.ones(6)
    out = []
    for rot, w in holds:
        n = len(w)
        gamma = np.einsum("nji,j->ni", rot, GRAVITY).mean(axis=0)
        se = np.std(w, axis=0, ddof=1) * np.sqrt(tau / n) if n > 1 else np.full(6, np.inf)
        out.append(PoseMean(gamma, w.mean(axis=0), se, n))
    return out


def static_rows(gravity: NDArray[np.float64]) -> NDArray[np.float64]:
    """The ``(6, 10)`` regressor of one pose for ``θ_s``."""
    gx, gy, gz = gravity
    a = np.zeros((6, 10))
    a[:3, 0] = gravity
    # −S(γ)·h = h × γ = [hy gz − hz gy, hz gx − hx gz, hx gy − hy gx]
    a[3, 2], a[3, 3] = gz, -gy
    a[4, 1], a[4, 3] = -gz, gx
    a[5, 1], a[5, 2] = gy, -gx
    a[:, 4:] = np.eye(6)
    return a


def fit_static(poses: list[PoseMean]) -> StaticFit:
    """WLS of ``θ_s`` over the poses (see the module docstring). Raises ValueError when the poses do not
    determine it (fewer than three distinct gravity directions)."""
    a = np.vstack([static_rows(p.gravity) for p in poses])
    y = np.concatenate([p.wrench for p in poses])
    # A floor on the standard error: a noise-free simulator must not make the weights infinite.
    se = np.maximum(np.concatenate([p.std_error for p in poses]), 1e-9)
    w = 1.0 / se**2
    info = a.T @ (a * w[:, None])
    if np.linalg.matrix_rank(info / np.sqrt(np.outer(np.diag(info), np.diag(info)) + 1e-300), tol=1e-10) < 10:
        raise ValueError(f"{len(poses)} static poses do not determine mass, CoM and bias: they need at least three "
                         "gravity directions that are not in one plane with the origin")
    cov = np.linalg.inv(info)
    theta = cov @ (a.T @ (w * y))
    r = y - a @ theta
    dof = max(len(y) - 10, 1)
    birge = float(np.sqrt(np.sum(w * r**2) / dof))
    return StaticFit(theta, cov * max(1.0, birge) ** 2, birge, len(poses))
