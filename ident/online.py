"""Recursive identification of the payload while the emulation runs: 10 inertial + 6 bias parameters and
the residual drag.

Model: the sensor-frame wrench regressor of ``ident fit`` (:func:`ident.regressor.tcp_regressor_rows`) and a drag
column, ``w_T = Y_T(R, a_o, ω, α)·[π, b_T] − k·Rᵀ[v, 0] + e``, θ = [π (pinocchio order about the flange origin),
b_T (6, {T}), k (N·s/m)], per-channel weights ``q_j = 1/σ_j²`` (N, N·m). The drag is a parameter because in a coast
whose speed decays, ``a ∝ −v``, a force ``−k·v`` reads exactly as more mass; its prior is what the coasts' own fit
(``ident fit --coast``) gave, which a wrong configured body does not touch.

Instrumental variables with exponential forgetting. The regressor holds differentiated motion, whose noise
correlates with the regressor itself, so least squares is biased (attenuation). An instrument ``Z`` — the same
regressor evaluated on a motion correlated with the true one but not with its measurement noise (in ``control run``
the measured motion one whole slope window earlier, :mod:`control.online.estimation`) — gives the consistent estimate::

    A_k = λⁿ A_{k−1} + Σ_j q_j Z_jᵀ Y_j,   b_k = λⁿ b_{k−1} + Σ_j q_j Z_jᵀ w_j,   θ̂ = A⁻¹ b
    Cov θ̂ ≈ s² · A⁻¹ M A⁻ᵀ,   M = Σ λ^… Σ_j q_j Z_jᵀ Z_j,   s² = max(1, χ²/(6N))     (white equation error)

(``s²``: the recent residual variance over the sensor's, so that noise in the differentiated motion, which the
residual carries, widens the σ.)

over blocks of ``n`` samples, ``λ = exp(−1/(memory_s·f))`` per sample: the recursive IV of Kubus et al. (2008) in
information form, which is exact (no rank-1 drift) and lets a parameter be held. With ``Z = Y`` it is weighted
least squares with forgetting, and with ``λ = 1`` the batch WLS of ``ident fit`` on the same samples. A weak prior
(``prior_std``) keeps ``A`` invertible; it is far wider than any determined parameter's σ.

Held parameters. After every block the free set is chosen with the verdicts of ``ident fit``
(:func:`ident.verdicts.parameter_verdicts`, on the propagated 1σ of m, c, I_c): a quantity that is "not
determined" keeps its previous value, in the user's terms (a held CoM component keeps ``c_i``, a held inertia keeps
``I_c`` about the CoM), and its σ is reported as NaN; when the mass is not determined nothing is updated.

Change detection. Each block's mean residual per channel against the current θ̂, in units of its white-noise 1σ
``σ_j/√n``: a block above ``change_threshold`` is set aside (a push, someone touching the mock-up: the external
wrench is not in the model), not learnt; so is a block the caller marks as ``contact``. If such blocks persist for
``change_persist_s`` the payload has changed: the inertial information is dropped, the bias and the drag keep their
marginal information (the sensor and the air did not change) as their prior, and the set-aside blocks (but the
first, which straddles the change) are learnt afresh. A transient that ends sooner is discarded. The estimate just
before the first change is kept as :attr:`OnlineEstimate.first_body`: the body the caller's bias was calibrated with.

A wrong prior. The mass from the recent data alone (:meth:`OnlineInertialEstimator.data_mass`: no prior from the
configured body, the drag's kept) is compared with the estimate every block; more than ``prior_conflict`` combined
1σ apart for ``prior_conflict_s`` while the data determine it at least weakly and fit the model (their residual
variance over the sensor's at most ``prior_conflict_max_misfit``), the prior on π and b_T is dropped (once) and the
data decide.

Pure math: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.payload import InertialParams
from trajectories.frames import skew, wrench_world_to_tcp
from ident.inertial import propagate_uncertainty
from ident.regressor import N_INERTIAL, N_PARAMS, tcp_regressor_rows
from ident.verdicts import NOT_DETERMINED, parameter_verdicts, verdict

N_ONLINE = N_PARAMS + 1
"""θ's length: π (10), the sensor bias b_T (6), the residual drag k (N·s/m)."""
DRAG = N_PARAMS
"""θ's index of the residual drag."""
DRAG_UNKNOWN_STD = 20.0
"""Prior 1σ of the residual drag when none is configured (N·s/m): what paper-size coasts could hide (the
scenarios' 8 N·s/m is 0.4 N at 5 cm/s)."""
DRAG_CONFIGURED_REL = 0.1
"""Prior 1σ of a configured residual drag, relative (``ident fit --coast`` gave 8.03 ± 0.39 N·s/m: 5 %)."""
WEAK_PRIOR_STD = np.array([1e3] + [1e2] * 3 + [1e1] * 6 + [1e3] * 3 + [1e2] * 3)
"""Default 1σ of the prior on θ: 1000 kg, 100 kg·m, 10 kg·m², 1000 N, 100 N·m — information that decides nothing
(it only keeps ``A`` invertible), so every verdict comes from the data."""

NEWTON_PASSES = 3
"""Newton passes of the solve with held parameters (:meth:`OnlineInertialEstimator._solve_with`): ``g`` is a
ratio of quadratics in θ_f, nearly linear over a block's change."""
_HELD_BY_VERDICT = (("m", 0), ("cx", 1), ("cy", 2), ("cz", 3), ("Ixx", 4), ("Ixy", 5), ("Iyy", 6), ("Ixz", 7),
                    ("Iyz", 8), ("Izz", 9))
"""Verdict name → the π entry it holds (π's order: Iyy before Ixz)."""


def _six(matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    """The six entries of a symmetric 3×3 in π's order ``[xx, xy, yy, xz, yz, zz]``."""
    return matrix[(0, 0, 1, 0, 1, 2), (0, 1, 1, 2, 2, 2)]


@dataclass(frozen=True)
class OnlineSettings:
    """How the estimator weighs and forgets. Rates in Hz, times in s, noise 1σ per {T} channel (N, N·m)."""

    rate_hz: float
    noise_std: NDArray[np.float64]
    memory_s: float = 30.0  # time constant of the forgetting (s); inf: no forgetting
    block: int = 25  # samples per update
    change_threshold: float = 8.0  # block-mean residual, in its white-noise σ, that sets a block aside
    change_persist_s: float = 0.5  # set-aside blocks lasting this long mean the payload changed (s)
    change_floor: tuple[float, float] = (2.5, 0.5)  # N, N·m: a smaller block-mean residual is misfit, not a change
    prior_conflict: float = 4.0  # data-alone mass this many combined 1σ from the estimate: the prior is wrong
    prior_conflict_s: float = 1.0  # … in every block for this long (s) before the prior is dropped
    prior_conflict_max_misfit: float = 1.5  # … and only while the data fit the model: s² (χ²/dof) at most this

    def forgetting(self) -> float:
        """λ per sample."""
        return 1.0 if math.isinf(self.memory_s) else math.exp(-1.0 / (self.memory_s * self.rate_hz))


@dataclass
class OnlineEstimate:
    """The estimator's current answer. ``cov`` NaN rows/columns for held parameters."""

    theta: NDArray[np.float64]  # N_ONLINE: π, b_T, k
    cov: NDArray[np.float64]  # N_ONLINE × N_ONLINE
    params: InertialParams
    verdicts: dict[str, str]
    updated: NDArray[np.bool_]  # 10: which inertial parameters the last solve changed
    consistent: bool  # physically consistent (pseudo-inertia positive definite)
    samples: int  # samples learnt since the start or the last change
    changes: int  # payload changes detected so far
    std: dict[str, float] = field(default_factory=dict)  # 1σ of m (kg), cx, cy, cz (m); NaN when held
    # 1σ of m (kg) from the recent data alone (OnlineInertialEstimator.data_mass_std): the absolute mass
    mass_std_data: float = math.nan
    change_onset_sample: int = -1  # index (in samples given to add) where the last detected change began
    prior_dropped_sample: int = -1  # index (in samples given to add) where the prior was found wrong and dropped
    # the estimate of the body that was on the sensor at the start (this estimate until a change is detected, then the
    # last one before the first change): the body the caller's bias at rest was calibrated with
    first_body: InertialParams | None = None


def _with_drag(y: NDArray[np.float64], rot: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """The regressor ``(6, 16, n)`` with the drag's column: the reading carries ``−k·v`` on the force (world), so
    ``−Rᵀv`` in the {T} force rows and nothing on the torque → ``(6, 17, n)``."""
    col = np.zeros((6, 1, y.shape[2]))
    col[:3, 0, :] = -np.einsum("nij,ni->jn", rot, v)
    return np.concatenate([y, col], axis=1)


def _held_values(theta: NDArray[np.float64], held: NDArray[np.bool_], old: InertialParams) -> NDArray[np.float64]:
    """π with the held entries at their old values in the user's terms, at the current mass and CoM of ``theta``: a
    held mass keeps ``m``, a held CoM component keeps ``c_i``, a held inertia entry keeps that entry of ``I_c``
    (about the CoM: its value about the flange moves with the new mass and CoM by the parallel-axis term)."""
    out = theta.copy()
    m = old.mass if held[0] else float(theta[0])
    out[0] = m
    com = np.where(held[1:4], old.com, theta[1:4] / m if m != 0.0 else old.com)
    out[1:4] = m * com
    s = skew(com)
    parallel = _six(m * (s.T @ s))
    out[4:N_INERTIAL] = np.where(held[4:], _six(old.inertia) + parallel, theta[4:N_INERTIAL])
    return out


class OnlineInertialEstimator:
    """Recursive IV estimator of θ (module docstring). Feed samples with :meth:`add`; read :attr:`estimate`."""

    def __init__(self, settings: OnlineSettings, prior: InertialParams, prior_bias: ArrayLike = np.zeros(6),
                 prior_std: ArrayLike = WEAK_PRIOR_STD, drag: float = 0.0,
                 drag_std: float | None = None) -> None:
        self.settings = settings
        self._q = 1.0 / np.asarray(settings.noise_std, dtype=float) ** 2
        self._lam = settings.forgetting()
        drag = float(drag)
        if drag_std is None:
            drag_std = DRAG_CONFIGURED_REL * drag if drag > 0.0 else DRAG_UNKNOWN_STD
        theta0 = np.concatenate([prior.to_vector(), np.asarray(prior_bias, dtype=float).reshape(6), [drag]])
        # Information form: the prior (p) and the forgotten data (d) apart, so that forgetting never erodes the prior.
        self._pa = np.diag(1.0 / np.concatenate([np.asarray(prior_std, dtype=float), [drag_std]]) ** 2)
        self._pb = self._pa @ theta0
        # The drag's prior comes from the coasts' own fit, not from the configured body: the data alone keep it.
        self._weak = np.diag(1.0 / np.concatenate([WEAK_PRIOR_STD, [drag_std]]) ** 2)
        self._drag_prior = drag
        self._data_mass = (math.nan, math.nan)  # data_mass() at the last solve
        self._clear_data()
        self._pending: list[tuple[NDArray[np.float64], ...]] = []
        self._pending_start = 0  # sample index of the first set-aside block
        self._samples_in = 0  # samples taken by add so far
        self._buffer: list[tuple[NDArray[np.float64], ...]] = []
        self._contact = False
        self._after_change = False
        self._persist_blocks = max(1, int(math.ceil(settings.change_persist_s * settings.rate_hz / settings.block)))
        self._conflict_blocks = max(1, int(math.ceil(settings.prior_conflict_s * settings.rate_hz / settings.block)))
        self._conflicts = 0  # consecutive blocks in which the data alone contradict the prior's mass
        self._first_body: InertialParams | None = None  # frozen at the first change (OnlineEstimate.first_body)
        self.estimate = OnlineEstimate(theta0, np.full((N_ONLINE, N_ONLINE), np.nan), prior,
                                       {"m": NOT_DETERMINED}, np.zeros(N_INERTIAL, dtype=bool),
                                       prior.is_physically_consistent(), 0, 0)
        self.rejected_blocks = 0
        # The unconstrained solve (nothing held) and its covariance: what the change test compares the data with.
        self._theta_free, self._cov_free = theta0, np.diag(1.0 / np.diag(self._pa))

    # ------------------------------------------------------------------------------------------------ input
    def add(self, rotation: ArrayLike, accel_origin: ArrayLike, omega: ArrayLike, alpha: ArrayLike,
            wrench: ArrayLike, instrument: tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike] | None = None,
            contact: bool = False, velocity: ArrayLike | None = None,
            instrument_velocity: ArrayLike | None = None) -> bool:
        """Take samples: ``R`` (n,3,3), ``a_o``, ``ω``, ``α`` (world, m/s², rad/s, rad/s²), the raw wrench (world
        axes, about the TCP, no payload removed: N, N·m), and optionally the instrument motion ``(R, a_o, ω, α)``.
        ``contact``: something outside the model may act on the mock-up in these samples (the controller's
        conditioner saw a push): their block is set aside like an outlier (module docstring).
        ``velocity``: the flange's linear velocity (world, m/s), for the residual drag ``−k·v`` on the reading, and
        ``instrument_velocity`` its instrument (default itself); without it the drag stays at its prior.
        Returns True when a block was processed (the estimate may have changed)."""
        r = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
        parts = (r, np.asarray(accel_origin, dtype=float).reshape(-1, 3), np.asarray(omega, dtype=float).reshape(-1, 3),
                 np.asarray(alpha, dtype=float).reshape(-1, 3), np.asarray(wrench, dtype=float).reshape(-1, 6))
        inst = parts[:4] if instrument is None else tuple(np.asarray(x, dtype=float) for x in instrument)
        v = np.zeros((len(r), 3)) if velocity is None else np.asarray(velocity, dtype=float).reshape(-1, 3)
        v_z = v if instrument_velocity is None else np.asarray(instrument_velocity, dtype=float).reshape(-1, 3)
        self._buffer.append(parts + tuple(inst) + (v, v_z))
        self._contact = self._contact or contact
        held = sum(len(b[0]) for b in self._buffer)
        if held < self.settings.block:
            return False
        cols = [np.concatenate([b[i] for b in self._buffer]) for i in range(11)]
        self._buffer = []
        contact, self._contact = self._contact, False
        start, self._samples_in = self._samples_in, self._samples_in + len(cols[0])
        self._block(*cols, contact=contact, start=start)
        return True

    def _block(self, r, a, w, al, wrench, zr, za, zw, zal, v, vz,  # type: ignore[no-untyped-def]
               contact: bool = False, start: int = 0) -> None:
        zr = zr.reshape(-1, 3, 3)
        y = _with_drag(tcp_regressor_rows(r, a, w, al), r, v)  # (6, 17, n)
        z = _with_drag(tcp_regressor_rows(zr, za.reshape(-1, 3), zw.reshape(-1, 3), zal.reshape(-1, 3)), zr, vz)
        wt = wrench_world_to_tcp(r, wrench)
        n = wt.shape[0]
        resid = wt - np.einsum("jpn,p->nj", y, self._theta_free)
        # The block-mean residual against its 1σ: the noise's (the sensor's, or the spread within the block when
        # larger: noise in the differentiated motion), plus what the estimate's own uncertainty predicts (so a
        # parameter the data never determined cannot raise a false alarm when excitation arrives).
        y_mean = y.mean(axis=2)
        # The spread from successive differences (robust: a step inside the block, a push starting, adds one
        # difference, not a variance).
        mad = np.median(np.abs(np.diff(resid, axis=0)), axis=0) * (1.4826 / math.sqrt(2.0))
        spread = np.maximum(1.0 / self._q, mad**2) / n
        var = spread + np.einsum("jp,pq,jq->j", y_mean, self._cov_free, y_mean)
        zscore = np.abs(resid.mean(axis=0)) / np.sqrt(var)
        sums = self._sums(y, z, wt)
        # Outliers: significant AND large (the controller's deadbands: a smaller misfit, a residual drag of ~1 N, moves
        # nothing and is learnt). After a change, contact persisting is the new body's weight: learnt, until the
        # controller takes the new body and the contact ends.
        floor = np.repeat(np.asarray(self.settings.change_floor, dtype=float), 3)
        outlier = bool(np.any((zscore > self.settings.change_threshold) & (np.abs(resid.mean(axis=0)) > floor)))
        if contact and self._after_change:
            contact = False
        elif not contact:
            self._after_change = False
        if contact or outlier:
            if not self._pending:
                self._pending_start = start
            self._pending.append(sums)
            self.rejected_blocks += 1
            if len(self._pending) >= self._persist_blocks:
                if self.estimate.changes == 0:
                    self._first_body = self.estimate.params
                self._reset_inertial()
                for s in self._pending[1:]:  # the first straddles the change: part of it is the old payload
                    self._learn(s)
                self._pending = []
                self._conflicts = 0
                self._after_change = True
                self.estimate.changes += 1
                self.estimate.change_onset_sample = self._pending_start
                self._solve()
            return
        self._pending = []
        self._learn(sums)
        self._solve()
        self._check_prior(start)

    def _check_prior(self, start: int) -> None:
        """The prior against the data alone (module docstring): the mass the recent data give with no prior
        (:meth:`data_mass`), when they determine it at least weakly and fit the model (``s² ≤
        prior_conflict_max_misfit``), more than ``prior_conflict`` combined 1σ from
        the estimate in every block for ``prior_conflict_s``: the configured body is wrong, and with it the bias the
        reading at rest implied for it. Both are dropped (the weak prior alone stays) and the data decide; once."""
        est = self.estimate
        if est.prior_dropped_sample >= 0 or not math.isfinite(est.std["m"]):
            self._conflicts = 0
            return
        m_data, s_data = self._data_mass
        # Only data the model explains may overrule the config: an unmodelled sensor error (the hardware preset's
        # joint-motion crosstalk, s² ≈ 2 without the sensor correction) moved the data-alone mass to 59 ± 3 kg.
        conflict = (verdict(s_data, m_data) != NOT_DETERMINED
                    and self.noise_scale() <= self.settings.prior_conflict_max_misfit
                    and abs(m_data - est.params.mass) > self.settings.prior_conflict * math.hypot(s_data, est.std["m"]))
        self._conflicts = self._conflicts + 1 if conflict else 0
        if self._conflicts < self._conflict_blocks:
            return
        self._pa = self._weak.copy()
        self._pb = self._weak_information(est.theta)
        est.prior_dropped_sample = start
        self._conflicts = 0
        self._solve()

    def _sums(self, y: NDArray[np.float64], z: NDArray[np.float64], wt: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        p = N_ONLINE
        a = np.zeros((p, p))
        m = np.zeros((p, p))
        b = np.zeros(p)
        yy = np.zeros((p, p))
        yw = np.zeros(p)
        for j in range(6):
            zq = z[j] * self._q[j]
            a += zq @ y[j].T
            m += zq @ z[j].T
            b += zq @ wt[:, j]
            yq = y[j] * self._q[j]
            yy += yq @ y[j].T
            yw += yq @ wt[:, j]
        ww = float(np.sum(wt**2 * self._q))
        return a, m, b, yy, yw, np.array([ww, wt.shape[0]])

    def _learn(self, sums: tuple[NDArray[np.float64], ...]) -> None:
        a, m, b, yy, yw, (ww, k) = sums
        decay = self._lam ** k
        self._da = decay * self._da + a
        self._dm = decay * self._dm + m
        self._db = decay * self._db + b
        self._dyy = decay * self._dyy + yy
        self._dyw = decay * self._dyw + yw
        self._dww = decay * self._dww + ww
        self._dn = decay * self._dn + k
        self.estimate.samples += int(k)

    def _clear_data(self) -> None:
        """Forget every sample: the IV sums (A, M, b) and the least-squares sums that give the residual χ²."""
        p = N_ONLINE
        self._da, self._dm, self._db = np.zeros((p, p)), np.zeros((p, p)), np.zeros(p)
        self._dyy, self._dyw, self._dww, self._dn = np.zeros((p, p)), np.zeros(p), 0.0, 0.0

    def _reset_inertial(self) -> None:
        """A new payload: drop what the data said about π (the prior on π stays: it regularises what the new data do
        not determine, and with a weak one the IV solve wandered along the undetermined inertia); the marginal
        information of the bias and the drag (the sensor and the air did not change), prior included, replaces their
        prior."""
        a, m, _ = self._system()
        cov = self._covariance(a, m) * self.noise_scale()
        bias = slice(N_INERTIAL, N_ONLINE)
        theta = self.estimate.theta
        pa = self._pa.copy()
        pa[bias, :] = 0.0
        pa[:, bias] = 0.0
        pa[bias, bias] = np.linalg.inv(cov[bias, bias])
        self._pa = 0.5 * (pa + pa.T)
        self._pb = self._pa @ theta
        self._clear_data()
        self.estimate.samples = 0

    def _system(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(A, M, b)`` of the module docstring, prior included (it counts as information in both A and M)."""
        return self._pa + self._da, self._pa + self._dm, self._pb + self._db

    # ------------------------------------------------------------------------------------------------ solve
    def noise_scale(self, theta: NDArray[np.float64] | None = None) -> float:
        """Variance factor of the 1σ: the weighted residual ``χ²(θ)/(6N − p)`` of the (forgotten) data at ``θ``
        (default the unconstrained solve) over the sensor's, at least 1. Noise in the differentiated motion, model
        misfit and coloured noise make it exceed 1."""
        t = self._theta_free if theta is None else theta
        dof = 6.0 * self._dn - N_ONLINE
        if dof <= 0:
            return 1.0
        chi2 = self._dww - 2.0 * float(self._dyw @ t) + float(t @ self._dyy @ t)
        return max(1.0, chi2 / dof)

    @staticmethod
    def _covariance(a: NDArray[np.float64], m: NDArray[np.float64]) -> NDArray[np.float64]:
        ainv = np.linalg.inv(a)
        cov = ainv @ m @ ainv.T
        return 0.5 * (cov + cov.T)

    def _solve_with(self, held: NDArray[np.bool_], old: InertialParams) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """θ̂ with the held inertial parameters fixed at their old values in user terms, ``θ_u = g(θ_f)``: the held
        π entries depend on the new mass and first moment (a held ``c_i`` is ``h_i/m``, a held ``I_c`` entry moves
        by the parallel-axis term ``S(h)ᵀS(h)/m``). Newton on the free rows ``A_ff θ_f + A_fu g(θ_f) = b_f`` from the
        unconstrained solve, with ``G = ∂g/∂θ_f`` by differences; the 1σ use ``A_ff + A_fu G``, the instrument's
        system for the free parameters once the held ones follow them. (A plain fixed-point pass, θ_u from the last
        θ_f, diverges when the held entries are strongly coupled to the free ones in the data: seen after a grasp,
        the mass running to 10¹⁷ kg in three blocks.)"""
        a, m, b = self._system()
        theta = self._theta_free.copy() if held.any() else self.estimate.theta.copy()
        fixed = np.concatenate([held[:N_INERTIAL], np.zeros(N_ONLINE - N_INERTIAL, dtype=bool)])
        f = np.flatnonzero(~fixed)
        u = np.flatnonzero(fixed)
        a_ff, a_fu = a[np.ix_(f, f)], a[np.ix_(f, u)]
        lhs = a_ff
        if not fixed.any():
            theta[f] = np.linalg.solve(a_ff, b[f])
        else:
            moments = [col for col, idx in enumerate(f) if idx < 4]  # m and h: what g depends on
            theta = _held_values(theta, held, old)
            for _ in range(NEWTON_PASSES):
                g0 = theta[u]
                jac = np.zeros((len(u), len(f)))
                for col in moments:
                    idx = f[col]
                    step = 1e-7 * max(1.0, abs(theta[idx]))
                    shifted = theta.copy()
                    shifted[idx] += step
                    jac[:, col] = (_held_values(shifted, held, old)[u] - g0) / step
                lhs = a_ff + a_fu @ jac
                theta[f] = np.linalg.solve(lhs, b[f] - a_fu @ (g0 - jac @ theta[f]))
                theta = _held_values(theta, held, old)
        cov = np.full((N_ONLINE, N_ONLINE), np.nan)
        cov[np.ix_(f, f)] = self._covariance(lhs, m[np.ix_(f, f)]) * self.noise_scale(theta)
        return theta, cov

    def _solve(self) -> None:
        """Solve with nothing held; the verdicts of that solve pick what is held; solve again with those held."""
        old = self.estimate.params
        held = np.zeros(N_INERTIAL, dtype=bool)
        theta, cov = self._solve_with(held, old)
        self._theta_free, self._cov_free = theta, cov
        verdicts: dict[str, str] = {"m": NOT_DETERMINED}
        params = InertialParams.from_vector(theta[:N_INERTIAL]) if theta[0] > 0.0 else None
        if params is None:
            held[:] = True
        else:
            unc = propagate_uncertainty(params, cov[:N_INERTIAL, :N_INERTIAL], np.ones(N_INERTIAL, dtype=bool))
            verdicts = parameter_verdicts(params, unc, False)
            for name, idx in _HELD_BY_VERDICT:
                held[idx] = verdicts[name] == NOT_DETERMINED
            if held[0]:
                held[:] = True
        if held.all():
            theta = np.concatenate([old.to_vector(), theta[N_INERTIAL:]])
        elif held.any():
            theta, cov = self._solve_with(held, old)
        self._publish(theta, cov, held, verdicts)

    def _publish(self, theta: NDArray[np.float64], cov: NDArray[np.float64], held: NDArray[np.bool_],
                 verdicts: dict[str, str]) -> None:
        est = self.estimate
        params = InertialParams.from_vector(theta[:N_INERTIAL])
        for i in np.flatnonzero(held):
            cov[i, :] = np.nan
            cov[:, i] = np.nan
        std = {"m": math.nan, "cx": math.nan, "cy": math.nan, "cz": math.nan}
        if not held[0]:
            c10 = np.where(np.isnan(cov[:N_INERTIAL, :N_INERTIAL]), 0.0, cov[:N_INERTIAL, :N_INERTIAL])
            unc = propagate_uncertainty(params, c10, ~held)
            std["m"] = float(unc.mass_std)
            for i, name in enumerate(("cx", "cy", "cz")):
                std[name] = math.nan if held[1 + i] else float(unc.com_std[i])
        self._data_mass = self.data_mass()
        self.estimate = OnlineEstimate(theta, cov, params, verdicts, ~held, params.is_physically_consistent(),
                                       est.samples, est.changes, std, change_onset_sample=est.change_onset_sample,
                                       mass_std_data=self._data_mass[1],
                                       prior_dropped_sample=est.prior_dropped_sample,
                                       first_body=self._first_body if self._first_body is not None else params)

    def _weak_information(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """``b`` of the prior with nothing from the configured body: the weak prior centred on ``theta`` (it decides
        nothing), the drag's own prior at its configured value."""
        b = self._weak @ theta
        b[DRAG] = self._weak[DRAG, DRAG] * self._drag_prior
        return b

    def data_mass(self) -> tuple[float, float]:
        """m (kg) and its 1σ from the (forgotten) data alone (:meth:`data_mass_std`): no prior from the configured
        body, the drag's own prior kept."""
        a = self._weak + self._da
        theta = np.linalg.solve(a, self._db + self._weak_information(self.estimate.theta))
        cov = self._covariance(a, self._weak + self._dm) * self.noise_scale()
        return float(theta[0]), (float(math.sqrt(cov[0, 0])) if cov[0, 0] >= 0.0 else math.nan)

    def data_mass_std(self) -> float:
        """1σ of m (kg) from the (forgotten) data alone: their IV sums with only :data:`WEAK_PRIOR_STD` in place of
        the caller's prior and of the bias information kept across a change. At one orientation with no
        acceleration (coasts; pushes are set aside) ``m·g`` and the sensor bias along gravity read the same, so
        this stays large however small :attr:`estimate`'s σ_m, which then rests on the prior (in ``control run``
        the configured body and the bias the reading at rest implies for it): the mass is known relative to the
        configured body only."""
        return self.data_mass()[1]
