"""Held-out validation of an inertial fit: predict a log the fit did not see and score the prediction per channel.

For a held-out log with filtered motion and wrench (the same zero-phase filter as the fit, :mod:`trajectories.numerics.filters`),
in the sensor frame ``{T}`` (N, N·m)::

    ŵ_T,k = Y_T,k · π̂ + β,      β_j = mean_k (w_T,kj − Y_T,kj · π̂)

``π̂`` the fitted inertial parameters; ``β`` the held-out log's **own** sensor bias, re-estimated from it alone
(a sensor is re-zeroed between recordings; only the bias is taken from the held-out data). Per channel ``j``::

    NRMSE_j = RMS(w − ŵ) / std(w),        R²_j = 1 − Σ(w − ŵ)² / Σ(w − mean w)²

so a constant prediction (the mean) has NRMSE 1 and R² 0: a channel with ``R² < 0`` is predicted **worse than a
constant**. That only means something where the channel carries signal: its standard deviation must reach
:data:`SIGNAL_FACTOR` times the noise the filter leaves, ``g·σ_j`` (``σ_j`` the fit's white-noise level,
``g² = Σ r_k²`` the noise gain of the filter's impulse response ``r``). A log is flagged when any such channel is
worse than a constant.

For a payload of another mass ``m'`` with the same CoM and inertia, on a translation sweep (no rotation),
every channel is ``m`` times a signal of the motion, so ``NRMSE_j = |m − m'|/m'`` (m the fitted mass) in every
channel with signal: the closed form of ``tests/test_validation_holdout.py``.

Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from trajectories.numerics.filters import DEFAULT_CUTOFF_HZ, lowpass
from ident.regressor import CHANNELS, N_INERTIAL, tcp_regressor_rows
from trajectories.frames import wrench_world_to_tcp

SIGNAL_FACTOR = 3.0
"""A channel is scored against "a constant" only when its std is at least this many filtered-noise levels."""


@dataclass
class HeldOutScore:
    """Scores of one held-out log (channels ``Fx … τz`` in ``{T}``)."""

    name: str
    nrmse: NDArray[np.float64]  # (6,)
    r2: NDArray[np.float64]  # (6,)
    bias: NDArray[np.float64]  # (6,) N, N·m, {T}: the held-out log's own
    signal: NDArray[np.bool_]  # (6,) the channel carries signal above the filtered noise
    spread: NDArray[np.float64]  # (6,) std of the measured (filtered) wrench, N, N·m
    samples: int
    measured: NDArray[np.float64] = field(repr=False, default=None)  # type: ignore[assignment]  (n, 6), for plots
    predicted: NDArray[np.float64] = field(repr=False, default=None)  # type: ignore[assignment]
    time: NDArray[np.float64] = field(repr=False, default=None)  # type: ignore[assignment]  s from the log's start

    @property
    def worse_than_constant(self) -> list[str]:
        return [c for c, r, s in zip(CHANNELS, self.r2, self.signal) if s and r < 0.0]

    @property
    def flagged(self) -> bool:
        return bool(self.worse_than_constant)

    def to_dict(self) -> dict[str, object]:
        return {"log": self.name, "samples": self.samples,
                "nrmse": dict(zip(CHANNELS, map(float, self.nrmse))), "r2": dict(zip(CHANNELS, map(float, self.r2))),
                "bias": [float(b) for b in self.bias], "signal": dict(zip(CHANNELS, map(bool, self.signal))),
                "std": dict(zip(CHANNELS, map(float, self.spread))),
                "worse_than_constant": self.worse_than_constant, "flagged": self.flagged}


def filtered_noise_gain(rate_hz: float, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> float:
    """``g``: the std of unit white noise after :func:`trajectories.numerics.filters.lowpass`, from its impulse response."""
    n = int(max(64, 20 * rate_hz / cutoff_hz))
    impulse = np.zeros((2 * n + 1, 1))
    impulse[n] = 1.0
    return float(np.sqrt(np.sum(lowpass(impulse, rate_hz, cutoff_hz) ** 2)))


def score_held_out(name: str, rotation: NDArray[np.float64], accel: NDArray[np.float64], omega: NDArray[np.float64],
                   alpha: NDArray[np.float64], wrench_filtered: NDArray[np.float64], pi: NDArray[np.float64],
                   noise_std: NDArray[np.float64], rate_hz: float, cutoff_hz: float = DEFAULT_CUTOFF_HZ,
                   time: NDArray[np.float64] | None = None, keep: bool = False) -> HeldOutScore:
    """Score the prediction of one held-out log on its valid samples (world-axis inputs, as :class:`Motion`);
    ``keep`` keeps the measured and predicted series (and ``time``) for plots."""
    rows = tcp_regressor_rows(rotation, accel, omega, alpha, bias=False)
    pred = np.einsum("jpn,p->nj", rows, np.asarray(pi, dtype=float)[:N_INERTIAL])
    meas = wrench_world_to_tcp(rotation, wrench_filtered)
    bias = np.mean(meas - pred, axis=0)
    pred = pred + bias
    err = meas - pred
    spread = np.std(meas, axis=0)
    ss_res = np.sum(err**2, axis=0)
    ss_tot = np.sum((meas - meas.mean(axis=0)) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        nrmse = np.sqrt(np.mean(err**2, axis=0)) / spread
        r2 = 1.0 - ss_res / ss_tot
    signal = spread >= SIGNAL_FACTOR * filtered_noise_gain(rate_hz, cutoff_hz) * np.asarray(noise_std, dtype=float)
    return HeldOutScore(name, nrmse, r2, bias, signal, spread, len(meas), meas if keep else None, pred if keep else None,
                        time if keep else None)


def warning_line(score: HeldOutScore, figure: str) -> str:
    """One line for a flagged held-out log."""
    worst = ", ".join(f"{c} R² {r:.2f}" for c, r, s in zip(CHANNELS, score.r2, score.signal) if s and r < 0)
    return (f"warning: the fit predicts held-out {score.name} worse than a constant ({worst}): another payload, "
            f"or a model that does not hold there; see {figure}")
