"""The operator's external wrench estimated from any controller log. Pure: no I/O.

With the UR's payload configured to ``(m_cfg, c_cfg)`` the sensor reads (conventions, :func:`control.payload.sensor_wrench`)

    w_read = sensor_wrench(p, R, a_o, ω, α) − gravity_wrench(m_cfg, c_cfg, R) + w_ext + b

for the mock-up's true parameters ``p`` and the sensor bias ``b``. With the identified payload ``p̂`` (the sidecar's
config or ``--payload``), the bias calibrated at rest ``b̂`` (sidecar ``bias``) and the flange motion from the logged
actual pose and speed, differentiated once by the zero-phase filter that ``ident fit`` uses
(:func:`trajectories.numerics.motion.estimate_motion`), every row gets

    ŵ_ext = w_read − b̂ − sensor_wrench(p̂, R, a_o, ω, α) + gravity_wrench(m_cfg, c_cfg, R) + k_drag·[v, 0]

(``k_drag`` = ``controller.push_phase.residual_drag``, the identified velocity-proportional residual of the reading,
0 unless configured). With a sensor correction configured (``controller.sensor_correction``) and the
joint speeds given, ``w_read`` loses its fitted systematic errors first, relative to the first row (where the bias
was calibrated at rest): ``w_read ← w_read − (B·e(q̇, ĝ_T) − B₀·e(0, ĝ_T0))``. World axes, torque about the TCP,
N and N·m.

The impulse of a push (:func:`push_impulse`) needs no differentiation at all: over rows ``[a, b)`` the inertial
force integrates to the change of the CoM's momentum, ``Σ m̂ a_c dt = m̂ Δv_c``, so

    Ĵ = Σ_{k∈[a,b)} (r_k − r̄_base) n_k dt + m̂ (v̄_c(b − ½) − v̄_c(a − ½)),    r = w_read − b̂ − (m̂ − m_cfg) g + k_drag v

with ``v_c = v_o + ω × R ĉ`` from the logged twist, unfiltered, ``v̄_c(k + ½) = ½(v_c,k + v_c,k+1)`` (the rows' sum
spans ``t_a − dt/2 … t_b − dt/2``), ``n_k`` the periods a row stood for and ``r̄_base`` the mean of the same
estimate over the quiet ``baseline_s`` before the push (what the static bias has drifted since the calibration).
Row by row this is ``sample_wrench``: the inertial term from the twist differenced between neighbouring half-samples,
``ā_k = (v̄(k + ½) − v̄(k − ½))/(n_k dt)``, whose sum telescopes; it holds no filter's smear, so a window needs to cover
the contact only and no margin of reading noise. With white reading noise ``σ_n`` per row and axis, ``n_b`` baseline
rows and the CoM speed's white noise ``σ_v`` (the twist's, at rest):

    σ_J² = σ_n² dt² Σ n_k² + (dt Σ n_k)² σ_n²/n_b + m̂² σ_v² + Σ_θ (∂Ĵ/∂θ σ_θ)²,    θ ∈ {m, c_x, c_y, c_z}

(the ``Δv̄_c`` of the two ends averages four samples: ``Var = 4 σ_v²/4``), the payload's 1σ ``σ_θ`` from the config's
``uncertainty`` section when it has one, the last term by central differences of the whole estimate. For the rows of
the contact alone and a baseline of ``N_b`` rows this is the Cramér–Rao bound of any unbiased estimate of ``Σ F dt``
from these readings (each row's force is a free unknown seen once): ``σ_J,min = σ_n dt √(n_c (1 + n_c/N_b))``.
Not in σ_J: the bias's random walk between the baseline and the push (``σ_d·√(T_b/3)·T_w``, 4e-4 N·s at the scenarios'
0.002 N/√s) and coloured reading noise (the noise level is taken white). The noise level ``σ_n`` is the robust
spread of first differences of ``ŵ_ext`` over every row of the log, ``1.4826·MAD(Δŵ)/√2``; ``σ_v`` the same of
``v_c`` over the rest rows (robot still).

Electrical spikes (a sample whose force or torque is farther than ``force_spike``/``torque_spike`` from the median of
its ±2 neighbours, the controller's own Eq. 7 thresholds on the vectors' norms) are replaced by that median first.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import median_filter

from control.config import ControllerParams
from control.payload import InertialParams, gravity_wrench, sensor_wrench
from trajectories.numerics.filters import DEFAULT_CUTOFF_HZ, lowpass
from trajectories.numerics.motion import Motion, estimate_motion
from trajectories.numerics.derivatives import angular_velocity_from_rotations, central_derivative
from trajectories.frames import GRAVITY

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
"""Longest extension of a contact on either side (s) while the smoothed force along the push stays positive: the
zero-phase filter's smear lasts ``2.5/f_c`` (:func:`trajectories.numerics.filters.edge_samples`)."""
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

    def configured(self) -> tuple[float, NDArray[np.float64]]:
        """The UR's configured payload ``(m_cfg, c_cfg)``: the identified one unless given."""
        m = self.payload.mass if self.configured_mass is None else self.configured_mass
        c = self.payload.com if self.configured_com is None else self.configured_com
        return float(m), np.asarray(c, dtype=float)


@dataclass(frozen=True)
class WrenchEstimate:
    """Per row (N, 6), world axes, torque about the TCP: ``wrench`` the estimate through ``ident fit``'s filtered
    motion, ``sample_wrench`` the same with the inertial term telescoping sample to sample (module docstring: what
    impulses are summed from); the reading's white-noise level (6,) and the CoM speed's (3,, m/s)."""

    wrench: NDArray[np.float64]
    noise_std: NDArray[np.float64]
    rest_rows: int
    motion: Motion
    reading: NDArray[np.float64]  # the bias-corrected, spike-cleaned reading (N, 6)
    sample_wrench: NDArray[np.float64]
    twist: NDArray[np.float64]  # the logged twist [v, ω] (N, 6), unfiltered (from the pose when not logged)
    weights: NDArray[np.float64]  # periods each row stood for (N,)
    com_speed_std: NDArray[np.float64]


@dataclass(frozen=True)
class ImpulseEstimate:
    """One push: rows ``[start, stop)`` integrated, the impulse (N·s, world) and its 1σ per axis."""

    start: int
    stop: int
    impulse: NDArray[np.float64]
    impulse_std: NDArray[np.float64]
    baseline: NDArray[np.float64]  # (6,) subtracted from the rows of the window


def despike(reading: ArrayLike, force_spike: float, torque_spike: float) -> NDArray[np.float64]:
    """Samples whose force or torque is farther than the spike thresholds (N, N·m, as vectors: Eq. 7 judges ``|F|``
    and ``|τ|``) from their ±2-neighbour median, replaced by that median (all six components)."""
    w = np.asarray(reading, dtype=float).copy()
    med = median_filter(w, size=(5, 1), mode="nearest")
    dev = w - med
    # By the norm, not per axis: an 80 N spike in a random direction keeps every component under the 50 N threshold
    # in 1.3 % of the cases (a 10 N·m torque spike under 8 N·m in 40 %), and one such sample in a push's window or
    # its baseline moves the impulse by up to 0.37 or 0.12 N·s (18 or 6 % of push_x's).
    bad = (np.linalg.norm(dev[:, :3], axis=1) > force_spike) | (np.linalg.norm(dev[:, 3:], axis=1) > torque_spike)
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


def telescoped_rate(x: ArrayLike, weights: ArrayLike, dt: float) -> NDArray[np.float64]:
    """``ā_k = (x̄(k + ½) − x̄(k − ½))/(n_k dt)`` with ``x̄(k + ½) = ½(x_k + x_{k+1})`` (the first and last rows
    one-sided): a rate whose sum ``Σ_{[a,b)} ā_k n_k dt`` is ``x̄(b − ½) − x̄(a − ½)`` exactly."""
    arr = np.asarray(x, dtype=float)
    edges = np.concatenate([arr[:1], 0.5 * (arr[1:] + arr[:-1]), arr[-1:]])
    return np.diff(edges, axis=0) / (np.asarray(weights, dtype=float).reshape(-1, 1) * dt)


def com_velocity(rotation: NDArray[np.float64], twist: NDArray[np.float64], com: ArrayLike) -> NDArray[np.float64]:
    """Velocity of the CoM ``v_c = v_o + ω × R c`` (m/s, world) per row, ``com`` in {T}."""
    c_w = rotation @ np.asarray(com, dtype=float)
    return twist[:, :3] + np.cross(twist[:, 3:], c_w)


def sample_inertial_reading(payload: InertialParams, rotation: NDArray[np.float64], twist: NDArray[np.float64],
                            weights: NDArray[np.float64], dt: float, configured_mass: float,
                            configured_com: ArrayLike) -> NDArray[np.float64]:
    """:func:`inertial_reading` with the rates telescoped sample to sample (:func:`telescoped_rate`): the force
    ``m̂ (g − ā_c) − m_cfg g`` from the CoM velocity itself, so its sum over rows is ``−m̂ Δv̄_c`` plus the static
    part; the torque from ``ā_o``, ``ω``, ``ᾱ``."""
    n = len(twist)
    a_o = telescoped_rate(twist[:, :3], weights, dt)
    alpha = telescoped_rate(twist[:, 3:], weights, dt)
    motion = Motion(np.zeros(n), rotation, twist[:, :3], a_o, twist[:, 3:], alpha, np.ones(n, dtype=bool))
    out = inertial_reading(payload, motion, configured_mass, configured_com)
    a_c = telescoped_rate(com_velocity(rotation, twist, payload.com), weights, dt)
    out[:, :3] = payload.mass * (np.asarray(GRAVITY) - a_c) - configured_mass * np.asarray(GRAVITY)
    return out


def logged_twist(time_s: NDArray[np.float64], pose: NDArray[np.float64], rotation: NDArray[np.float64],
                 speed: ArrayLike | None) -> NDArray[np.float64]:
    """The logged ``actual_TCP_speed`` as it is, else central differences of the pose (unfiltered)."""
    if speed is not None:
        return np.asarray(speed, dtype=float).reshape(len(time_s), 6).copy()
    return np.hstack([central_derivative(pose[:, :3], time_s), angular_velocity_from_rotations(rotation, time_s)])


def _sample_estimate(reading: NDArray[np.float64], rotation: NDArray[np.float64], twist: NDArray[np.float64],
                     weights: NDArray[np.float64], payload: InertialParams, inputs: EstimateInputs,
                     params: ControllerParams) -> NDArray[np.float64]:
    m_cfg, c_cfg = inputs.configured()
    est = reading - sample_inertial_reading(payload, rotation, twist, weights, params.dt, m_cfg, c_cfg)
    if params.push_phase.residual_drag:
        est[:, :3] += params.push_phase.residual_drag * twist[:, :3]
    return est


def estimate_external_wrench(time_s: ArrayLike, pose: ArrayLike, speed: ArrayLike | None, reading: ArrayLike,
                             inputs: EstimateInputs, params: ControllerParams,
                             rate_hz: float | None = None, periods: ArrayLike | None = None,
                             joint_speed: ArrayLike | None = None) -> WrenchEstimate:
    """The module docstring's ``ŵ_ext`` for every row, filtered and sample by sample. ``reading`` is
    ``actual_TCP_force`` (bias subtracted here when ``inputs.bias`` is given, else taken as already unbiased);
    ``params`` at the log's rate; ``periods`` the log's ``model_periods`` (default one per row); ``joint_speed``
    (``actual_qd``, rad/s) when the configured sensor correction is still to be taken out of the reading."""
    t = np.asarray(time_s, dtype=float)
    p = np.asarray(pose, dtype=float)
    motion = estimate_motion(t, p, speed, rate_hz)
    w = np.asarray(reading, dtype=float)
    if inputs.bias is not None:
        w = w - np.asarray(inputs.bias, dtype=float).reshape(1, 6)
    sc = params.sensor_correction
    if sc is not None and joint_speed is not None:
        rot = motion.rotation
        w = sc.corrected(w, joint_speed, rot) + sc.error_world(np.zeros((1, 6)), rot[:1])
    w = despike(w, params.force_spike, params.torque_spike)
    m_cfg, c_cfg = inputs.configured()
    est = w - inertial_reading(inputs.payload, motion, m_cfg, c_cfg)
    drag = params.push_phase.residual_drag
    if drag:
        est[:, :3] += drag * motion.velocity
    weights = np.ones(len(t)) if periods is None else np.asarray(periods, dtype=float).reshape(len(t))
    twist = logged_twist(t, p, motion.rotation, speed)
    sample = _sample_estimate(w, motion.rotation, twist, weights, inputs.payload, inputs, params)
    rest = rest_rows(motion)
    v_c = com_velocity(motion.rotation, twist, inputs.payload.com)
    # The reading's noise from every row with the inertial term removed (the MAD ignores the few differences a
    # push's edges make): seven times the rows of the rest phase alone, whose σ_n scattered 9 % (1σ) from log to
    # log on push_x, and the noise of a moving arm is the one a push is summed over.
    return WrenchEstimate(est, noise_level(est, motion.valid), int(np.count_nonzero(rest)), motion, w, sample, twist,
                          weights, noise_level(v_c, rest))


def smoothed_force(estimate: WrenchEstimate, rate_hz: float) -> NDArray[np.float64]:
    """The sample-by-sample estimate's force (N, 3), low-passed as the motion, less its median at rest (what the
    estimate holds at rest, the bias's drift since the calibration or a payload's static error, is no push)."""
    rest = rest_rows(estimate.motion)
    force = lowpass(estimate.sample_wrench[:, :3], rate_hz)
    return force - np.median(force[rest] if np.count_nonzero(rest) >= 10 else force, axis=0)


def contact_rows(estimate: WrenchEstimate, rate_hz: float) -> NDArray[np.bool_]:
    """Contact: :func:`smoothed_force` above ``CONTACT_SIGMAS`` of its own spread at rest (and above
    ``CONTACT_FLOOR_N``), away from the log's ends (``motion.valid``)."""
    rest = rest_rows(estimate.motion)
    smooth = np.linalg.norm(smoothed_force(estimate, rate_hz), axis=1)
    pool = smooth[rest] if np.count_nonzero(rest) >= 10 else smooth
    spread = MAD_TO_STD * float(np.median(np.abs(pool - np.median(pool)))) + float(np.median(pool))
    # Not within the filter's edge transients at the log's ends (a push there could not be measured anyway).
    return estimate.motion.valid & (smooth > max(CONTACT_FLOOR_N, CONTACT_SIGMAS * spread))


def extend_contact(smooth: NDArray[np.float64], start: int, stop: int, lower: int, upper: int,
                   max_rows: int) -> tuple[int, int]:
    """Rows ``[start, stop)`` of a contact widened on each side (not past ``lower``/``upper``, at most ``max_rows``)
    while the smoothed force along the contact's mean direction stays positive: the threshold crossing cuts the
    ramps of a soft push, the zero crossing does not (a step's zero-phase smear crosses zero before the step)."""
    u = smooth[start:stop].sum(axis=0)
    u = u / max(float(np.linalg.norm(u)), 1e-12)
    along = smooth @ u
    lo, hi = start, stop
    while lo > lower and start - lo < max_rows and along[lo - 1] > 0.0:
        lo -= 1
    while hi < upper and hi - stop < max_rows and along[hi] > 0.0:
        hi += 1
    return lo, hi


def push_impulse(estimate: WrenchEstimate, start: int, stop: int, quiet: NDArray[np.bool_], params: ControllerParams,
                 inputs: EstimateInputs) -> ImpulseEstimate:
    """Impulse over rows ``[start, stop)`` with the module docstring's baseline and σ. ``quiet``: rows outside
    every push's window (baseline candidates). The payload term of σ_J re-estimates the window with the payload
    moved by ±σ (``inputs.payload_std``; none without it)."""
    dt = params.dt
    weights = estimate.weights
    nb = int(round(BASELINE_S / dt))
    candidates = np.flatnonzero(quiet[:start] & estimate.motion.valid[:start])[-nb:]
    base_rows = candidates if len(candidates) >= 10 else np.array([], dtype=np.int64)
    lo_row = int(base_rows[0]) if len(base_rows) else start

    def window(sample: NDArray[np.float64], offset: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        baseline = sample[base_rows - offset].mean(axis=0) if len(base_rows) else np.zeros(6)
        seg = (sample[start - offset:stop - offset] - baseline) * weights[start:stop, None]
        return seg[:, :3].sum(axis=0) * dt, baseline

    impulse, baseline = window(estimate.sample_wrench, 0)
    w = weights[start:stop]
    sn = estimate.noise_std[:3]
    var = (sn * dt) ** 2 * float(np.sum(w**2)) + (inputs.payload.mass * estimate.com_speed_std) ** 2
    if len(base_rows):
        var = var + (float(np.sum(w)) * dt) ** 2 * sn**2 / len(base_rows)
    std = inputs.payload_std
    if std is not None:
        p = inputs.payload
        perturbations = [(replace(p, mass=p.mass + std.mass), replace(p, mass=p.mass - std.mass), std.mass)]
        for i, s in enumerate(std.com):
            d = np.zeros(3)
            d[i] = s
            perturbations.append((replace(p, com=p.com + d), replace(p, com=p.com - d), s))
        # Only the inertial term depends on p̂: the bias-corrected reading stays, the inertial reading changes. One
        # row of context on each side keeps the telescoped rates of the rows used those of the whole log.
        a, z = max(lo_row - 1, 0), min(stop + 1, len(weights))
        sl = slice(a, z)
        for hi, lo, s in perturbations:
            if not s:
                continue
            j = [window(_sample_estimate(estimate.reading[sl], estimate.motion.rotation[sl], estimate.twist[sl],
                                         weights[sl], q, inputs, params), a)[0] for q in (hi, lo)]
            var = var + ((j[0] - j[1]) / 2.0) ** 2
    return ImpulseEstimate(start, stop, impulse, np.sqrt(var), baseline)


def impulse_noise_floor(noise_std: float, dt: float, contact_rows: int, baseline_rows: int) -> float:
    """Cramér–Rao bound (N·s, one axis) of any unbiased estimate of ``Σ F dt`` over ``contact_rows`` rows of
    readings with white noise ``noise_std`` (N), the bias known from ``baseline_rows`` rest rows: every row's force
    is a free unknown seen once, so ``σ_J,min = σ_n dt √(n_c (1 + n_c/N_b))``."""
    return float(noise_std * dt * np.sqrt(contact_rows * (1.0 + contact_rows / max(baseline_rows, 1))))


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
