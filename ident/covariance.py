"""Covariance of the least-squares estimate that holds under coloured noise and model misfit (HAC).

The white-noise covariance ``H⁻¹`` (``H = Σ_j q_j A_j``) assumes independent residuals. The estimate is
``θ̂ − θ = H⁻¹ Σ_k s_k`` with the per-sample score ``s_k = Σ_j q_j Y_kjᵀ e_kj`` (``e`` the residual of the fitted,
unfiltered wrench in ``{T}`` against the fitted model, N and N·m — the filtered fit's score has the same
zero-frequency content, without the filter's own correlation; ``q_j = 1/σ_j²``). Whatever the residuals' correlation — sensor low-pass,
resonance, drift, or structure the model lacks — ``Cov θ̂ = H⁻¹ S H⁻¹`` with ``S`` the long-run covariance of the
score. ``S`` is estimated by overlapping batch means (a Bartlett-kernel HAC estimator computed with cumulative
sums, O(N·p²))::

    S ≈ N / (B (N − B + 1)) · Σ_i W_i W_iᵀ,    W_i = Σ_{k=i}^{i+B−1} s_k         (within each log; logs independent)

The block length ``B`` comes from the data: ``B = BLOCK_FACTOR · τ``, with ``τ`` the largest integrated
autocorrelation time of the residual channels (Sokal's automatic window), so the kernel's bias, about
``τ / (2B)`` of the variance, stays near 2.5 %. ``S`` is itself estimated from about ``ν = 1.5·N/B`` blocks: the
reported 1σ are scaled by ``√(ν/(ν − p))·t_{ν−p}(0.977)/2``: the p fitted parameters use up about p of the batches
(the scores are taken at θ̂), and ±2σ is then a 95.4 % interval (Student-t with ν − p degrees of freedom).

Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import stats

BLOCK_FACTOR = 20.0
"""Batch length in integrated autocorrelation times of the residuals."""
SOKAL_WINDOW = 5.0
"""Sokal's window: the autocorrelation is summed to the first lag M ≥ SOKAL_WINDOW · τ(M)."""
MIN_BLOCK = 20
"""Shortest batch (samples): keeps ν finite on white residuals."""


@dataclass
class RobustCovariance:
    """Result of :func:`hac_covariance`."""

    cov: NDArray[np.float64]  # p×p, same units as H⁻¹
    block: int  # samples
    dof: float  # ν of the long-run covariance estimate
    inflation: float  # the factor applied to every 1σ (t_ν quantile / normal quantile)
    correlation_time: NDArray[np.float64]  # per residual channel, samples (integrated autocorrelation time)


def autocorrelation(x: NDArray[np.float64], max_lag: int) -> NDArray[np.float64]:
    """Sample autocorrelation ``ρ(0 … max_lag)`` of a zero-mean-ish series (mean removed), by FFT."""
    x = np.asarray(x, dtype=float) - float(np.mean(x))
    n = len(x)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    f = np.fft.rfft(x, size)
    acov = np.fft.irfft(f * np.conj(f), size)[: max_lag + 1] / n
    return acov / acov[0] if acov[0] > 0 else np.zeros(max_lag + 1)


def pooled_autocorrelation(series: list[NDArray[np.float64]], max_lag: int) -> NDArray[np.float64]:
    """Autocorrelation per channel pooled over logs (weights: samples), ``(max_lag + 1, channels)``.

    ``series``: per log an ``(N_i, channels)`` residual array; lags beyond a log's length count as zero."""
    ch = series[0].shape[1]
    total = np.zeros((max_lag + 1, ch))
    weight = 0.0
    for e in series:
        n = len(e)
        lag = min(max_lag, n - 1)
        for j in range(ch):
            total[: lag + 1, j] += n * autocorrelation(e[:, j], lag)
        weight += n
    return total / max(weight, 1.0)


def integrated_time(rho: NDArray[np.float64]) -> float:
    """Integrated autocorrelation time ``τ = 1 + 2 Σ_{l=1}^{M} ρ(l)`` (samples) with Sokal's window: the first
    ``M ≥ SOKAL_WINDOW·τ(M)``; ``τ`` is the factor by which correlation inflates the variance of a mean."""
    tau = 1.0 + 2.0 * np.cumsum(rho[1:])
    for m in range(len(tau)):
        if m + 1 >= SOKAL_WINDOW * tau[m]:
            return float(max(tau[m], 1.0))
    return float(max(tau[-1], 1.0)) if len(tau) else 1.0


def correlation_times(residuals: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Per channel integrated autocorrelation time (samples) of the residual series of several logs."""
    shortest = min(len(e) for e in residuals)
    rho = pooled_autocorrelation(residuals, max(2, shortest // 2))
    return np.array([integrated_time(rho[:, j]) for j in range(rho.shape[1])])


def batch_means(scores: list[NDArray[np.float64]], block: int) -> tuple[NDArray[np.float64], float]:
    """Overlapping-batch-means long-run covariance of the summed score, ``Σ_logs``; returns it and ν.

    Each log's ``(N_i, p)`` score contributes ``N_i/(B(N_i − B + 1)) Σ W Wᵀ`` (its own blocks only). A log shorter
    than two blocks contributes its total score's outer product (one block, ν += 1)."""
    p = scores[0].shape[1]
    s_sum = np.zeros((p, p))
    dof = 0.0
    for s in scores:
        n = len(s)
        b = min(block, n)
        if n < 2 * b:
            w = s.sum(axis=0)
            s_sum += np.outer(w, w)
            dof += 1.0
            continue
        c = np.vstack([np.zeros((1, p)), np.cumsum(s, axis=0)])
        w = c[b:] - c[:-b]
        s_sum += (n / (b * (n - b + 1))) * (w.T @ w)
        dof += 1.5 * n / b
    return s_sum, dof


def hac_covariance(h_inv: NDArray[np.float64], scores: list[NDArray[np.float64]],
                   residuals: list[NDArray[np.float64]]) -> RobustCovariance:
    """``H⁻¹ S H⁻¹`` with ``S`` from :func:`batch_means` at a block length from the residuals' correlation.

    ``h_inv``: p×p inverse information of the free parameters; ``scores``: per log ``(N_i, p)``;
    ``residuals``: per log ``(N_i, 6)`` (the same samples)."""
    tau = correlation_times(residuals)
    shortest = min(len(s) for s in scores)
    block = int(np.clip(np.ceil(BLOCK_FACTOR * float(tau.max())), MIN_BLOCK, max(MIN_BLOCK, shortest // 2)))
    s_hat, dof = batch_means(scores, block)
    # The scores are taken at θ̂, which makes their total zero: the p fitted parameters use up about p of the ν
    # batches, as a regression's residual variance loses p degrees of freedom (hence ν/(ν − p), and t_{ν−p}).
    p = h_inv.shape[0]
    left = max(dof - p, 1.0)
    inflation = float(stats.t.ppf(stats.norm.cdf(2.0), left) / 2.0 * np.sqrt(max(dof, 1.0) / left))
    cov = h_inv @ s_hat @ h_inv * inflation**2
    return RobustCovariance(0.5 * (cov + cov.T), block, dof, inflation, tau)
