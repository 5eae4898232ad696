"""Damping and decay of the emulated body from coasts (and pushes): b_t, λ_t, λ_r.

Controller model (Eqs. 10–11, 15), per step ``dt = 1/f_c``::

    v_{k+1} = λ_t · (v_k + (F_k − b_t v_k)/m · dt),        ω_{k+1} = λ_r · (ω_k + α_k dt)

In a coast (``F = 0``) the speed decays geometrically, ``s(t) = s₀ · exp(−k t)`` with (Eq. 17)::

    k = −f_c · ln(λ_t (1 − b_t dt/m)) ≈ b_t/m − f_c ln λ_t        (1/s)

so a pure coast determines only ``k`` (this module uses the exact per-step form); b_t and λ_t separately need
pushes, where the filtered force ``F_k`` (logged ``wrench_filtered``) enters with gain ``λ_t dt/m``. The angular
rate ``k_r = −f_c ln λ_r`` comes from the angular-speed decay. The residual force the sensor reads during coasts
(the paper's residual drag) is fitted as ``−k_drag·v`` (:func:`fit_residual_drag`); the improved push phase can add
it back (``controller.push_phase.residual_drag``). All fits are least squares in CasADi/IPOPT with
bounds ``k ≥ 0`` (i.e. ``0 < λ ≤ 1`` and ``b_t ≥ 0``). Decay fits use the robot's motion after the servo's
transient (:func:`servo_settle_s`), with a batch-means 1σ widened by the rate's sensitivity to that window;
the rotational one fits the angular momentum ``L = R I_B Rᵀ ω`` (:func:`angular_momentum`). Each value's data
source is recorded (:data:`SOURCES`).

Pure math: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajectories.numerics.coasts import CoastSegment
from control.interrupts import resurface


SETTLE_TIME_CONSTANTS = 12.0
"""Left out at the start of each coast, in time constants of the servo's slower stage (:func:`servo_settle_s`).

The robot follows the model through the servo: a critically damped set-point follower (``ω_s = 2/lookahead``),
then critically damped joints (``ω_j = √gain``; ``docs/how-it-works/simulator.md``). A coast's model speed ``s₀ e^(−kt)``
comes out of each stage as ``H(−k) s₀ e^(−kt)`` plus transients ``(c₁ + c₂ t) e^(−ω t)`` started by the push's
end: the mode keeps the model's rate ``k`` exactly (only its amplitude changes), the transients do not. With
``k_r ≈ 3.8/s`` (λ_r = 0.97 at 125 Hz) the rotational coast decays by e within 0.26 s, so fitting from the coast's
first row lets the transient bend the rate (10 % on ``control demo``). After 12 time constants the transient is
below 1e-4 of its start."""


def servo_settle_s(lookahead_s: float, gain: float) -> float:
    """Time (s) for the servo's transient to die out: ``SETTLE_TIME_CONSTANTS / min(2/lookahead, √gain)``
    (0.54 s at the defaults 0.05 s, 500/s²)."""
    return SETTLE_TIME_CONSTANTS / min(2.0 / lookahead_s, math.sqrt(gain))


@dataclass
class DecayFit:
    """A rate ``k`` (1/s) fitted to profiles ``s₀,i·exp(−k (t − t₀,i))`` over coast segments (``s₀,i`` one per
    segment and component for vector profiles)."""

    k: float
    k_std: float  # 1σ: the larger of batch-means and segment-scatter, window sensitivities added (fit_decay_settled)
    s0: list[float]
    rms: float  # profile RMS error (m/s, rad/s or kg·m²/s)
    correlation: float  # Pearson, measured vs fitted, all segments
    samples: int
    segments: int
    source: str = "robot"  # which data: the robot's measured motion
    quantity: str = "speed"  # what decays: 'speed', 'velocity' (components) or 'angular momentum'
    settle_s: float = 0.0  # left out at each coast's start (s)
    k_std_statistical: float = float("nan")  # 1σ from the residuals alone
    k_settle_shift: float = 0.0  # k with twice the settle window minus k (1/s), added in quadrature to k_std
    k_split_shift: float = 0.0  # k of the windows' late halves minus their early halves (1/s); half of it added


@dataclass
class DampingResult:
    """Fitted damping/decay, as per-step values at ``rate_hz`` (the config's rate)."""

    rate_hz: float
    mass: float
    translational: DecayFit | None
    rotational: DecayFit | None
    translational_damping: float
    translational_decay: float
    rotational_decay: float
    translational_damping_std: float | None
    translational_decay_std: float | None
    rotational_decay_std: float | None
    identifiable: str  # 'k only' | 'b_t and λ_t' | 'none'
    kept: str | None  # which parameter was kept as configured
    notes: list[str] = field(default_factory=list)
    residual_drag: DragFit | None = None  # the coasts' residual force against the robot velocity
    sources: dict[str, str] = field(default_factory=dict)  # per value: which data it comes from (SOURCES' keys)

    def to_dict(self) -> dict[str, Any]:
        def fit_d(f: DecayFit | None) -> dict[str, Any] | None:
            if f is None:
                return None
            return {"k_per_s": f.k, "k_std_per_s": f.k_std, "k_std_statistical_per_s": f.k_std_statistical,
                    "k_settle_shift_per_s": f.k_settle_shift,
                    "k_split_shift_per_s": f.k_split_shift, "settle_s": f.settle_s, "quantity": f.quantity,
                    "source": f.source, "rms": f.rms, "correlation": f.correlation,
                    "segments": f.segments, "samples": f.samples}
        return {
            "rate_hz": self.rate_hz, "mass": self.mass,
            "translational_damping": self.translational_damping,
            "translational_damping_std": self.translational_damping_std,
            "translational_decay": self.translational_decay,
            "translational_decay_std": self.translational_decay_std,
            "rotational_decay": self.rotational_decay, "rotational_decay_std": self.rotational_decay_std,
            "translational_fit": fit_d(self.translational), "rotational_fit": fit_d(self.rotational),
            "identifiable": self.identifiable, "kept_as_configured": self.kept, "notes": list(self.notes),
            "sources": dict(self.sources),
            "residual_drag": None if self.residual_drag is None else {
                "coefficient_n_s_per_m": self.residual_drag.coefficient, "std_n_s_per_m": self.residual_drag.std,
                "significant": self.residual_drag.significant, "samples": self.residual_drag.samples,
                "segments": self.residual_drag.segments, "residual_rms_n": self.residual_drag.residual_rms},
        }


SOURCES = {
    "robot": "the robot's measured motion (actual_TCP_speed/pose) in coasts",
    "controller": "the controller's logged state (model_velocity, wrench_filtered): its own recursion, "
                  "recovered exactly, so its σ says nothing about the robot",
    "robot+controller": "the robot's coast rate k combined with λ_t from the controller's logged state",
    "configured": "kept as configured: the data do not determine it",
}
"""What each damping value can come from (``DampingResult.sources`` values)."""


def fit_decay(times: list[NDArray[np.float64]], profiles: list[NDArray[np.float64]],
              block_s: float = 0.1) -> DecayFit:
    """Joint fit of one rate ``k ≥ 0`` and one amplitude per segment (and component) to decay profiles.

    ``profiles[i]`` is ``(n,)`` (a speed, amplitude ≥ 0) or ``(n, d)`` (vector components, each its own amplitude
    of either sign: no noise floor from taking a norm). Least squares in CasADi + IPOPT. The 1σ of ``k`` is the
    larger of a batch-means sandwich (residual blocks of ``block_s``, so serially correlated residuals count at
    their real weight) and, with ≥ 3 segments, the scatter of per-segment rates about ``k`` (a misfit that differs
    between coasts). Time in s.
    """
    import casadi as ca

    if not times:
        raise ValueError("no coast segments")
    comps = [np.asarray(s, dtype=float).reshape(len(t), -1) for t, s in zip(times, profiles)]
    vector = any(np.ndim(s) > 1 for s in profiles)
    amps = sum(c.shape[1] for c in comps)
    x = ca.SX.sym("x", 1 + amps)
    k = x[0]
    resid, s0_guess, k_guess, lbx, blocks = [], [], [], [0.0], []
    col, row = 1, 0
    for t, c in zip(times, comps):
        tt = np.asarray(t, dtype=float) - float(t[0])
        dt = float(np.median(np.diff(tt))) if len(tt) > 1 else 1.0
        nblk = max(int(round(block_s / dt)), 1)
        for j in range(c.shape[1]):
            s = c[:, j]
            resid.append(ca.DM(s) - x[col] * ca.exp(-k * ca.DM(tt)))
            s0_guess.append(float(s[0]) if vector else float(max(s[0], 1e-9)))
            lbx.append(-np.inf if vector else 0.0)
            mag = np.abs(s)
            pos = mag > 0.2 * mag[0]
            if pos.sum() >= 3 and mag[0] > 0:
                slope = np.polyfit(tt[pos], np.log(np.maximum(mag[pos], 1e-12)), 1)[0]
                k_guess.append(max(-slope, 1e-6))
            blocks += [np.arange(row + i, row + min(i + nblk, len(s))) for i in range(0, len(s), nblk)]
            col += 1
            row += len(s)
    r = ca.vertcat(*resid)
    scale = 1.0 / max(float(np.mean([np.mean(c**2) for c in comps])), 1e-30)
    solver = ca.nlpsol("decay", "ipopt", {"x": x, "f": scale * ca.sumsqr(r)},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-12})
    x0 = [float(np.median(k_guess)) if k_guess else 0.5] + s0_guess
    sol = resurface(solver, x0=x0, lbx=lbx, ubx=[np.inf] * (1 + amps))
    xs = np.asarray(sol["x"], dtype=float).reshape(-1)
    jm, rv = ca.Function("j", [x], [ca.jacobian(r, x), r])(xs)
    jm, rv = np.asarray(jm, dtype=float), np.asarray(rv, dtype=float).reshape(-1)
    n, p = len(rv), len(xs)
    try:
        bread = np.linalg.inv(jm.T @ jm)
    except np.linalg.LinAlgError:
        bread = np.full((p, p), np.nan)
    scores = np.array([jm[b].T @ rv[b] for b in blocks])
    meat = scores.T @ scores * n / max(n - p, 1)
    k_std = float(np.sqrt(max((bread @ meat @ bread)[0, 0], 0.0)))
    if len(times) >= 3:
        per_seg = [fit_decay([t], [s], block_s).k for t, s in zip(times, profiles)]
        k_std = max(k_std, float(np.std(per_seg, ddof=1)) / math.sqrt(len(per_seg)))
    meas = np.concatenate([c.reshape(-1, order="F") for c in comps])
    fitted = meas - rv
    corr = float(np.corrcoef(meas, fitted)[0, 1]) if np.std(meas) > 0 and np.std(fitted) > 0 else float("nan")
    return DecayFit(float(xs[0]), k_std, [float(v) for v in xs[1:]], float(np.sqrt(np.mean(rv**2))), corr,
                    sum(len(t) for t in times), len(times), quantity="velocity" if vector else "speed",
                    k_std_statistical=k_std)


def fit_decay_settled(times: list[NDArray[np.float64]], profiles: list[NDArray[np.float64]], settle_s: float,
                      quantity: str, min_rows: int = 5) -> DecayFit | None:
    """:func:`fit_decay` on each coast after its first ``settle_s`` (:func:`servo_settle_s`), its σ widened by
    the rate's sensitivity to the window: ``k_std² = σ² + (k(2·settle) − k(settle))² + ((k_late − k_early)/2)²``,
    each shift counted only beyond its own noise variance (a transient not yet gone shows as a shift; a decay that
    is not one exponential as a difference between the windows' halves). None when no coast keeps ``min_rows`` rows."""

    def cut(skip: float) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
        tt, ss = [], []
        for t, s in zip(times, profiles):
            keep = t >= t[0] + skip
            if keep.sum() >= min_rows:
                tt.append(t[keep])
                ss.append(np.asarray(s)[keep])
        return tt, ss

    tt, ss = cut(settle_s)
    if not tt:
        return None
    fit = fit_decay(tt, ss)
    t2, s2 = cut(2.0 * settle_s)
    shift, shift2 = 0.0, 0.0
    if t2 and settle_s > 0:
        later = fit_decay(t2, s2)
        shift = later.k - fit.k
        # Nested windows: the difference's noise variance is σ_later² − σ²; only the excess is a transient.
        shift2 = max(shift**2 - max(later.k_std_statistical**2 - fit.k_std_statistical**2, 0.0), 0.0)
    # Early against late half of each window: a decay that is not one exponential (a slower transient, the
    # IK's coupling of rotation into the TCP speed) shows as a difference, ~2σ of the whole window's rate.
    # Halves of the part that carries the signal (down to 1e-3 of the window's start: ~7 e-folds).
    halves = []
    for t, s in zip(tt, ss):
        mag = np.linalg.norm(np.asarray(s, dtype=float).reshape(len(t), -1), axis=1)
        floor = max(1e-3 * mag[0], 5.0 * fit.rms * math.sqrt(np.asarray(s).reshape(len(t), -1).shape[1]))
        n = int(np.flatnonzero(mag >= floor)[-1]) + 1 if mag[0] > floor else 0
        if n >= 2 * min_rows:
            h = n // 2
            halves.append((t[:h], np.asarray(s)[:h], t[h:n], np.asarray(s)[h:n]))
    split = 0.0
    if halves:
        early = fit_decay([h[0] for h in halves], [h[1] for h in halves])
        late = fit_decay([h[2] for h in halves], [h[3] for h in halves])
        split = late.k - early.k
        # Only the part of the difference beyond what the halves' own noise explains counts as misfit.
        misfit2 = max((split / 2.0) ** 2 - (early.k_std_statistical**2 + late.k_std_statistical**2) / 4.0, 0.0)
    else:
        misfit2 = 0.0
    fit.settle_s, fit.quantity, fit.k_settle_shift, fit.k_split_shift = settle_s, quantity, float(shift), float(split)
    fit.k_std = math.sqrt(fit.k_std_statistical**2 + shift2 + misfit2)
    return fit


def angular_momentum(rotations: NDArray[np.float64], inertia_body: NDArray[np.float64],
                     omega: NDArray[np.float64]) -> NDArray[np.float64]:
    """``L = R I_B Rᵀ ω`` (kg·m²/s, world axes) per row: the quantity a torque-free body with decay λ_r loses at
    exactly ``k_r`` (Eq. 14's gyroscopic term turns ``ω`` but conserves ``|L|``; ``|ω|`` alone is not exponential
    for an asymmetric body). ``rotations (n, 3, 3)``, ``inertia_body (3, 3)`` about the CoM in ``{T}`` axes."""
    return np.einsum("nij,jk,nlk,nl->ni", rotations, inertia_body, rotations, omega)


@dataclass
class PushFit:
    """b_t, λ_t from the one-step model recursion over pushes and coasts (model velocity and filtered force)."""

    damping: float
    decay: float
    damping_std: float
    decay_std: float
    rms: float
    samples: int
    rate_hz: float  # the log's rate, at which ``decay`` holds per step


def fit_push_recursion(v_prev: NDArray[np.float64], v_next: NDArray[np.float64], force: NDArray[np.float64],
                       dt: float, mass: float) -> PushFit:
    """Least squares of ``v_{k+1} = λ_t (v_k (1 − b_t dt/m) + F_k dt/m)`` (3 axes stacked) in b_t ≥ 0, 0 < λ_t ≤ 1.

    ``λ_t`` is the gain of the force, ``b_t`` then follows from the velocity coefficient: this needs force
    variation (pushes); in a coast the two are not separable.
    """
    import casadi as ca

    x = ca.SX.sym("x", 2)
    b, lam = x[0], x[1]
    vp, vn, f = (ca.DM(np.asarray(a, dtype=float).reshape(-1)) for a in (v_prev, v_next, force))
    r = vn - lam * (vp * (1 - b * dt / mass) + f * dt / mass)
    scale = 1.0 / max(float(np.mean(np.asarray(v_next) ** 2)), 1e-30)
    solver = ca.nlpsol("push", "ipopt", {"x": x, "f": scale * ca.sumsqr(r)},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-14})
    sol = resurface(solver, x0=[1.0, 0.999], lbx=[0.0, 1e-6], ubx=[np.inf, 1.0])
    xs = np.asarray(sol["x"], dtype=float).reshape(-1)
    jm, rv = ca.Function("j", [x], [ca.jacobian(r, x), r])(xs)
    jm, rv = np.asarray(jm, dtype=float), np.asarray(rv, dtype=float).reshape(-1)
    sigma2 = float(rv @ rv) / max(len(rv) - 2, 1)
    cov = np.linalg.pinv(jm.T @ jm) * sigma2
    return PushFit(float(xs[0]), float(xs[1]), float(np.sqrt(max(cov[0, 0], 0))), float(np.sqrt(max(cov[1, 1], 0))),
                   float(np.sqrt(np.mean(rv**2))), len(rv), 1.0 / dt)


@dataclass
class DragFit:
    """A velocity-proportional residual force ``F_res = −k·v`` in the readings of coasts (the paper's residual
    "friction drag": a force the sensor reads while nobody touches the mock-up)."""

    coefficient: float  # k, N·s/m (as fitted: a value within noise of 0 can come out slightly negative)
    std: float  # 1σ, N·s/m
    samples: int  # rows (each with three axes)
    segments: int
    residual_rms: float  # N, per axis, after the fit

    @property
    def significant(self) -> bool:
        """``k`` is more than 3σ from zero."""
        return self.coefficient > 3.0 * self.std


def fit_residual_drag(velocities: list[NDArray[np.float64]], readings: list[NDArray[np.float64]],
                      accelerations: list[NDArray[np.float64]], mass: float) -> DragFit:
    """Least squares of ``F_u + m·a = −k·v + c`` over coast rows (world axes, three axes stacked).

    In a coast nobody touches the mock-up, so the bias-corrected reading is the residual force plus the mock-up's
    own inertial reaction (conventions: ``F = F_ext + m(g − a)``, gravity compensated by the UR):
    ``F_u = −k·v − m·a``. Adding ``m·a`` back (``a`` the robot's measured translational acceleration, ``m`` the
    mock-up's mass) leaves ``−k·v``; ``c`` (one per segment and axis) takes the bias drift. Without the reaction
    term the drag would read short by ``m·k_decay`` (the decelerating mock-up pushes forward on the sensor;
    ≈ 3.2 N·s/m for Table 1's coasts).

    Args:
        velocities, readings, accelerations: per coast segment, ``(n, 3)`` robot velocity (m/s), bias-corrected
            reading (N) and robot acceleration (m/s²).
        mass: the mock-up's mass (kg).
    """
    if not velocities:
        raise ValueError("no coast segments")
    nseg = len(velocities)
    ys, cols = [], []
    for i, (v, f, a) in enumerate(zip(velocities, readings, accelerations)):
        v, f, a = (np.asarray(x, dtype=float).reshape(-1, 3) for x in (v, f, a))
        n = len(v)
        ys.append((f + mass * a).reshape(-1))
        x = np.zeros((3 * n, 1 + 3 * nseg))
        x[:, 0] = -v.reshape(-1)
        for axis in range(3):
            x[axis::3, 1 + 3 * i + axis] = 1.0
        cols.append(x)
    y, xm = np.concatenate(ys), np.vstack(cols)
    theta, *_ = np.linalg.lstsq(xm, y, rcond=None)
    resid = y - xm @ theta
    dof = max(len(y) - xm.shape[1], 1)
    sigma2 = float(resid @ resid) / dof
    cov = np.linalg.pinv(xm.T @ xm) * sigma2
    return DragFit(float(theta[0]), float(np.sqrt(max(cov[0, 0], 0.0))), len(y) // 3, nseg,
                   float(np.sqrt(sigma2)))


def per_step_decay(k: float, b_t: float, mass: float, rate_hz: float) -> float:
    """λ_t with ``λ_t (1 − b_t/(m f_c)) = exp(−k/f_c)`` (exact per-step form of ``k``)."""
    return math.exp(-k / rate_hz) / (1.0 - b_t / (mass * rate_hz))


def combine(trans: DecayFit | None, rot: DecayFit | None, push: PushFit | None, mass: float,
            configured_damping: float, configured_decay: float, configured_rot_decay: float,
            rate_hz: float) -> DampingResult:
    """Per-step parameters at ``rate_hz`` from the fits, keeping what the data cannot determine as configured.

    Pure coast: ``b_t`` is kept and λ_t solved from k; when that would need ``λ_t > 1`` (the coast decays slower
    than b_t alone allows), λ_t = 1 and ``b_t = m f_c (1 − exp(−k/f_c))`` instead. With pushes both come from
    :func:`fit_push_recursion`.
    """
    notes: list[str] = []
    b_t, lam_t, lam_r = configured_damping, configured_decay, configured_rot_decay
    b_std = lam_std = lam_r_std = None
    kept: str | None = None
    identifiable = "none"
    src = {"translational_damping": "configured", "translational_decay": "configured",
           "rotational_decay": "configured"}
    if push is not None:
        identifiable = "b_t and λ_t"
        b_t, b_std = push.damping, push.damping_std
        # λ_t per step at the log rate → the config rate (conventions: λ_f = λ^(f_log/f)).
        ratio = push.rate_hz / rate_hz
        lam_t = push.decay**ratio
        lam_std = ratio * push.decay ** (ratio - 1.0) * push.decay_std
        src.update(translational_damping="controller", translational_decay="controller")
        if trans is not None:
            # The split comes from the pushes (the force's gain fixes λ_t), the rate from the robot's coasts:
            # b_t = m f (1 − e^(−k/f)/λ_t), so the written pair reproduces the decay the robot showed.
            e = math.exp(-trans.k / rate_hz)
            b_coast = mass * rate_hz * (1.0 - e / lam_t)
            if b_coast >= 0.0:
                b_t = b_coast
                src["translational_damping"] = "robot+controller"
                b_std = math.hypot(mass * e / lam_t * trans.k_std, mass * rate_hz * e / lam_t**2 * (lam_std or 0.0))
                notes.append("λ_t from the pushes (filtered force → model velocity), b_t from the robot's coast rate "
                             f"k = {trans.k:.5f} ± {trans.k_std:.5f} 1/s")
            else:
                notes.append("the robot's coasts decay slower than λ_t alone allows: b_t from the pushes")
        else:
            notes.append("b_t and λ_t fitted jointly from pushes (filtered force and model velocity); no coast")
    elif trans is not None:
        identifiable = "k only"
        lam_t = per_step_decay(trans.k, b_t, mass, rate_hz)
        kept = "translational_damping"
        src["translational_decay"] = "robot"
        if lam_t > 1.0:
            lam_t = 1.0
            b_t = mass * rate_hz * (1.0 - math.exp(-trans.k / rate_hz))
            b_std = mass * math.exp(-trans.k / rate_hz) * trans.k_std
            kept = None
            src.update(translational_damping="robot", translational_decay="configured")
            notes.append("the coasts decay slower than the configured b_t allows with λ_t ≤ 1: λ_t = 1, b_t fitted")
        else:
            lam_std = lam_t * trans.k_std / rate_hz
        notes.append(f"pure coasts determine only k = b_t/m − f_c·ln λ_t = {trans.k:.5f} ± {trans.k_std:.5f} 1/s; "
                     + ("b_t kept as configured" if kept else "λ_t at its bound"))
    if rot is not None:
        lam_r = math.exp(-rot.k / rate_hz)
        lam_r_std = lam_r * rot.k_std / rate_hz
        src["rotational_decay"] = "robot"
    if push is not None:
        notes.append(f"λ_t = {lam_t:.6f} is {SOURCES['controller']}")
    return DampingResult(rate_hz, mass, trans, rot, b_t, lam_t, lam_r, b_std, lam_std, lam_r_std, identifiable,
                         kept, notes, sources=src)


def coast_profiles(t: NDArray[np.float64], vel: NDArray[np.float64], segments: list[CoastSegment],
                   skip_s: float = 0.0, min_speed: float = 0.0, values: NDArray[np.float64] | None = None
                   ) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """Time and profile of each coast segment whose speed ``‖vel‖`` exceeds ``min_speed`` somewhere (optionally
    skipping its first ``skip_s`` s). The profile is ``‖vel‖``, or the rows of ``values`` (e.g. the velocity
    components or the angular momentum) when given."""
    times, profiles = [], []
    for seg in segments:
        tt = t[seg.start:seg.stop]
        ss = np.linalg.norm(vel[seg.start:seg.stop], axis=1)
        keep = tt >= tt[0] + skip_s
        if keep.sum() >= 5 and float(np.max(ss[keep])) > min_speed:
            times.append(tt[keep])
            profiles.append(ss[keep] if values is None else np.asarray(values[seg.start:seg.stop])[keep])
    return times, profiles
