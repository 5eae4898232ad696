"""Inertial-parameter estimators on accumulated normal equations: weighted least squares and a physically
consistent CasADi fit, with identifiability, covariance and its propagation to (m, c, I_c, principal axes).

Both minimise the same weighted cost of the wrench model ``w = Y·θ`` (:mod:`ident.regressor`)::

    χ²(θ) = Σ_j q_j Σ_k (w_kj − Y_kj θ)²,        q_j = 1/σ_j²  (per channel, from the white-noise residual)

``wls`` solves the normal equations; ``consistent`` minimises the same χ² over the log-Cholesky factor of the
pseudo-inertia ``J = U Uᵀ`` (U upper triangular with ``exp`` on its diagonal), so every candidate is a physical
body (Wensing, Kim, Slotine 2017; Rucker & Wensing 2022). Since χ² is quadratic,
``χ²(θ) = χ²(θ̂) + (θ − θ̂)ᵀ A (θ − θ̂)`` with ``A = Σ q_j A_j`` and θ̂ the WLS solution: the NLP needs only A, θ̂.

Pure math: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from control.interrupts import resurface
from control.payload import InertialParams, pseudo_inertia
from ident.regressor import N_INERTIAL, N_PARAMS, NormalEquations

PARAM_SCALE = np.array([1.0, 0.01, 0.01, 0.01, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3])
"""Natural scale of the 10 inertial parameters (kg, kg·m, kg·m²) for scaling, priors and identifiability."""
PRIOR_STD = np.array([0.01, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3])
"""1σ of a prior with weight 1 (kg, kg·m, kg·m²): 10 g, 1 kg·mm, 1e-3 kg·m² per parameter."""
BIAS_SCALE = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
THETA_SCALE = np.concatenate([PARAM_SCALE, BIAS_SCALE])

IDENTIFIED_MAX_STD = np.array([1.0, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05])
"""A parameter whose 1σ exceeds this (kg, kg·m, kg·m²) is reported as not determined by the data."""

INITIAL_NOISE_STD = np.array([0.3, 0.3, 0.3, 0.02, 0.02, 0.02])
"""Starting per-channel noise (N, N·m; the paper's sensor) before the residual gives the real one."""

INERTIA_INDEX = slice(4, 10)


class IdentificationError(ValueError):
    """The data cannot determine what is asked (no excitation, no mass, …). The message says why."""


@dataclass
class InertialEstimate:
    """Result of an inertial fit.

    ``theta`` = ``[π (10, pinocchio order about the flange origin), bias (6, {T})]``; ``cov`` its covariance with
    NaN for parameters the data do not determine (``identified`` False: then the value is the fallback's).
    """

    method: str
    theta: NDArray[np.float64]
    cov: NDArray[np.float64]
    identified: NDArray[np.bool_]
    params: InertialParams
    noise_std: NDArray[np.float64]
    condition_number: float | None
    consistent: bool
    chi2: float
    dof: int
    notes: list[str] = field(default_factory=list)

    @property
    def inertia_identified(self) -> bool:
        return bool(np.all(self.identified[INERTIA_INDEX]))

    @property
    def bias(self) -> NDArray[np.float64]:
        return self.theta[N_INERTIAL:]


# ------------------------------------------------------------------------------------------------- helpers


def _theta_from_params(params: InertialParams, bias: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    return np.concatenate([params.to_vector(), np.zeros(6) if bias is None else bias])


def _with_fallback_inertia(pi: NDArray[np.float64], fallback: InertialParams) -> NDArray[np.float64]:
    """π whose inertia about the CoM is the fallback's, with mass and first moments from ``pi``."""
    m = pi[0]
    p = InertialParams(m, pi[1:4] / m, fallback.inertia)
    return p.to_vector()


def _identifiability(info: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Structural identifiability per parameter from the information matrix (scaled to unit diagonal).

    A parameter is structurally unidentified when its column is zero or it takes part in a near-null direction
    (eigenvalue < 1e-10 of the largest) of the scaled information. Returns the mask and the scaling ``d``.
    """
    d = np.sqrt(np.maximum(np.diag(info), 0.0))
    ok = d > 1e-12 * max(float(d.max()), 1e-300)
    idx = np.flatnonzero(ok)
    if idx.size == 0:  # no information on any parameter
        return ok, d
    sub = info[np.ix_(idx, idx)] / np.outer(d[idx], d[idx])
    lam, vec = np.linalg.eigh(sub)
    null = lam < 1e-10 * lam[-1]
    if np.any(null):
        part = np.sum(vec[:, null] ** 2, axis=1)
        ok[idx[part > 1e-3]] = False
    return ok, d


def _solve_subset(info: NDArray[np.float64], rhs: NDArray[np.float64], free: NDArray[np.bool_],
                  fixed_values: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Minimise the quadratic over the ``free`` parameters with the others at ``fixed_values``; covariance of the
    free block (others NaN). Solved in scaled variables for conditioning."""
    f = np.flatnonzero(free)
    u = np.flatnonzero(~free)
    theta = fixed_values.copy()
    a_ff = info[np.ix_(f, f)]
    d = np.sqrt(np.diag(a_ff))
    a_s = a_ff / np.outer(d, d)
    r = rhs[f] - info[np.ix_(f, u)] @ fixed_values[u]
    z = np.linalg.solve(a_s, r / d)
    theta[f] = z / d
    cov = np.full(info.shape, np.nan)
    cov[np.ix_(f, f)] = np.linalg.inv(a_s) / np.outer(d, d)
    return theta, cov


# ----------------------------------------------------------------------------------------------------- WLS


def fit_wls(ne: NormalEquations, fallback: InertialParams, iterations: int = 3,
            noise_std: NDArray[np.float64] | None = None) -> InertialEstimate:
    """Weighted least squares of the 10 inertial + 6 bias parameters on accumulated normal equations.

    Per-channel weights ``q_j = 1/σ_j²``, ``σ_j² = RSS_raw,j(θ̂)/(N − p/6)`` from the unfiltered residual (white
    sensor noise), iterated. The covariance ``(Σ q_j A_j)⁻¹`` then holds for the filtered fit too: a zero-phase
    low-pass with unit DC gain leaves a slowly varying regressor unchanged, so ``Var θ̂ ≈ σ²(YᵀY)⁻¹``.

    Parameters the data do not determine (structurally, or with 1σ above :data:`IDENTIFIED_MAX_STD`) are held at
    the ``fallback`` body's values (its inertia about the CoM) and flagged; mass and first moments must be
    determined, else :class:`IdentificationError`.
    """
    n = ne.samples
    if n < 10:
        raise IdentificationError(f"only {n} usable samples")
    fixed_theta = _theta_from_params(fallback)
    q = 1.0 / (INITIAL_NOISE_STD if noise_std is None else noise_std) ** 2
    notes: list[str] = []
    for it in range(max(1, iterations)):
        info, rhs = ne.information(q), ne.rhs(q)
        structural, _ = _identifiability(info)
        free = np.concatenate([structural[:N_INERTIAL], np.ones(6, dtype=bool)])
        free[N_INERTIAL:] = structural[N_INERTIAL:]
        theta, cov = _solve_subset(info, rhs, free, fixed_theta)
        # Weakly determined parameters: held like the structurally missing ones.
        std = np.sqrt(np.abs(np.diag(cov)))
        weak = free[:N_INERTIAL] & (std[:N_INERTIAL] > IDENTIFIED_MAX_STD)
        if np.any(weak):
            free[:N_INERTIAL] &= ~weak
            theta, cov = _solve_subset(info, rhs, free, fixed_theta)
        if not np.all(free[:N_INERTIAL]) and theta[0] > 0:
            # Unidentified inertia: hold the fallback's inertia about the CoM (not about the flange).
            fixed_theta[:N_INERTIAL] = _with_fallback_inertia(theta[:N_INERTIAL], fallback)
            theta, cov = _solve_subset(info, rhs, free, fixed_theta)
        if noise_std is not None:
            break
        dof_ch = max(n - N_PARAMS / 6.0, 1.0)
        sigma = np.sqrt(np.maximum(ne.rss(theta, raw=True) / dof_ch, 1e-18))
        q = 1.0 / sigma**2
    identified = free[:N_INERTIAL].copy()
    if not identified[0] or not np.all(identified[1:4]):
        missing = [name for name, ok in zip(("mass", "m·cx", "m·cy", "m·cz"), identified[:4]) if not ok]
        raise IdentificationError(f"the data do not determine {', '.join(missing)}: the logs have too little "
                                  "translational excitation (sweep along at least two axes)")
    if theta[0] <= 0:
        raise IdentificationError(f"the estimated mass is {theta[0]:.3g} kg: the logs do not look like a payload "
                                  "under motion (check the wrench column and the payload configured on the controller)")
    if not np.all(identified[INERTIA_INDEX]):
        names = [nm for nm, ok in zip(("Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz"), identified[INERTIA_INDEX]) if not ok]
        notes.append(f"inertia not determined by the data ({', '.join(names)}): translation-only or too little "
                     "rotation; the inertia is kept from the existing config")
    info = ne.information(q)
    fidx = np.flatnonzero(free)
    d = np.sqrt(np.diag(info)[fidx])
    sub = info[np.ix_(fidx, fidx)] / np.outer(d, d)
    cond = float(np.sqrt(np.linalg.cond(sub)))
    params = InertialParams.from_vector(theta[:N_INERTIAL])
    chi2 = ne.chi2(theta, q)
    return InertialEstimate("wls", theta, cov, identified, params, np.sqrt(1.0 / q), cond,
                            params.is_physically_consistent(), chi2, 6 * n - int(free.sum()), notes)


# --------------------------------------------------------------------------------------------- consistent


def log_cholesky_from_pi(pi: NDArray[np.float64], floor: float = 1e-9) -> NDArray[np.float64]:
    """10 log-Cholesky coordinates ``u`` of π, the pseudo-inertia projected onto eigenvalues ≥ ``floor·tr J``."""
    j = pseudo_inertia(pi)
    lam, vec = np.linalg.eigh(j)
    lam = np.maximum(lam, floor * max(float(np.sum(np.abs(lam))), 1e-12))
    j = (vec * lam) @ vec.T
    # Upper-triangular U with J = U Uᵀ: the Cholesky factor of the index-reversed matrix, reversed back.
    lower = np.linalg.cholesky(j[::-1, ::-1])
    u_mat = lower[::-1, ::-1]
    return np.array([np.log(u_mat[0, 0]), u_mat[0, 1], u_mat[0, 2], u_mat[0, 3], np.log(u_mat[1, 1]), u_mat[1, 2],
                     u_mat[1, 3], np.log(u_mat[2, 2]), u_mat[2, 3], np.log(u_mat[3, 3])])


def _pi_from_log_cholesky(u, exp: Callable, trace_fn: Callable, zeros: Callable):  # type: ignore[no-untyped-def]
    """π(u) for numpy or CasADi symbols (the same algebra serves the NLP and the test of the map)."""
    u00, u01, u02, u03 = exp(u[0]), u[1], u[2], u[3]
    u11, u12, u13 = exp(u[4]), u[5], u[6]
    u22, u23 = exp(u[7]), u[8]
    u33 = exp(u[9])
    # J = U Uᵀ, U = [[u00, u01, u02, u03], [0, u11, u12, u13], [0, 0, u22, u23], [0, 0, 0, u33]]
    rows = [[u00, u01, u02, u03], [0, u11, u12, u13], [0, 0, u22, u23], [0, 0, 0, u33]]
    jm = [[sum(rows[i][k] * rows[j][k] for k in range(4)) for j in range(4)] for i in range(4)]
    tr = jm[0][0] + jm[1][1] + jm[2][2]
    io = [[(tr if i == j else 0) - jm[i][j] for j in range(3)] for i in range(3)]
    return [jm[3][3], jm[0][3], jm[1][3], jm[2][3], io[0][0], io[0][1], io[1][1], io[0][2], io[1][2], io[2][2]]


def pi_from_log_cholesky(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """π of log-Cholesky coordinates (numpy): always a physically consistent body."""
    return np.array(_pi_from_log_cholesky(np.asarray(u, dtype=float), np.exp, np.trace, np.zeros), dtype=float)


def fit_consistent(ne: NormalEquations, wls: InertialEstimate, fallback: InertialParams,
                   prior: InertialParams | None = None, prior_weight: float = 0.0) -> InertialEstimate:
    """Physically consistent fit: minimise the WLS cost over the log-Cholesky coordinates (CasADi + IPOPT).

    Cost (dimensionless, same weights as ``wls``)::

        (θ − θ̂)ᵀ A (θ − θ̂) + W · Σ_i ((π_i − π_prior,i)/s_i)² + ε‖(θ − θ̂)/s‖²

    with ``s`` = :data:`PRIOR_STD` (10 g, 1 kg·mm, 1e-3 kg·m²): ``W = 1`` weighs the prior like one extra
    measurement of each parameter with those standard deviations (the data term is χ², so both are in units of
    σ²). ``ε = 1e-9·λ_max`` only fixes directions the
    data do not determine (to the WLS/fallback value). When θ̂ is already consistent and there is no prior the
    optimum is θ̂ itself. The covariance reported is the WLS one (linearisation; exact when no bound is active).
    """
    import casadi as ca

    q = 1.0 / wls.noise_std**2
    info = ne.information(q)
    s = THETA_SCALE
    a_s = info * np.outer(s, s)
    lam_max = float(np.linalg.eigvalsh(a_s)[-1])
    # Normalise so the cost is O(1) near the optimum: IPOPT's tolerances are absolute.
    norm = 1.0 / max(lam_max, 1e-12)
    theta_hat = wls.theta.copy()
    x = ca.SX.sym("x", 16)
    pi_sym = ca.vertcat(*_pi_from_log_cholesky(x[:10], ca.exp, None, None))
    theta_sym = ca.vertcat(pi_sym, x[10:])
    dz = (theta_sym - theta_hat) / s
    cost = norm * (ca.mtimes([dz.T, ca.DM(a_s), dz]) + 1e-9 * lam_max * ca.sumsqr(dz))
    if prior is not None and prior_weight > 0:
        dp = (pi_sym - prior.to_vector()) / PRIOR_STD
        cost = cost + norm * prior_weight * ca.sumsqr(dp)
    # Start at the WLS estimate (projected onto physical bodies when it is not one).
    x0 = np.concatenate([log_cholesky_from_pi(theta_hat[:N_INERTIAL]), theta_hat[N_INERTIAL:]])
    solver = ca.nlpsol("consistent", "ipopt", {"x": x, "f": cost},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-14,
                        "ipopt.max_iter": 1000})
    sol = resurface(solver, x0=x0)
    xs = np.asarray(sol["x"], dtype=float).reshape(-1)
    theta = np.concatenate([pi_from_log_cholesky(xs[:10]), xs[10:]])
    notes = list(wls.notes)
    if not wls.consistent:
        notes.append("the WLS estimate is not physically consistent; the consistent fit sits on the boundary of "
                     "physical bodies and its 1σ are those of the unconstrained information (linearisation)")
    if prior is not None and prior_weight > 0:
        notes.append(f"prior toward the given config with weight {prior_weight:g}")
    params = InertialParams.from_vector(theta[:N_INERTIAL])
    if not wls.inertia_identified:
        # Directions without data stay at the fallback (the regulariser's target); make that exact.
        ident = wls.identified[INERTIA_INDEX]
        if not np.any(ident):
            params = InertialParams(params.mass, params.com, fallback.inertia)
            theta[:N_INERTIAL] = params.to_vector()
    chi2 = ne.chi2(theta, q)
    return InertialEstimate("consistent", theta, wls.cov.copy(), wls.identified.copy(), params, wls.noise_std.copy(),
                            wls.condition_number, params.is_physically_consistent(), chi2, wls.dof, notes)


# ----------------------------------------------------------------------------------------------- uncertainty


@dataclass
class DerivedUncertainty:
    """1σ of the user-facing quantities, by first-order propagation ``Σ_out = G Σ_π Gᵀ`` (G: Jacobian)."""

    mass_std: float
    com_std: NDArray[np.float64]  # m
    inertia_std: NDArray[np.float64]  # 3×3, kg·m²; NaN where not determined
    principal_moments: NDArray[np.float64]  # ascending, kg·m²
    principal_axes: NDArray[np.float64]  # columns, {T}
    principal_moments_std: NDArray[np.float64]
    principal_axes_std_rad: NDArray[np.float64]  # angular 1σ of each axis (rad)


def _user_quantities(pi: NDArray[np.float64]) -> NDArray[np.float64]:
    p = InertialParams.from_vector(pi)
    return np.concatenate([[p.mass], p.com, p.inertia.reshape(9)])


def propagate_uncertainty(params: InertialParams, cov: NDArray[np.float64],
                          identified: NDArray[np.bool_]) -> DerivedUncertainty:
    """Propagate the 10×10 covariance of π to ``m``, ``c`` and ``I_c`` (numerical Jacobian, central differences),
    and to the principal moments/axes by eigenvector perturbation: ``δλ_k = v_kᵀ δI v_k``,
    ``δθ_jk = v_jᵀ δI v_k / (λ_k − λ_j)`` (rotation of axis k toward axis j)."""
    pi = params.to_vector()
    c10 = np.where(np.isfinite(cov[:N_INERTIAL, :N_INERTIAL]), cov[:N_INERTIAL, :N_INERTIAL], 0.0)
    jac = np.zeros((13, N_INERTIAL))
    for i in range(N_INERTIAL):
        h = 1e-6 * max(abs(pi[i]), PARAM_SCALE[i])
        e = np.zeros(N_INERTIAL)
        e[i] = h
        jac[:, i] = (_user_quantities(pi + e) - _user_quantities(pi - e)) / (2 * h)
    c_out = jac @ c10 @ jac.T
    std = np.sqrt(np.maximum(np.diag(c_out), 0.0))
    inertia_std = std[4:].reshape(3, 3)
    moments, axes = params.principal()
    # δI per unit of each π direction, then the eigen-perturbation maps.
    d_inertia = jac[4:].reshape(3, 3, N_INERTIAL)
    g_mom = np.einsum("ik,ijp,jk->kp", axes, d_inertia, axes)
    mom_std = np.sqrt(np.maximum(np.einsum("kp,pq,kq->k", g_mom, c10, g_mom), 0.0))
    ax_std = np.zeros(3)
    for k in range(3):
        var = 0.0
        for j in range(3):
            if j == k:
                continue
            gap = moments[k] - moments[j]
            g = np.einsum("i,ijp,j->p", axes[:, j], d_inertia, axes[:, k]) / (gap if abs(gap) > 1e-12 else np.nan)
            var += float(g @ c10 @ g)
        ax_std[k] = np.sqrt(var) if np.isfinite(var) else np.nan
    if not np.all(identified[INERTIA_INDEX]):
        inertia_std = np.full((3, 3), np.nan)
        mom_std = np.full(3, np.nan)
        ax_std = np.full(3, np.nan)
    return DerivedUncertainty(float(std[0]), std[1:4], inertia_std, moments, axes, mom_std, ax_std)
