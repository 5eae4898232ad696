"""The time skew between the wrench samples and the motion samples of a log, from the payload's own inertial
reaction, with 1σ. Pure math, no I/O (``control characterize``).

On a sweep of known payload (the identified one) the sensor must read, with no external wrench,
``p(t) = sensor_wrench(payload, R, a_o, ω, α) − gravity_wrench(configured payload)``
(:func:`control.analysis.wrench_estimate.inertial_reading`, the project's one payload model) on the motion measured
from the logged poses (:func:`trajectories.numerics.motion.estimate_motion`, zero-phase). In the sensor frame ``{T}``
(``w_T = Bᵀ w``, where a zeroing offset and a bias are constant) the reading is that wrench ``s`` late::

    m_T(t_i) = p_T(t_i − s) + o_j + noise          (o_j: one constant 6-vector per log j)

Both series go through the same zero-phase low-pass (no delay of its own). ``p_T(t − s)`` is a cubic spline of the
samples; ``s`` is found on a 0.5 ms grid over ``[−50, 100]`` ms, then refined (Brent), with the offsets solved for
each ``s`` and each axis weighted by ``1/σ_a²`` of its residual. 1σ: the batch-means sandwich (score sums over
0.5 s batches, so correlated residuals — coloured sensor noise, the filter — are counted honestly), with the
offsets partialled out: ``σ_s² = Σ_b (Σ_{i∈b} g_i)² / (Σ_i Σ_a w_a J_ia²)²``, ``J = −ṗ_T(t − s)`` demeaned per log,
``g_i = Σ_a w_a J_ia r_ia``, times ``B/(B − 1)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar

from control.analysis.wrench_estimate import inertial_reading
from control.payload import InertialParams
from trajectories.frames import wrench_world_to_tcp
from trajectories.numerics.gaps import fill_missed_cycles
from trajectories.numerics.motion import estimate_motion
from trajectories.numerics.filters import lowpass

CUTOFF_HZ = 30.0
"""Zero-phase low-pass of both series (Hz): above the 15 Hz band, below the double difference's noise."""
SEARCH_S = (-0.05, 0.1)
"""Skews searched (s)."""
BATCH_S = 0.5
"""Length of one batch of the σ (s)."""


@dataclass(frozen=True)
class SkewSegment:
    """One log's series in ``{T}``: times (s), the measured and the predicted wrench (N, N·m), both filtered."""

    time: NDArray[np.float64]
    measured: NDArray[np.float64]
    predicted: NDArray[np.float64]


@dataclass(frozen=True)
class SkewFit:
    skew_s: float
    skew_std_s: float
    residual_std: NDArray[np.float64]  # per axis, N and N·m
    samples: int


def skew_segment(time_s: ArrayLike, pose: ArrayLike, reading: ArrayLike, payload: InertialParams,
                 configured_mass: float = 0.0, configured_com: ArrayLike = (0.0, 0.0, 0.0),
                 cutoff_hz: float = CUTOFF_HZ) -> SkewSegment:
    """One log's :class:`SkewSegment`: the motion from the poses alone (world; central differences are centred on
    the sample, while a logged speed may be an integrator's step behind its pose: MuJoCo's semi-implicit Euler
    speed is half a step old, which read as −0.5 ms of skew), the payload's reading on it
    (the controller's payload ``configured_*`` compensated, as in ``actual_TCP_force``), both low-passed and in
    ``{T}``; the filter's edge samples dropped."""
    # The filter runs over samples: a log's missed cycles first go back onto the robot's grid (trajectories.numerics.gaps).
    t, pose, (reading,), _ = fill_missed_cycles(time_s, pose, reading)
    rate = float((len(t) - 1) / (t[-1] - t[0]))
    motion = estimate_motion(t, pose, None, rate, cutoff_hz)
    predicted = inertial_reading(payload, motion, configured_mass, configured_com)
    measured = lowpass(np.asarray(reading, dtype=float), rate, cutoff_hz)
    keep = motion.valid
    rot = motion.rotation[keep]
    return SkewSegment(t[keep], wrench_world_to_tcp(rot, measured[keep]), wrench_world_to_tcp(rot, predicted[keep]))


class _Problem:
    def __init__(self, segments: list[SkewSegment]) -> None:
        self.segments = segments
        self.splines = [CubicSpline(s.time, s.predicted, axis=0) for s in segments]
        self.weights = np.ones(6)

    def shifted(self, s: float) -> list[NDArray[np.float64]]:
        return [spl(seg.time - s) for seg, spl in zip(self.segments, self.splines)]

    def residuals(self, s: float) -> list[NDArray[np.float64]]:
        out = []
        for seg, p in zip(self.segments, self.shifted(s)):
            r = seg.measured - p
            out.append(r - r.mean(axis=0))  # the log's offset o_j, solved
        return out

    def cost(self, s: float) -> float:
        return float(sum(np.sum(r * r * self.weights) for r in self.residuals(s)))


def fit_wrench_skew(segments: list[SkewSegment]) -> SkewFit:
    """The module docstring's ``s`` and its 1σ from one or more logs."""
    prob = _Problem(segments)
    # Weights from the residual at the best grid point with force-and-torque-scaled units, then again.
    grid = np.arange(SEARCH_S[0], SEARCH_S[1] + 1e-12, 0.0005)
    for _ in range(2):
        costs = [prob.cost(float(s)) for s in grid]
        s0 = float(grid[int(np.argmin(costs))])
        res = np.vstack(prob.residuals(s0))
        prob.weights = 1.0 / np.maximum(np.var(res, axis=0), 1e-12)
    sol = minimize_scalar(prob.cost, bounds=(s0 - 0.001, s0 + 0.001), method="bounded",
                          options={"xatol": 1e-8})
    s_hat = float(sol.x)
    res_list = prob.residuals(s_hat)
    w = prob.weights
    bread = 0.0
    batch_scores: list[float] = []
    for seg, spl, r in zip(segments, prob.splines, res_list):
        jac = -spl(seg.time - s_hat, 1)
        jac = jac - jac.mean(axis=0)
        bread += float(np.sum(w * jac * jac))
        g = np.sum(w * jac * r, axis=1)
        rate = (len(seg.time) - 1) / (seg.time[-1] - seg.time[0])
        n_b = max(1, int(round(BATCH_S * rate)))
        batch_scores += [float(np.sum(g[i:i + n_b])) for i in range(0, len(g), n_b)]
    nb = len(batch_scores)
    var = (nb / max(nb - 1, 1)) * float(np.sum(np.square(batch_scores))) / bread**2
    res = np.vstack(res_list)
    return SkewFit(s_hat, math.sqrt(var), np.std(res, axis=0), len(res))
