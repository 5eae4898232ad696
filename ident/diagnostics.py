"""Residual diagnostics of an inertial fit, per sensor channel: size, colour, and structure the model lacks.

Input: per log the residual ``e`` of the unfiltered wrench in ``{T}`` against the fitted model (N, N·m; what
:func:`ident.fit.scores_and_residuals` returns) and, on the same samples, the signals the model could have missed.

Per channel ``j`` (``Fx … τz``):

* ``rms`` of the residual beside two noise levels: the fit's ``σ_j`` and a model-free white floor from
  sample-to-sample differences, ``σ_Δ = RMS(e_k − e_{k−1})/√2`` (exact for white noise; a low-passed sensor has
  ``rms/σ_Δ = 1/√(1 − ρ₁)`` > 1, e.g. 4.5 for AR(1) 0.95).
* lag-1 autocorrelation ``ρ₁`` and the Ljung–Box whiteness test ``Q = n(n+2) Σ_{l=1}^{L} ρ_l²/(n − l)``,
  ``χ²_L`` under white residuals. Both only describe the colour: coloured noise is allowed for by the HAC
  covariance (:mod:`ident.covariance`), so a coloured residual alone is no warning.
* **Structure the model lacks**: does the residual correlate with signals the sensor model has no term for? The
  probes (per channel, ``{T}`` axes):

  ==============  ===============================================================================  ==============
  group           columns                                                                          catches
  ==============  ===============================================================================  ==============
  parameters      the channel's own regressor row ``[Y_T,j | 1]`` (16)                             this channel
                                                                                                   wants other
                                                                                                   parameters
  coupling        the predicted wrench of all six channels                                         gain, cross-axis
                                                                                                   coupling
  rate            ``d/dt`` of the channel's predicted wrench                                       delay: ``−τ·ẇ``
  base axes       the world axes seen from ``{T}``: ``(Rᵀe_x, Rᵀe_y, Rᵀe_z)_j``                  a bias constant
                                                                                                   in base axes
  twist           flange twist ``v, ω`` in ``{T}`` and in world axes (12)                          joint-velocity
                                                                                                   crosstalk,
                                                                                                   friction, drag
  ==============  ===============================================================================  ==============

  The test is a regression of ``e_j`` on the probes ``Z`` with AR-prewhitened errors (Cochrane–Orcutt): OLS of
  ``e`` on ``Z``; an AR(p) model of that regression's residual per channel, pooled over logs, order by BIC up to
  :data:`MAX_AR_ORDER`; then ``e`` and ``Z`` go through the same whitening filter ``1 − Σ φ_i Lⁱ`` per log and
  ``F = ((RSS₀ − RSS₁)/q) / (RSS₁/(n − q − p))``, ``F(q, n − q − p)`` under "no structure", with ``q`` the rank
  of the whitened probes. Coloured noise is what the AR model takes up, so it does not make ``F`` large;
  structure correlated with the probes does, whatever its frequency content. A channel is flagged when
  ``p < ALPHA`` and the structure is not negligible: RMS of the fitted ``Zβ`` at least :data:`MIN_STRUCTURE` of
  the white floor. The group whose probes alone explain most is named (``likely``).

Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from ident.covariance import autocorrelation
from ident.regressor import CHANNELS

MAX_AR_ORDER = 16
"""Largest AR order of the prewhitening model (BIC picks the order)."""
LJUNG_BOX_LAGS = 20
ALPHA = 1e-4
"""Significance per channel of the structure test (six channels: about 6e-4 per fit)."""
MIN_STRUCTURE = 0.1
"""A flagged structure's RMS must reach this fraction of the channel's white noise floor."""
PROBE_GROUPS = ("parameters", "coupling", "rate", "base axes", "twist")
HINTS = {"parameters": "this channel disagrees with the others' parameters (scale error, unmodelled load)",
         "coupling": "a gain or cross-axis coupling error of the sensor",
         "rate": "a delay between wrench and motion",
         "base axes": "a bias constant in base axes (not in the sensor frame)",
         "twist": "a velocity-dependent term (joint-velocity crosstalk, cable drag, friction, or a delay; "
                  "ident fit --sensor-correction models joint-speed terms)"}


@dataclass
class LogSignals:
    """What the probes are made of for one log, on the residual's samples (all ``{T}`` unless said)."""

    time: NDArray[np.float64]  # (n,) s
    residual: NDArray[np.float64]  # (n, 6) N, N·m
    rows: NDArray[np.float64]  # (6, p, n) regressor rows [Y_T | 1] (ident.regressor.tcp_regressor_rows)
    prediction: NDArray[np.float64]  # (n, 6) fitted wrench, N, N·m
    rate: NDArray[np.float64]  # (n, 6) its time derivative, N/s, N·m/s
    rotation: NDArray[np.float64]  # (n, 3, 3) R of {T} in {W}
    velocity: NDArray[np.float64]  # (n, 3) m/s, world
    omega: NDArray[np.float64]  # (n, 3) rad/s, world


@dataclass
class ChannelDiagnostics:
    channel: str
    rms: float  # residual RMS (N or N·m)
    noise_std: float  # the fit's noise level σ_j
    white_floor: float  # σ_Δ from differences
    lag1: float
    ljung_box_q: float
    ljung_box_p: float
    ar_order: int
    structure_p: float
    structure_rms: float  # RMS of the probe-explained part (N or N·m)
    likely: str  # the probe group that explains most
    misfit: bool
    group_p: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def _unit(ch: int) -> str:
    return "N" if ch < 3 else "N·m"


def probes(sig: LogSignals, ch: int) -> dict[str, NDArray[np.float64]]:
    """The probe columns of channel ``ch`` for one log, per group, each ``(n, k)``."""
    r = sig.rotation
    axis = ch % 3
    v_t = np.einsum("nij,ni->nj", r, sig.velocity)  # Rᵀv
    w_t = np.einsum("nij,ni->nj", r, sig.omega)
    return {"parameters": sig.rows[ch].T, "coupling": sig.prediction, "rate": sig.rate[:, ch:ch + 1],
            "base axes": r[:, :, axis], "twist": np.hstack([v_t, w_t, sig.velocity, sig.omega])}


def ljung_box(e: NDArray[np.float64], lags: int = LJUNG_BOX_LAGS) -> tuple[float, float]:
    """Ljung–Box ``Q`` and its p-value (``χ²_lags``) for one series."""
    n = len(e)
    lags = max(1, min(lags, n // 4))
    rho = autocorrelation(e, lags)[1:]
    q = float(n * (n + 2) * np.sum(rho**2 / (n - np.arange(1, lags + 1))))
    return q, float(stats.chi2.sf(q, lags))


def fit_ar(series: list[NDArray[np.float64]], max_order: int = MAX_AR_ORDER) -> NDArray[np.float64]:
    """AR coefficients ``φ`` (``x_k = Σ φ_i x_{k−i} + ε_k``) pooled over series, order by BIC ≤ ``max_order``.

    Every order is fitted on the same samples (from ``max_order`` on in each series), so the BICs compare; one Gram
    matrix of ``[x_k, x_{k−1} … x_{k−P}]`` serves all orders."""
    p_max = max_order
    gram = np.zeros((p_max + 1, p_max + 1))
    n = 0
    for x in series:
        if len(x) <= 2 * p_max + 1:
            continue
        lag = np.column_stack([x[p_max - i:len(x) - i] for i in range(p_max + 1)])
        gram += lag.T @ lag
        n += len(lag)
    if n == 0:
        return np.zeros(0)
    best, best_bic = np.zeros(0), n * np.log(max(gram[0, 0], 1e-300) / n)
    for p in range(1, p_max + 1):
        g, r = gram[1:p + 1, 1:p + 1], gram[1:p + 1, 0]
        try:
            phi = np.linalg.solve(g, r)
        except np.linalg.LinAlgError:
            break
        rss = gram[0, 0] - r @ phi
        bic = n * np.log(max(rss, 1e-300) / n) + p * np.log(n)
        if bic < best_bic:
            best, best_bic = phi, bic
    return best


def whiten(x: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """``x_k − Σ φ_i x_{k−i}`` for ``k ≥ p`` (rows of a 1-D or 2-D array)."""
    p = len(phi)
    out = x[p:].copy()
    for i in range(1, p + 1):
        out -= phi[i - 1] * x[p - i:len(x) - i]
    return out


def _projection(z: NDArray[np.float64], e: NDArray[np.float64], tol: float = 1e-11
                ) -> tuple[NDArray[np.float64], float, int]:
    """Least squares of ``e`` on the columns of ``z`` through their Gram matrix, rank-revealing:
    ``(coefficients, explained sum of squares, rank)``. Columns are scaled to unit norm first and eigen-directions
    below ``tol`` of the largest dropped, so collinear probes (a prediction inside the regressor's span) count once."""
    if z.shape[1] == 0:
        return np.zeros(0), 0.0, 0
    scale = np.sqrt(np.einsum("ij,ij->j", z, z))
    keep = scale > 0
    zs = z[:, keep] / scale[keep]
    val, vec = np.linalg.eigh(zs.T @ zs)
    use = val > tol * max(val[-1], 1e-300)
    proj = vec[:, use].T @ (zs.T @ e)
    coef_s = vec[:, use] @ (proj / val[use])
    coef = np.zeros(z.shape[1])
    coef[keep] = coef_s / scale[keep]
    return coef, float(np.sum(proj**2 / val[use])), int(use.sum())


def _f_test(e: NDArray[np.float64], z: NDArray[np.float64], lost: int) -> tuple[float, NDArray[np.float64]]:
    """p-value of ``e`` on ``z`` against no regressors, and the least-squares coefficients."""
    coef, explained, q = _projection(z, e)
    if q == 0 or len(e) <= q + lost + 1:
        return 1.0, coef
    rss0 = float(e @ e)
    rss1 = max(rss0 - explained, 1e-300)
    dof = len(e) - q - lost
    f = (explained / q) / (rss1 / dof)
    return float(stats.f.sf(f, q, dof)), coef


def channel_structure(signals: list[LogSignals], ch: int, groups: bool = True
                      ) -> tuple[float, float, int, str, dict[str, float]]:
    """The prewhitened probe test of one channel: ``(p, structure RMS, AR order, likely group, p per group)``;
    the groups are tested one by one only when ``groups`` or the whole test is significant."""
    per_log = [(s.residual[:, ch], probes(s, ch)) for s in signals]
    z_all = [np.hstack([g[k] for k in PROBE_GROUPS]) for _, g in per_log]
    # Cochrane–Orcutt: the AR model of the noise from what the probes leave, so structure does not colour it.
    coef0, _, _ = _projection(np.vstack(z_all), np.concatenate([e for e, _ in per_log]))
    phi = fit_ar([e - z @ coef0 for (e, _), z in zip(per_log, z_all)])
    p_ar = len(phi)
    e_w = np.concatenate([whiten(e, phi) for e, _ in per_log])
    z_w = np.vstack([whiten(z, phi) for z in z_all])
    # The explained part in the residual's own units: GLS coefficients applied to the unwhitened probes.
    p_value, coef = _f_test(e_w, z_w, p_ar)
    fitted = np.concatenate([z @ coef for z in z_all])
    structure_rms = float(np.sqrt(np.mean(fitted**2)))
    group_p: dict[str, float] = {}
    if not groups and p_value >= ALPHA:
        return p_value, structure_rms, p_ar, "", group_p
    for name in PROBE_GROUPS:
        zg = np.vstack([whiten(g[name], phi) for _, g in per_log])
        group_p[name] = _f_test(e_w, zg, p_ar)[0]
    likely = min(group_p, key=lambda k: group_p[k])
    return p_value, structure_rms, p_ar, likely, group_p


def diagnose(signals: list[LogSignals], noise_std: NDArray[np.float64], groups: bool = False
             ) -> list[ChannelDiagnostics]:
    """Every channel's :class:`ChannelDiagnostics` over the logs of one fit (each probe group's own p-value for
    every channel with ``groups``, else only where the structure test is significant)."""
    out = []
    for ch in range(6):
        e = np.concatenate([s.residual[:, ch] for s in signals])
        diffs = np.concatenate([np.diff(s.residual[:, ch]) for s in signals])
        floor = float(np.sqrt(np.mean(diffs**2) / 2.0))
        rho1 = float(np.mean([autocorrelation(s.residual[:, ch], 1)[1] for s in signals]))
        qs = [ljung_box(s.residual[:, ch]) for s in signals]
        q_total = float(sum(q for q, _ in qs))
        lags = sum(max(1, min(LJUNG_BOX_LAGS, len(s.residual) // 4)) for s in signals)
        p_lb = float(stats.chi2.sf(q_total, lags))
        p_s, s_rms, order, likely, group_p = channel_structure(signals, ch, groups)
        misfit = p_s < ALPHA and s_rms >= MIN_STRUCTURE * floor
        out.append(ChannelDiagnostics(CHANNELS[ch], float(np.sqrt(np.mean(e**2))), float(noise_std[ch]), floor,
                                      rho1, q_total, p_lb, order, p_s, s_rms, likely, misfit, group_p))
    return out


def warning_lines(diags: list[ChannelDiagnostics], figure: str) -> list[str]:
    """One line per flagged channel: the channel, the size of the structure, the likely cause, the figure."""
    lines = []
    for d in diags:
        if not d.misfit:
            continue
        unit = _unit(CHANNELS.index(d.channel))
        lines.append(f"warning: the {d.channel} residual has structure the sensor model lacks "
                     f"({d.structure_rms:.3g} {unit} RMS of {d.rms:.3g}, p = {d.structure_p:.1e}; most like "
                     f"{HINTS[d.likely]}): see {figure}")
    return lines
