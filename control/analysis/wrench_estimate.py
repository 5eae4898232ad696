"""The operator's external wrench estimated from any controller log (issue 16). Pure: no I/O.

With the UR's payload configured to ``(m_cfg, c_cfg)`` the sensor reads (conventions, :func:`control.payload.sensor_wrench`)

    w_read = sensor_wrench(p, R, a_o, ω, α) − gravity_wrench(m_cfg, c_cfg, R) + w_ext + b

for the mock-up's true parameters ``p`` and the sensor bias ``b``. With the identified payload ``p̂`` (the sidecar's
config or ``--payload``), the bias calibrated at rest ``b̂`` (sidecar ``bias``) and the flange motion from the logged
actual pose and speed, differentiated once by the zero-phase filter that ``ident fit`` uses
(:func:`ident.motion.estimate_motion`), every row gets

    ŵ_ext = w_read − b̂ − sensor_wrench(p̂, R, a_o, ω, α) + gravity_wrench(m_cfg, c_cfg, R) + k_drag·[v, 0]

(``k_drag`` = ``controller.push_phase.residual_drag``, the identified velocity-proportional residual of the reading,
0 unless configured). World axes, torque about the TCP, N and N·m.

Its 1σ, per row and axis: the sensor's white noise ``σ_n``, measured on the log's rest rows (robot still) as the
robust spread of first differences, ``1.4826·MAD(Δw)/√2``. Per push (:func:`push_impulse`), the impulse
``Ĵ = Σ F̂ dt`` over the contact ± a margin, minus a local baseline (the mean of the estimate over the quiet
``baseline_s`` before it: what the static bias has drifted since the calibration) has

    σ_J² = n σ_n² dt² + (n dt)² σ_n²/n_b + Σ_θ (∂Ĵ/∂θ σ_θ)²

for ``n`` rows in the window, ``n_b`` baseline rows and the payload's 1σ ``σ_θ`` (mass and CoM, from the config's
``uncertainty`` section when it has one), the last term by central differences of the whole estimate.
Electrical spikes (a sample farther than ``force_spike``/``torque_spike`` from the median of its ±2 neighbours, the
controller's own Eq. 7 thresholds) are replaced by that median first.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import median_filter

from control.config import ControllerParams
from control.payload import InertialParams, gravity_wrench, sensor_wrench
from ident.motion import DEFAULT_CUTOFF_HZ, Motion, estimate_motion, lowpass

REST_SPEED_M_S = 0.002
"""Rest rows for the noise level: translational speed below 2 mm/s and angular below 0.01 rad/s."""
REST_ANGULAR_RAD_S = 0.01
MAD_TO_STD = 1.4826
"""``σ = 1.4826·MAD`` for a normal distribution."""
CONTACT_FLOOR_N = 0.5
"""Smallest force (N) of the smoothed estimate taken as contact, whatever the noise (a noise-free log)."""
CONTACT_SIGMAS = 6.0
"""Contact where the smoothed estimate's force exceeds this many σ of its own spread at rest."""
MARGIN_S = 2.5 / DEFAULT_CUTOFF_HZ
"""Each push's window is widened by this on both sides (s): the zero-phase filter's smear of the inertial term
lasts ``2.5/f_c`` (:func:`ident.motion.edge_samples`)."""
BASELINE_S = 1.0
"""Quiet rows before a push whose mean estimate is the drift of the bias since the calibration."""


@dataclass(frozen=True)
class PayloadStd:
    """1σ of the identified payload (``ident fit``'s ``uncertainty``): mass (kg), CoM (m, {T})."""

    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class EstimateInputs:
    """What the estimate needs beside the log: the identified payload and its σ, the UR's configured payload, the
    bias calibrated at rest (N, N·m) and the sidecar's initial pose."""

    payload: InertialParams
    payload_std: PayloadStd | None = None
    configured_mass: float | None = None  # the UR's set_payload (default: the identified payload's)
    configured_com: NDArray[np.float64] | None = None
    bias: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class WrenchEstimate:
    """Per row: the estimated external wrench (N, 6), world axes, torque about the TCP; the noise level (6,)."""

    wrench: NDArray[np.float64]
    noise_std: NDArray[np.float64]
    rest_rows: int
    motion: Motion
    reading: NDArray[np.float64]  # the bias-corrected, spike-cleaned reading (N, 6)


@dataclass(frozen=True)
class ImpulseEstimate:
    """One push: rows ``[start, stop)`` integrated, the impulse (N·s, world) and its 1σ per axis."""

    start: int
    stop: int
    impulse: NDArray[np.float64]
    impulse_std: NDArray[np.float64]
    baseline: NDArray[np.float64]  # (6,) subtracted from the rows of the window


def despike(reading: ArrayLike, force_spike: float, torque_spike: float) -> NDArray[np.float64]:
    """Samples farther than the spike thresholds (N, N·m) from their ±2-neighbour median, replaced by that median."""
    w = np.asarray(reading, dtype=float).copy()
    med = median_filter(w, size=(5, 1), mode="nearest")
    limit = np.array([force_spike] * 3 + [torque_spike] * 3)
    bad = np.abs(w - med) > limit
    w[bad] = med[bad]
    return w


def rest_rows(motion: Motion) -> NDArray[np.bool_]:
    """Rows where the flange is still (module constants) and the filter has no edge transient."""
    return (motion.valid & (np.linalg.norm(motion.velocity, axis=1) < REST_SPEED_M_S)
            & (np.linalg.norm(motion.omega, axis=1) < REST_ANGULAR_RAD_S))


def noise_level(x: ArrayLike, rows: NDArray[np.bool_]) -> NDArray[np.float64]:
    """White-noise σ per column from first differences within ``rows``: ``1.4826·MAD(Δx)/√2`` (robust to drift,
    steps and a push)."""
    arr = np.asarray(x, dtype=float)
    pair = rows[1:] & rows[:-1]
    if np.count_nonzero(pair) < 10:
        pair = np.ones(len(arr) - 1, dtype=bool)
    d = np.diff(arr, axis=0)[pair]
    return MAD_TO_STD * np.median(np.abs(d - np.median(d, axis=0)), axis=0) / np.sqrt(2.0)


def inertial_reading(payload: InertialParams, motion: Motion, configured_mass: float,
                     configured_com: ArrayLike) -> NDArray[np.float64]:
    """What the sensor reads with no external wrench and no bias: ``sensor_wrench(p̂) − gravity_wrench(cfg)``."""
    c_cfg = np.asarray(configured_com, dtype=float)
    out = np.empty((len(motion.time), 6))
    for k in range(len(motion.time)):
        rk = motion.rotation[k]
        out[k] = (sensor_wrench(payload, rk, motion.accel[k], motion.omega[k], motion.alpha[k])
                  - gravity_wrench(configured_mass, c_cfg, rk))
    return out


def estimate_external_wrench(time_s: ArrayLike, pose: ArrayLike, speed: ArrayLike | None, reading: ArrayLike,
                             inputs: EstimateInputs, params: ControllerParams,
                             rate_hz: float | None = None) -> WrenchEstimate:
    """The module docstring's ``ŵ_ext`` for every row. ``reading`` is ``actual_TCP_force`` (bias subtracted here
    when ``inputs.bias`` is given, else taken as already unbiased); ``params`` at the log's rate."""
    t = np.asarray(time_s, dtype=float)
    motion = estimate_motion(t, pose, speed, rate_hz)
    w = np.asarray(reading, dtype=float)
    if inputs.bias is not None:
        w = w - np.asarray(inputs.bias, dtype=float).reshape(1, 6)
    w = despike(w, params.force_spike, params.torque_spike)
    m_cfg = inputs.payload.mass if inputs.configured_mass is None else inputs.configured_mass
    c_cfg = inputs.payload.com if inputs.configured_com is None else inputs.configured_com
    est = w - inertial_reading(inputs.payload, motion, m_cfg, c_cfg)
    drag = params.push_phase.residual_drag
    if drag:
        est[:, :3] += drag * motion.velocity
    rest = rest_rows(motion)
    return WrenchEstimate(est, noise_level(w, rest), int(np.count_nonzero(rest)), motion, w)


def contact_rows(estimate: WrenchEstimate, rate_hz: float) -> NDArray[np.bool_]:
    """Contact: the estimate's force, low-passed as the motion and less its median at rest, above
    ``CONTACT_SIGMAS`` of its own spread at rest (and above ``CONTACT_FLOOR_N``)."""
    rest = rest_rows(estimate.motion)
    force = lowpass(estimate.wrench[:, :3], rate_hz)
    # What the estimate holds at rest (the bias's drift since the calibration, a payload's static error) is no push.
    force = force - np.median(force[rest] if np.count_nonzero(rest) >= 10 else force, axis=0)
    smooth = np.linalg.norm(force, axis=1)
    pool = smooth[rest] if np.count_nonzero(rest) >= 10 else smooth
    spread = MAD_TO_STD * float(np.median(np.abs(pool - np.median(pool)))) + float(np.median(pool))
    return smooth > max(CONTACT_FLOOR_N, CONTACT_SIGMAS * spread)


def _rows(motion: Motion, start: int, stop: int) -> Motion:
    sl = slice(start, stop)
    return Motion(motion.time[sl], motion.rotation[sl], motion.velocity[sl], motion.accel[sl], motion.omega[sl],
                  motion.alpha[sl], motion.valid[sl])


def _window_impulse(est: NDArray[np.float64], weights: NDArray[np.float64], start: int, stop: int,
                    base_rows: NDArray[np.int64], dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    baseline = est[base_rows].mean(axis=0) if len(base_rows) else np.zeros(6)
    seg = (est[start:stop] - baseline) * weights[start:stop, None]
    return seg[:, :3].sum(axis=0) * dt, baseline


def push_impulse(estimate: WrenchEstimate, start: int, stop: int, quiet: NDArray[np.bool_], params: ControllerParams,
                 inputs: EstimateInputs, periods: ArrayLike | None = None) -> ImpulseEstimate:
    """Impulse over rows ``[start, stop)`` with the module docstring's baseline and σ. ``quiet``: rows outside
    every push's window (baseline candidates). The payload term of σ_J re-estimates the window with the payload
    moved by ±σ (``inputs.payload_std``; none without it)."""
    dt = params.dt
    n_rows = len(estimate.wrench)
    weights = np.ones(n_rows) if periods is None else np.asarray(periods, dtype=float).reshape(n_rows)
    nb = int(round(BASELINE_S / dt))
    candidates = np.flatnonzero(quiet[:start] & estimate.motion.valid[:start])[-nb:]
    base_rows = candidates if len(candidates) >= 10 else np.array([], dtype=np.int64)
    impulse, baseline = _window_impulse(estimate.wrench, weights, start, stop, base_rows, dt)
    n_eff = float(weights[start:stop].sum())
    sn = estimate.noise_std[:3]
    var = n_eff * (sn * dt) ** 2
    if len(base_rows):
        var = var + (n_eff * dt) ** 2 * sn**2 / len(base_rows)
    std = inputs.payload_std
    if std is not None:
        p = inputs.payload
        perturbations = [(replace(p, mass=p.mass + std.mass), replace(p, mass=p.mass - std.mass), std.mass)]
        for i, s in enumerate(std.com):
            d = np.zeros(3)
            d[i] = s
            perturbations.append((replace(p, com=p.com + d), replace(p, com=p.com - d), s))
        for hi, lo, s in perturbations:
            if not s:
                continue
            # Only the inertial term depends on p̂: the bias-corrected reading stays, the inertial reading changes.
            m_cfg = p.mass if inputs.configured_mass is None else inputs.configured_mass
            c_cfg = p.com if inputs.configured_com is None else inputs.configured_com
            lo_row = int(base_rows[0]) if len(base_rows) else start
            part = _rows(estimate.motion, lo_row, stop)
            j = []
            for q in (hi, lo):
                est = estimate.reading[lo_row:stop] - inertial_reading(q, part, m_cfg, c_cfg)
                if params.push_phase.residual_drag:
                    est[:, :3] += params.push_phase.residual_drag * part.velocity
                j.append(_window_impulse(est, weights[lo_row:stop], start - lo_row, stop - lo_row,
                                         base_rows - lo_row, dt)[0])
            var = var + ((j[0] - j[1]) / 2.0) ** 2
    return ImpulseEstimate(start, stop, impulse, np.sqrt(var), baseline)


def momentum_error_std(received: ArrayLike, impulse: ArrayLike, impulse_std: ArrayLike) -> float:
    """1σ (percentage points) of ``100‖P − J‖/‖J‖`` from ``σ_J`` (independent axes), to first order in ``J``:
    ``∂e/∂J = −100 [d/(‖d‖ ‖J‖) + ‖d‖ J/‖J‖³]`` with ``d = P − J``."""
    p, j, s = (np.asarray(x, dtype=float) for x in (received, impulse, impulse_std))
    d = p - j
    nd, nj = float(np.linalg.norm(d)), float(np.linalg.norm(j))
    if nj == 0.0:
        return float("nan")
    grad = -100.0 * ((d / nd if nd > 0 else np.zeros(3)) / nj + nd * j / nj**3)
    return float(np.sqrt(np.sum((grad * s) ** 2)))
