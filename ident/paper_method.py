"""The paper's identification procedure (Section 2.2), kept so users can compare it with the full fits.

Per sweep (one log = one sweep, classified from its motion):

* mass: weighted least squares of ``F_i = −m·a_i + c`` along each translation sweep's axis ``i`` (Eq. 2; the
  intercept absorbs gravity and bias), weights ``|a_i|``; one ``m`` over all translation sweeps, R² per axis;
* CoM: the skew-symmetric regression ``τ = r × F + b = −S(F)·r + b`` (Eq. 3) on the translation sweeps, with ``r``
  in world axes at the sweep orientation, mapped to ``{T}`` by ``c = R₀ᵀ r`` (F low-pass filtered, τ raw);
* inertia: single-channel ``τ_CoM,i = −I_ii·α_i + b`` (Eq. 5, sign of the sensor's reaction) on the rotation sweep
  about world axis ``i``, ``τ_CoM = τ − (R c) × F`` (Eq. 13) and α by the five-point central difference of the
  measured angular velocity; products of inertia are not estimated (set to zero, as in the paper); the world-axis
  moments are mapped to ``{T}`` through the home orientation ``R₀``.

Like the paper, this assumes a zeroed sensor: a bias fixed in the sensor frame rotates with the tool during the
rotation sweeps, in phase with α, and biases the single-channel moments (the ``wls``/``consistent`` fits estimate it).
Standard errors: sandwich covariances with batch means over 0.5 s blocks (:func:`block_sandwich`): the weights are
not inverse variances and the residuals are serially correlated.
Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from control.payload import InertialParams
from trajectories.numerics.derivatives import five_point_derivative
from trajectories.frames import small_rotation_log
from trajectories.frames import GRAVITY

MIN_TRANSLATION_M = 0.005
BLOCK_S = 0.5  # s: batch length for the sandwich covariance, several times the filter's correlation time
MIN_ROTATION_RAD = np.radians(2.0)


@dataclass
class PaperSweep:
    """What the paper's method reads from one sweep (world axes)."""

    name: str
    time: NDArray[np.float64]
    rotation: NDArray[np.float64]  # (N, 3, 3)
    position: NDArray[np.float64]
    accel: NDArray[np.float64]  # m/s², the chosen motion source (commanded or actual)
    omega: NDArray[np.float64]  # rad/s, measured
    wrench: NDArray[np.float64]  # raw, (N, 6)
    valid: NDArray[np.bool_]
    wrench_filtered: NDArray[np.float64] | None = None  # zero-phase filtered: the CoM regression's regressor


@dataclass
class PaperResult:
    mass: float
    mass_std: float
    r2: dict[str, float]
    com: NDArray[np.float64]
    com_std: NDArray[np.float64]
    inertia_diag: NDArray[np.float64] | None  # {T} axes, about the CoM (None: no rotation sweeps)
    inertia_diag_std: NDArray[np.float64] | None
    bias: NDArray[np.float64]  # {T}
    classification: dict[str, str]
    notes: list[str] = field(default_factory=list)

    def params(self, fallback_inertia: NDArray[np.float64]) -> InertialParams:
        inertia = np.diag(self.inertia_diag) if self.inertia_diag is not None else fallback_inertia
        return InertialParams(self.mass, self.com, inertia)


def classify(sweep: PaperSweep) -> tuple[str, int]:
    """('translation' | 'rotation' | 'none', axis) from the ranges of motion."""
    v = sweep.valid
    rel = small_rotation_log(sweep.rotation[v] @ sweep.rotation[v][0].T)
    rot_range = float(np.max(np.linalg.norm(rel, axis=1))) if rel.size else 0.0
    pos_range = np.ptp(sweep.position[v], axis=0) if v.any() else np.zeros(3)
    if rot_range >= MIN_ROTATION_RAD:
        return "rotation", int(np.argmax(np.sqrt(np.mean(sweep.omega[v] ** 2, axis=0))))
    if float(np.max(pos_range)) >= MIN_TRANSLATION_M and rot_range < MIN_ROTATION_RAD:
        return "translation", int(np.argmax(pos_range))
    return "none", -1


_Tagged = list[tuple[PaperSweep, int]]
"""Sweeps with the world axis each one excites."""


def _fit_mass(trans: _Tagged) -> tuple[float, float, dict[str, float], int]:
    """One mass and one intercept per translation sweep from ``F = −m·a + c_j``, weights ``|a|``: mass (kg), its
    batch-means 1σ, the weighted R² per sweep and the block length (samples) of the batch means."""
    rows_x, rows_y, rows_w, r2 = [], [], [], {}
    for j, (s, ax) in enumerate(trans):
        a = s.accel[s.valid, ax]
        f = s.wrench[s.valid, ax]
        x = np.zeros((len(a), 1 + len(trans)))
        x[:, 0] = -a
        x[:, 1 + j] = 1.0
        rows_x.append(x)
        rows_y.append(f)
        rows_w.append(np.abs(a))
    x, y, w = np.vstack(rows_x), np.concatenate(rows_y), np.concatenate(rows_w)
    xtw = x.T * w
    cov_u = np.linalg.inv(xtw @ x)
    beta = cov_u @ (xtw @ y)
    resid = y - x @ beta
    rate = 1.0 / float(np.median(np.diff(trans[0][0].time)))
    block = max(1, int(BLOCK_S * rate))
    cov_m = block_sandwich(x * w[:, None], resid, cov_u, block)
    start = 0
    for j, (s, ax) in enumerate(trans):
        n = int(s.valid.sum())
        rr, ww, yy = resid[start:start + n], w[start:start + n], y[start:start + n]
        ybar = np.sum(ww * yy) / np.sum(ww)
        r2["xyz"[ax] + f" ({s.name})"] = float(1.0 - np.sum(ww * rr**2) / np.sum(ww * (yy - ybar) ** 2))
        start += n
    return float(beta[0]), float(np.sqrt(cov_m[0, 0])), r2, block


def _fit_com(trans: _Tagged, mass: float, block: int
             ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``τ = −S(F)·r + b_j`` over the translation sweeps: the CoM in {T} (m), its 1σ, the sensor bias in {T}
    (N, N·m) and the CoM's covariance in {T}."""
    blocks_x, blocks_y = [], []
    for j, (s, _ax) in enumerate(trans):
        # Regressor from the filtered force: the raw force's noise in a regressor would bias r toward 0
        # (errors in variables, ~2 % on the low-SNR Z sweep); the response τ stays raw, so residuals stay white.
        f = (s.wrench_filtered if s.wrench_filtered is not None else s.wrench)[s.valid, :3]
        tau = s.wrench[s.valid, 3:]
        n = len(f)
        xb = np.zeros((n, 3, 3 + 3 * len(trans)))
        xb[:, :, :3] = -_skew_rows(f)
        xb[:, :, 3 + 3 * j:6 + 3 * j] = np.eye(3)[None]
        blocks_x.append(xb.reshape(3 * n, -1))
        blocks_y.append(tau.reshape(-1))
    xc, yc = np.vstack(blocks_x), np.concatenate(blocks_y)
    sol, *_ = np.linalg.lstsq(xc, yc, rcond=None)
    rc = yc - xc @ sol
    cov_c = block_sandwich(xc, rc, np.linalg.inv(xc.T @ xc), 3 * block)
    r0 = trans[0][0].rotation[trans[0][0].valid].mean(axis=0)
    u, _, vt = np.linalg.svd(r0)
    r0 = u @ vt
    com = r0.T @ sol[:3]
    com_std = np.sqrt(np.maximum(np.diag(r0.T @ cov_c[:3, :3] @ r0), 0.0))
    force_bias = np.mean([np.mean(s.wrench[s.valid, :3] - mass * (GRAVITY - s.accel[s.valid]), axis=0)
                          for s, _ in trans], axis=0)
    torque_bias = np.mean([sol[3 + 3 * j:6 + 3 * j] for j in range(len(trans))], axis=0)
    bias = np.concatenate([r0.T @ force_bias, r0.T @ torque_bias])
    return com, com_std, bias, r0.T @ cov_c[:3, :3] @ r0


def _fit_inertia(rots: _Tagged, com: NDArray[np.float64], cov_com: NDArray[np.float64], notes: list[str]
                 ) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """One moment per rotation sweep, single channel (``τ_CoM = −I·α + c``), mapped to {T}'s diagonal; ``None``
    unless every world axis has its sweep."""
    diag_w = np.full(3, np.nan)
    diag_w_std = np.full(3, np.nan)
    for s, ax in rots:
        dt = float(np.median(np.diff(s.time)))
        alpha = five_point_derivative(s.omega, dt)
        a_i = alpha[s.valid, ax]
        xi = np.column_stack([-a_i, np.ones_like(a_i)])
        bread = np.linalg.inv(xi.T @ xi)

        def moment(c: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
            c_w = np.einsum("nij,j->ni", s.rotation[s.valid], c)
            t_i = (s.wrench[s.valid, 3:] - np.cross(c_w, s.wrench[s.valid, :3]))[:, ax]
            b = bread @ (xi.T @ t_i)
            return float(b[0]), t_i - xi @ b

        value, ri = moment(com)
        var = block_sandwich(xi, ri, bread, max(1, int(BLOCK_S / dt)))[0, 0]
        # The CoM estimate enters τ_CoM = τ − (R c) × F; its uncertainty adds (R c × m g changes with θ ∝ α).
        grad = np.array([(moment(com + h)[0] - moment(com - h)[0]) / 2e-4 for h in np.eye(3) * 1e-4])
        diag_w[ax], diag_w_std[ax] = value, float(np.sqrt(var + grad @ cov_com @ grad))
    if not rots:
        notes.append("no rotation sweeps: inertia not estimated by the paper method")
        return None, None
    missing = [("xyz")[i] for i in range(3) if not np.isfinite(diag_w[i])]
    if missing:
        notes.append(f"no rotation sweep about world {', '.join(missing)}: those moments are not estimated")
        return None, None
    # World-axis moments about the CoM → {T} through the (signed-permutation-like) home orientation.
    rh = rots[0][0].rotation[rots[0][0].valid].mean(axis=0)
    u, _, vt = np.linalg.svd(rh)
    rh = u @ vt
    weights = rh**2  # (R)_ij² maps world diagonal entries to {T} diagonal entries: I_T,jj = Σ_i R_ij² I_W,ii
    return weights.T @ np.nan_to_num(diag_w), np.sqrt(weights.T @ np.nan_to_num(diag_w_std) ** 2)


def fit_paper(sweeps: list[PaperSweep]) -> PaperResult:
    """The paper's three regressions, in order: the mass from the translation sweeps, the CoM and the sensor bias
    from the same sweeps' torques, the moments from the rotation sweeps. Raises ValueError when there is no
    translation sweep."""
    kinds = {s.name: classify(s) for s in sweeps}
    trans = [(s, kinds[s.name][1]) for s in sweeps if kinds[s.name][0] == "translation"]
    rots = [(s, kinds[s.name][1]) for s in sweeps if kinds[s.name][0] == "rotation"]
    notes: list[str] = []
    if not trans:
        raise ValueError("the paper method needs at least one translation sweep (a log with a sinusoidal translation)")
    mass, mass_std, r2, block = _fit_mass(trans)
    com, com_std, bias, cov_com = _fit_com(trans, mass, block)
    inertia_diag, inertia_std = _fit_inertia(rots, com, cov_com, notes)
    classification = {name: (k if k == "none" else f"{k} {'xyz'[ax]}") for name, (k, ax) in kinds.items()}
    return PaperResult(mass, mass_std, r2, com, com_std, inertia_diag, inertia_std, bias, classification, notes)


def block_sandwich(score_x: NDArray[np.float64], resid: NDArray[np.float64], bread: NDArray[np.float64],
                   block: int) -> NDArray[np.float64]:
    """Covariance ``B·Ω·B`` of a least-squares estimate with serially correlated residuals (batch means).

    ``Ω = Σ_b (Σ_{t∈b} x_t e_t)(Σ_{t∈b} x_t e_t)ᵀ`` over consecutive blocks of ``block`` rows: the filtered force
    in a regressor and the robot's smooth tracking errors make neighbouring residuals correlated, which the plain
    ``σ²(XᵀX)⁻¹`` would ignore (too small intervals). ``score_x`` is ``X`` (times the weights for WLS).
    """
    sc = score_x * resid[:, None]
    n, p = sc.shape
    nb = n // block
    sums = sc[:nb * block].reshape(nb, block, p).sum(axis=1)
    if n > nb * block:
        sums = np.vstack([sums, sc[nb * block:].sum(axis=0)])
    return bread @ (sums.T @ sums) @ bread


def _skew_rows(f: NDArray[np.float64]) -> NDArray[np.float64]:
    n = len(f)
    s = np.zeros((n, 3, 3))
    s[:, 0, 1], s[:, 0, 2] = -f[:, 2], f[:, 1]
    s[:, 1, 0], s[:, 1, 2] = f[:, 2], -f[:, 0]
    s[:, 2, 0], s[:, 2, 1] = -f[:, 1], f[:, 0]
    return s
