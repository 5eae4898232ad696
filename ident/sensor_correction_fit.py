"""The sensor correction fitted jointly with the payload (``ident fit --sensor-correction``).

Model (:mod:`control.sensor_correction`): per channel ``j`` of the reading in ``{T}``, ``w_j = Y_j·θ + z·κ_j + noise``
with ``θ`` the 16 payload-and-bias parameters of :mod:`ident.regressor` and ``κ_j`` channel ``j``'s row of
``K = [C | V | G]`` (:mod:`control.sensor_correction`), ``z`` the 15 features of a sample. Pure math: no I/O.

Joint least squares by concentration. ``κ_j`` enters channel ``j`` only, so it is profiled out per channel with the
Schur complement of the joint normal equations (as :meth:`ident.regressor.NormalEquations.without_offsets` does for
one bias per log)::

    A'_j = A_j − Z̃Yᵀ Z̃Z⁻¹ Z̃Y,   b'_j = b_j − Z̃Yᵀ Z̃Z⁻¹ Z̃b,   c'_j = c_j − Z̃bᵀ Z̃Z⁻¹ Z̃b

and every payload estimator then runs unchanged on ``A', b', c'``: its minimiser and covariance are those of the
joint fit, so the correction cannot absorb the payload, and the payload's σ pays for what the two share. Then
``κ̂_j = Z̃Z⁻¹ (Z̃b − Z̃Y θ̂)`` with ``Cov κ̂_j = s·σ_j² Z̃Z⁻¹ + G Cov θ̂ Gᵀ``, ``G = Z̃Z⁻¹ Z̃Y``, ``s`` the HAC
inflation of the payload's covariance (coloured noise).

Identifiability. ``Z̃ = Z·T_j`` keeps only the feature directions the data determine apart from the payload:
with the features scaled to unit RMS, the profiled information ``S = Z_sᵀZ_s − q_j Z_sᵀY_j M⁻¹ Y_jᵀZ_s``
(``M = Σ_k q_k A_k``, the payload's information from all six channels, ``q_k = 1/σ_k²``) is
diagonalised and a direction is kept when its eigenvalue is at least :data:`KEEP_FRACTION` of the sample count
(it carries that share of one fully excited feature's information). The others are not fitted (0) and the
coefficients they touch are reported as not determined (NaN σ).

The smoothing ``ε`` of the Coulomb sign is chosen from :data:`VELOCITY_TOLERANCES` by the lowest joint χ².
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from control.sensor_correction import FEATURE_NAMES, N_FEATURES, SensorCorrection
from ident.inertial import INITIAL_NOISE_STD
from ident.regressor import CHANNELS, NormalEquations

VELOCITY_TOLERANCES = (0.002, 0.005, 0.01, 0.02, 0.05)
"""rad/s: the candidate ε of ``tanh(q̇/ε)``; the fit takes the one with the lowest χ²."""
KEEP_FRACTION = 0.01
SIGNIFICANT_SIGMAS = 3.0  # a term reported as present when |κ| > this many σ


@dataclass
class CorrectionEquations:
    """Per-channel sums of the features ``z`` (15) beside the payload's regressor rows, for one ``ε``:
    ``zz_j = Σ zzᵀ``, ``zy_j = Σ z Y_jᵀ`` (15×16), ``zb_j = Σ z w_j`` (filtered wrench) and ``zb_raw_j``."""

    velocity_tolerance: float
    zz: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, N_FEATURES, N_FEATURES)))
    zy: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, N_FEATURES, 16)))
    zb: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, N_FEATURES)))
    zb_raw: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, N_FEATURES)))
    samples: int = 0

    def add_rows(self, z: NDArray[np.float64], rows: NDArray[np.float64], wrench: NDArray[np.float64],
                 wrench_raw: NDArray[np.float64]) -> None:
        """Accumulate ``z`` ``(N, 15)`` with the regressor rows ``(6, 16, N)`` and the wrench in ``{T}`` ``(N, 6)``."""
        zz = z.T @ z
        for j in range(6):
            self.zz[j] += zz
            self.zy[j] += z.T @ rows[j].T
            self.zb[j] += z.T @ wrench[:, j]
            self.zb_raw[j] += z.T @ wrench_raw[:, j]
        self.samples += z.shape[0]


@dataclass
class Concentrated:
    """The payload's equations with the correction profiled out, and per channel the kept directions ``T_j``
    (15 × r_j) and ``Z̃Z⁻¹`` of :mod:`this module's <ident.sensor_correction_fit>`
    docstring."""

    ne: NormalEquations
    eqs: CorrectionEquations
    transforms: list[NDArray[np.float64]]
    determined: NDArray[np.bool_]  # (6, 15): the entry is a parameter and lies in the kept directions


def _pinv_scaled(a: NDArray[np.float64]) -> NDArray[np.float64]:
    d = np.sqrt(np.maximum(np.diag(a), 0.0))
    ok = d > 1e-12 * max(float(d.max()), 1e-300)
    out = np.zeros_like(a)
    idx = np.flatnonzero(ok)
    sub = a[np.ix_(idx, idx)] / np.outer(d[idx], d[idx])
    out[np.ix_(idx, idx)] = np.linalg.pinv(sub, rcond=1e-10, hermitian=True) / np.outer(d[idx], d[idx])
    return out


def concentrate(ne: NormalEquations, eqs: CorrectionEquations,
                weights: NDArray[np.float64] = 1.0 / INITIAL_NOISE_STD**2) -> Concentrated:
    """Profile the determined correction directions out of ``ne`` (module docstring); ``weights`` ``q_j`` (1/σ_j²)
    weigh the channels in the payload's information that the identifiability test profiles against."""
    out = NormalEquations(ne.n_params)
    out.samples = ne.samples
    n = max(eqs.samples, 1)
    q = np.asarray(weights, dtype=float)
    # The payload is shared by the six channels: what a channel's features share with it is judged against the
    # payload's information from all of them, M = Σ_k q_k A_k, not from that channel alone.
    m_inv = _pinv_scaled(ne.information(q))
    transforms, determined = [], np.zeros((6, N_FEATURES), dtype=bool)
    for j in range(6):
        zz = eqs.zz[j]
        d = np.sqrt(np.maximum(np.diag(zz) / n, 1e-300))
        zs = zz / np.outer(d, d)
        ys = eqs.zy[j] / d[:, None]
        s = zs - q[j] * ys @ m_inv @ ys.T
        lam, vec = np.linalg.eigh(0.5 * (s + s.T))
        keep = lam >= KEEP_FRACTION * n
        u = vec[:, keep]
        t = u / d[:, None]
        transforms.append(t)
        dropped = vec[:, ~keep]
        determined[j] = np.sum(dropped**2, axis=1) < 1e-3
        a, b, c, br, cr = ne.a[j], ne.b[j], ne.c[j], ne.b_raw[j], ne.c_raw[j]
        if t.shape[1]:
            zt = t.T @ eqs.zz[j] @ t
            zy = t.T @ eqs.zy[j]
            zb, zbr = t.T @ eqs.zb[j], t.T @ eqs.zb_raw[j]
            inv = np.linalg.inv(zt)
            a = a - zy.T @ inv @ zy
            b = b - zy.T @ inv @ zb
            c = c - float(zb @ inv @ zb)
            br = br - zy.T @ inv @ zbr
            cr = cr - float(zbr @ inv @ zbr)
        out.a[j], out.b[j], out.c[j], out.b_raw[j], out.c_raw[j] = 0.5 * (a + a.T), b, max(c, 0.0), br, max(cr, 0.0)
    return Concentrated(out, eqs, transforms, determined)


@dataclass
class FittedCorrection:
    """What the fit found: the model (``apply`` on), which entries are determined, and the terms present."""

    model: SensorCorrection
    determined: NDArray[np.bool_]
    ranks: list[int]
    chi2_by_tolerance: dict[float, float]

    def significant_terms(self, sigmas: float = SIGNIFICANT_SIGMAS) -> list[tuple[str, str, float, float]]:
        """``(channel, feature, value, 1σ)`` of the determined entries more than ``sigmas``·σ from zero."""
        assert self.model.std is not None
        out = []
        for j in range(6):
            for k in range(N_FEATURES):
                v, s = float(self.model.coefficients[j, k]), float(self.model.std[j, k])
                if self.determined[j, k] and math.isfinite(s) and abs(v) > sigmas * s:
                    out.append((CHANNELS[j], FEATURE_NAMES[k], v, s))
        return out


def solve(conc: Concentrated, theta: NDArray[np.float64], cov_theta: NDArray[np.float64],
          noise_std: NDArray[np.float64], inflation: float = 1.0,
          chi2_by_tolerance: dict[float, float] | None = None) -> FittedCorrection:
    """``κ̂`` and its 1σ at the payload estimate ``θ̂`` (covariance ``cov_theta``, NaN where not determined)."""
    eqs = conc.eqs
    k = np.zeros((6, N_FEATURES))
    std = np.full((6, N_FEATURES), np.nan)
    cov_t = np.nan_to_num(np.asarray(cov_theta, dtype=float))
    for j in range(6):
        t = conc.transforms[j]
        if not t.shape[1]:
            continue
        zt = t.T @ eqs.zz[j] @ t
        zy = t.T @ eqs.zy[j]
        inv = np.linalg.inv(zt)
        kt = inv @ (t.T @ eqs.zb[j] - zy @ theta)
        g = inv @ zy
        cov_kt = inflation * float(noise_std[j]) ** 2 * inv + g @ cov_t @ g.T
        k[j] = t @ kt
        cov = t @ cov_kt @ t.T
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        std[j] = np.where(conc.determined[j], sd, np.nan)
    model = SensorCorrection(k, eqs.velocity_tolerance, True, std)
    return FittedCorrection(model, conc.determined.copy(), [t.shape[1] for t in conc.transforms],
                            dict(chi2_by_tolerance or {}))
