# Over 500 lines on purpose: one optimisation problem. The symbolic regressor, the Fourier rotation series, the
# constraint layout and the re-linearisation loop all index the same decision vector; split, each part would
# have to restate that layout.
"""Optimal excitation design: the Fourier coefficients of :mod:`trajectories.fourier` that maximise the information
of the 10 inertial + 6 bias parameters under the robot's limits (CasADi + IPOPT).

Pure computation, no I/O (the trajectory file is :mod:`ident.excitation_file`). The regressor is the fit's
(:mod:`ident.regressor`, same parameter order and names) written symbolically so IPOPT can differentiate it;
a test holds the two equal.

Identification model (conventions)
----------------------------------
Parameters ``π = [m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (about the flange origin, ``{T}`` axes) and a
sensor bias ``b_T`` (6, constant in the sensor frame). With ``h_w = R h``, ``I_w = R I_o Rᵀ``, gravity ``g``:

* ``F = m (g − a_o) − α × h_w − ω × (ω × h_w) + R b_F``
* ``τ = h_w × (g − a_o) − I_w α − ω × (I_w ω) + R b_τ``

so ``w = Y(R, a_o, ω, α) [π; b_T]`` with the 6×16 regressor ``Y`` of :func:`regressor_function`
(the symbolic twin of :func:`ident.regressor.wrench_regressor`). The
noise-weighted information matrix of a design sampled at ``rate`` Hz is ``M = Σ_t Yᵀ W Y`` with
``W = diag(σ_F⁻², σ_F⁻², σ_F⁻², σ_τ⁻², σ_τ⁻², σ_τ⁻²)``; the predicted covariance of the estimate is ``M⁻¹``.

Optimisation
------------
Maximise ``log det M`` (D-optimal: invariant to the units of each parameter) over the coefficients, subject on a
grid over one period to: workspace box, ``|v| ≤ v_max``, ``|a| ≤ a_max``, ``|ω| ≤ ω_max``, ``|α| ≤ α_max``,
``|θ| ≤ θ_max``, joint position limits, joint speeds and elbow/wrist singularity margins, plus the rest conditions as
linear equalities. Joints enter through a linearised robot model, re-linearised along the previous solution
(sequential linearisation, see :func:`optimise_excitation`): at grid time ``t_j`` with the previous iterate's pose
``(p_j', θ_j')``, its exact IK solution ``q_j'`` and Jacobian ``J_j = J(q_j')``,

* ``q(t_j)  ≈ q_j' + J_j⁻¹ [p(t_j) − p_j'; J_l(θ_j') (θ(t_j) − θ_j')]``
* ``q̇(t_j)  ≈ J_j⁻¹ [v(t_j); ω(t_j)]``

(first order in the change of the trajectory; exact at the linearisation point). The bounds carry a small safety
factor and the result is checked exactly (IK on a dense grid) afterwards; a violation triggers another
re-linearisation with tighter margins.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.interrupts import resurface
from control.payload import InertialParams
from ident.inertial import DerivedUncertainty, propagate_uncertainty
from ident.options import DEFAULT_MAX_ROTATION
from ident.regressor import N_INERTIAL, N_PARAMS, PARAMETER_NAMES
from ident.regressor import information_matrix as regressor_information
from trajectories.fourier import ExcitationTrajectory, fourier_basis, left_jacobian, rest_constraint_matrix
from trajectories.frames import GRAVITY, rotvec_to_matrix
from trajectories.limits import RobotLimits
from trajectories.sweeps import TrajectorySamples
from trajectories.ur10e import HOME_Q, IKError, UR10eModel

# Taylor coefficients in x = θ² of A = sinθ/θ, B = (1 − cosθ)/θ², C = (θ − sinθ)/θ³ and of their derivatives.
# Truncated after x⁷: relative error < 1e-15 for |θ| ≤ 1 rad, < 1e-9 for |θ| ≤ 1.6 rad.
_TAYLOR_A = [(-1.0) ** n / math.factorial(2 * n + 1) for n in range(8)]
_TAYLOR_B = [(-1.0) ** n / math.factorial(2 * n + 2) for n in range(8)]
_TAYLOR_C = [(-1.0) ** n / math.factorial(2 * n + 3) for n in range(8)]
MAX_ROTATION_LIMIT = 1.5
"""Hard upper bound of the rotation amplitude |θ| (rad) the symbolic series are accurate for."""


# ================================================================================================ regressor


def _sx_skew(v: ca.SX) -> ca.SX:
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def _sx_inertia_map(v: ca.SX) -> ca.SX:
    """3×6 ``L(v)`` with ``I v = L(v) [Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``."""
    z = 0
    return ca.vertcat(
        ca.horzcat(v[0], v[1], z, v[2], z, z),
        ca.horzcat(z, v[0], v[1], z, v[2], z),
        ca.horzcat(z, z, z, v[0], v[1], v[2]),
    )


def regressor_expression(rotation: ca.SX, accel: ca.SX, omega: ca.SX, alpha: ca.SX,
                         gravity: Sequence[float] = tuple(GRAVITY)) -> ca.SX:
    """Symbolic 6×16 regressor ``Y`` with ``[F; τ] = Y [π; b_T]`` (module docstring; world axes, about the TCP).

    Derivation: ``F = (g − a_o) m − (S(α) + S(ω)²) R h + R b_F``;
    ``τ = −S(g − a_o) R h − R (L(α_T) + S(ω_T) L(ω_T)) ι + R b_τ`` with ``α_T = Rᵀα``, ``ω_T = Rᵀω`` and ``ι`` the
    six inertia entries, since ``R I_o Rᵀ α = R I_o α_T = R L(α_T) ι`` and ``ω × (R I_o Rᵀ ω) = R (ω_T × I_o ω_T)``.
    """
    g = ca.SX(ca.DM(list(gravity)))
    ga = g - accel
    sw, sa = _sx_skew(omega), _sx_skew(alpha)
    alpha_t = ca.mtimes(rotation.T, alpha)
    omega_t = ca.mtimes(rotation.T, omega)
    zeros36 = ca.SX.zeros(3, 6)
    force = ca.horzcat(ga, -ca.mtimes(sa + ca.mtimes(sw, sw), rotation), zeros36, rotation, ca.SX.zeros(3, 3))
    inertia_part = -ca.mtimes(rotation, _sx_inertia_map(alpha_t) + ca.mtimes(_sx_skew(omega_t), _sx_inertia_map(omega_t)))
    torque = ca.horzcat(ca.SX.zeros(3, 1), -ca.mtimes(_sx_skew(ga), rotation), inertia_part, ca.SX.zeros(3, 3), rotation)
    return ca.vertcat(force, torque)


_REGRESSOR_FN: ca.Function | None = None


def regressor_function() -> ca.Function:
    """CasADi function ``Y(R (3×3), a_o (3), ω (3), α (3)) → (6×16)`` of :func:`regressor_expression`."""
    global _REGRESSOR_FN
    if _REGRESSOR_FN is None:
        r = ca.SX.sym("R", 3, 3)
        a, w, al = ca.SX.sym("a", 3), ca.SX.sym("w", 3), ca.SX.sym("alpha", 3)
        _REGRESSOR_FN = ca.Function("wrench_regressor", [r, a, w, al], [regressor_expression(r, a, w, al)],
                                    ["R", "a", "omega", "alpha"], ["Y"])
    return _REGRESSOR_FN


def casadi_regressor(rotations: ArrayLike, accel: ArrayLike, omega: ArrayLike, alpha: ArrayLike) -> NDArray[np.float64]:
    """:func:`regressor_function` evaluated numerically: (N, 6, 16) for rotations (N, 3, 3) and a_o, ω, α (N, 3),
    world axes, SI. For checking the symbolic regressor against :func:`ident.regressor.wrench_regressor`."""
    rs = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    n = rs.shape[0]
    fn = regressor_function().map(n)
    # CasADi is column-major: a 3×3N input holds R_j in columns 3j..3j+2.
    r_in = np.concatenate(list(rs), axis=1)
    y = np.asarray(fn(r_in, np.asarray(accel, float).reshape(n, 3).T, np.asarray(omega, float).reshape(n, 3).T,
                      np.asarray(alpha, float).reshape(n, 3).T))
    return y.reshape(6, n, N_PARAMS).transpose(1, 0, 2)


def noise_weights(force_std: float, torque_std: float) -> NDArray[np.float64]:
    """Per-channel weights ``W = diag(σ_F⁻² ×3, σ_τ⁻² ×3)`` (1/N², 1/(N·m)²); both σ must be > 0."""
    if not (force_std > 0.0 and torque_std > 0.0):
        raise ValueError(f"noise standard deviations must be > 0, got {force_std} N and {torque_std} N·m")
    return np.array([force_std**-2] * 3 + [torque_std**-2] * 3)


def trajectory_information(samples: TrajectorySamples, force_std: float, torque_std: float,
                           rotations: ArrayLike | None = None) -> NDArray[np.float64]:
    """``M = Σ_t Yᵀ W Y`` (16×16) of a sampled trajectory, ``W`` of :func:`noise_weights`: the fit's information
    matrix :func:`ident.regressor.information_matrix` at the commanded motion (one row block per sample).

    ``rotations`` (N, 3, 3) may be given to skip the rotation-vector conversion.
    """
    noise_weights(force_std, torque_std)  # refuses σ ≤ 0
    noise_std = (force_std,) * 3 + (torque_std,) * 3
    pose, twist, accel = samples.pose, samples.twist, samples.accel
    rs = np.asarray(rotations) if rotations is not None else np.stack([rotvec_to_matrix(r) for r in pose[:, 3:]])
    return regressor_information(rs, accel[:, :3], twist[:, 3:], accel[:, 3:], noise_std=noise_std)


def predicted_std(information: ArrayLike) -> NDArray[np.float64]:
    """Predicted 1σ of each of the 16 parameters: ``sqrt(diag(M⁻¹))`` (``inf`` where M is singular)."""
    m = np.asarray(information, dtype=float)
    d = np.sqrt(np.clip(np.diag(m), 1e-300, None))
    scaled = m / np.outer(d, d)
    try:
        cov = np.linalg.inv(scaled) / np.outer(d, d)
    except np.linalg.LinAlgError:
        return np.full(m.shape[0], np.inf)
    diag = np.diag(cov)
    return np.where(diag > 0, np.sqrt(np.abs(diag)), np.inf)


def user_std(information: ArrayLike, params: InertialParams) -> DerivedUncertainty:
    """Predicted 1σ of the user-facing quantities (mass, CoM, inertia about the CoM, principal moments) at the
    body ``params`` (:class:`control.payload.InertialParams`): ``M⁻¹`` propagated to first order by
    :func:`ident.inertial.propagate_uncertainty` (the same propagation ``ident fit`` reports)."""
    m = np.asarray(information, dtype=float)
    d = np.sqrt(np.clip(np.diag(m), 1e-300, None))
    cov = np.linalg.inv(m / np.outer(d, d)) / np.outer(d, d)
    return propagate_uncertainty(params, cov[:N_INERTIAL, :N_INERTIAL], np.ones(N_INERTIAL, dtype=bool))


def log_det(information: ArrayLike) -> float:
    """``log det M`` (−inf when not positive definite)."""
    sign, value = np.linalg.slogdet(np.asarray(information, dtype=float))
    return float(value) if sign > 0 else -math.inf


# ================================================================================================ symbolic pieces


def _sx_series(x: ca.SX, coeffs: Sequence[float]) -> ca.SX:
    out = ca.SX(coeffs[-1])
    for c in reversed(coeffs[:-1]):
        out = out * x + c
    return out


def _sx_rotation_and_rates(theta: ca.SX, theta_d: ca.SX, theta_dd: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``exp(S(θ))``, ``ω = J_l θ̇`` and ``α = J_l θ̈ + (∂(J_l θ̇)/∂θ) θ̇`` as polynomial series (exact to 1e-15
    for |θ| ≤ 1 rad; smooth at θ = 0 where the closed forms divide by zero)."""
    x = ca.dot(theta, theta)
    a, b, c = _sx_series(x, _TAYLOR_A), _sx_series(x, _TAYLOR_B), _sx_series(x, _TAYLOR_C)
    s = _sx_skew(theta)
    s2 = ca.mtimes(s, s)
    rot = ca.SX.eye(3) + a * s + b * s2
    jl = ca.SX.eye(3) + b * s + c * s2
    omega = ca.mtimes(jl, theta_d)
    alpha = ca.mtimes(jl, theta_dd) + ca.jtimes(omega, theta, theta_d)
    return rot, omega, alpha


def _sx_cholesky_logdet(m: ca.SX, n: int) -> ca.SX:
    """``log det M`` through a symbolic Cholesky factorisation (``2 Σ log L_ii``) of a symmetric n×n SX."""
    lower = [[ca.SX(0.0)] * n for _ in range(n)]
    out = ca.SX(0.0)
    for j in range(n):
        acc = m[j, j]
        for k in range(j):
            acc = acc - lower[j][k] ** 2
        ljj = ca.sqrt(acc)
        lower[j][j] = ljj
        out = out + 2.0 * ca.log(ljj)
        for i in range(j + 1, n):
            acc = m[i, j]
            for k in range(j):
                acc = acc - lower[i][k] * lower[j][k]
            lower[i][j] = acc / ljj
    return out


# ================================================================================================ design problem


@dataclass(frozen=True)
class ExcitationLimits:
    """Bounds the optimiser enforces (SI). Built from :class:`trajectories.limits.RobotLimits` by :meth:`from_robot`."""

    workspace_min: NDArray[np.float64]
    workspace_max: NDArray[np.float64]
    max_speed: float  # m/s
    max_acceleration: float  # m/s²
    max_angular_speed: float  # rad/s
    max_angular_acceleration: float  # rad/s²
    joint_position_min: NDArray[np.float64]
    joint_position_max: NDArray[np.float64]
    joint_speed_max: NDArray[np.float64]
    singularity_margin: float  # rad
    max_rotation: float = DEFAULT_MAX_ROTATION  # rad, |θ| of the rotation from the start orientation

    @classmethod
    def from_robot(cls, limits: RobotLimits, max_rotation: float = DEFAULT_MAX_ROTATION) -> "ExcitationLimits":
        return cls(
            workspace_min=np.asarray(limits.workspace_min, float), workspace_max=np.asarray(limits.workspace_max, float),
            max_speed=float(limits.max_tcp_speed), max_acceleration=float(limits.max_tcp_acceleration),
            max_angular_speed=float(limits.max_tcp_angular_speed),
            max_angular_acceleration=float(limits.max_tcp_angular_acceleration),
            joint_position_min=np.asarray(limits.joint_position_min, float),
            joint_position_max=np.asarray(limits.joint_position_max, float),
            joint_speed_max=np.asarray(limits.joint_speed_max, float),
            singularity_margin=float(limits.singularity_margin),
            max_rotation=min(float(max_rotation), MAX_ROTATION_LIMIT),
        )


@dataclass(frozen=True)
class DesignOptions:
    """Knobs of :func:`optimise_excitation`.

    Attributes:
        harmonics: H per axis (highest frequency ``H/period``).
        period: Fourier period (s); ``None``: the duration divided into whole periods of about 10 s.
        grid_per_second: constraint/information grid density over one period (1/s).
        safety: factor (< 1) on the speed/acceleration/joint-speed bounds covering the grid's gaps and the
            linearisation; the workspace and singularity margins get ``singularity_buffer`` (rad) / 1 cm extra.
        relinearisations: sequential-linearisation passes of the robot model.
        max_iter, tol: IPOPT iteration cap and tolerance.
        seed: seed of the random initial guess.
        initial_fill: the initial guess's peak speeds/accelerations as a fraction of their limits.
        symmetric: time-symmetric design (cosine terms only), insensitive to wrench/motion latency to first order.
    """

    harmonics: int = 10
    period: float | None = None
    grid_per_second: float = 25.0
    safety: float = 0.96
    singularity_buffer: float = 0.05
    workspace_buffer: float = 0.01
    relinearisations: int = 2
    max_iter: int = 150
    tol: float = 1e-4
    seed: int = 0
    initial_fill: float = 0.4
    symmetric: bool = True


@dataclass
class DesignResult:
    """An optimised excitation with its design figures."""

    trajectory: ExcitationTrajectory
    information: NDArray[np.float64]  # at ``rate_hz`` over the whole duration
    information_initial: NDArray[np.float64]
    log_det: float
    log_det_initial: float
    solve_time_s: float
    rate_hz: float
    force_std: float
    torque_std: float
    iterations: list[dict[str, Any]]

    @property
    def std(self) -> NDArray[np.float64]:
        """Predicted 1σ of the 16 parameters (:data:`ident.regressor.PARAMETER_NAMES`)."""
        return predicted_std(self.information)


def _default_period(duration: float) -> tuple[float, int]:
    periods = max(1, int(round(duration / 10.0)))
    return duration / periods, periods


def _joint_path(model: UR10eModel, poses: NDArray[np.float64], q_seed: NDArray[np.float64]) -> NDArray[np.float64]:
    """Exact IK along consecutive poses, each seeded by the previous solution."""
    qs = np.zeros((poses.shape[0], 6))
    q = np.asarray(q_seed, float)
    for j, pose in enumerate(poses):
        q = model.ik(pose, q)
        qs[j] = q
    return qs


def _interval(value: float, margin: float) -> tuple[float, float]:
    """The interval ``[kπ + margin, (k+1)π − margin]`` containing ``value``."""
    k = math.floor(value / math.pi)
    return k * math.pi + margin, (k + 1) * math.pi - margin


class _Problem:
    """The NLP over one period: symbolic model built once, robot linearisation passed as parameters."""

    def __init__(self, period: float, harmonics: int, grid: NDArray[np.float64], r_start: NDArray[np.float64],
                 weights: NDArray[np.float64], scale_info: float) -> None:
        self.period, self.harmonics, self.grid = period, harmonics, grid
        n = grid.size
        nc = 2 * harmonics
        phi_x, phi_v, phi_a, _ = fourier_basis(grid, period, harmonics)

        # Per-sample function: axes values → (information contribution, constraint values).
        x, v, a = ca.SX.sym("x", 6), ca.SX.sym("v", 6), ca.SX.sym("a", 6)
        lin = ca.SX.sym("lin", 36 + 36 + 6 + 3 + 3)  # J⁻¹·blkdiag(1, J_l(θ')), J⁻¹, q', θ', p'
        scale = ca.SX.sym("scale", N_PARAMS)
        m_lin = ca.reshape(lin[0:36], 6, 6)
        jinv = ca.reshape(lin[36:72], 6, 6)
        q_prev, th_prev, p_prev = lin[72:78], lin[78:81], lin[81:84]
        rot_th, omega, alpha = _sx_rotation_and_rates(x[3:], v[3:], a[3:])
        rot = ca.mtimes(rot_th, ca.SX(ca.DM(r_start)))
        y = regressor_expression(rot, a[:3], omega, alpha)
        yw = ca.mtimes(ca.diag(ca.SX(ca.DM(np.sqrt(weights)))), y)
        yw = ca.mtimes(yw, ca.diag(scale))
        info = ca.mtimes(yw.T, yw)
        iu = np.triu_indices(N_PARAMS)
        info_vec = ca.vertcat(*[info[int(i), int(j)] for i, j in zip(*iu)])
        q_lin = q_prev + ca.mtimes(m_lin, ca.vertcat(x[:3] - p_prev, x[3:] - th_prev))
        qd_lin = ca.mtimes(jinv, ca.vertcat(v[:3], omega))
        cons = ca.vertcat(ca.dot(v[:3], v[:3]), ca.dot(a[:3], a[:3]), ca.dot(omega, omega), ca.dot(alpha, alpha),
                          ca.dot(x[3:], x[3:]), x[:3], q_lin, qd_lin)
        self.n_cons_per_sample = int(cons.shape[0])
        # Two functions, so the constraint Jacobian never differentiates the (larger) information part.
        info_sample = ca.Function("info_sample", [x, v, a, scale], [info_vec])
        cons_sample = ca.Function("cons_sample", [x, v, a, lin], [cons])
        info_map = info_sample.map("info_samples", "serial", n, [3], [0])
        cons_map = cons_sample.map(n, "serial")

        # Lifted formulation: the axis values at the grid points are decision variables too, tied to the
        # coefficients by linear equalities. Every nonlinear constraint then touches 18 variables only, so the
        # constraint Jacobian and the KKT system stay sparse (dense rows × 2H·6 columns would dominate the solve).
        coeffs = ca.MX.sym("c", 6, nc)
        states = ca.MX.sym("s", 18, n)
        self.lin = ca.MX.sym("lin", lin.shape[0], n)
        self.scale = ca.MX.sym("scale", N_PARAMS)
        self._phis = (phi_x, phi_v, phi_a)
        xs, vs, as_ = states[0:6, :], states[6:12, :], states[12:18, :]
        info_sum = info_map(xs, vs, as_, self.scale) * scale_info
        cons_all = cons_map(xs, vs, as_, self.lin)
        link = ca.vertcat(xs - ca.mtimes(coeffs, ca.DM(phi_x.T)), vs - ca.mtimes(coeffs, ca.DM(phi_v.T)),
                          as_ - ca.mtimes(coeffs, ca.DM(phi_a.T)))
        # Rebuild the symmetric matrix and take log det by a symbolic Cholesky (SX function called on MX).
        mvec = ca.SX.sym("mvec", len(iu[0]))
        msym = ca.SX.zeros(N_PARAMS, N_PARAMS)
        for k, (i, j) in enumerate(zip(*iu)):
            msym[int(i), int(j)] = mvec[k]
            msym[int(j), int(i)] = mvec[k]
        logdet_fn = ca.Function("logdet", [mvec], [_sx_cholesky_logdet(msym, N_PARAMS)])
        objective = -logdet_fn(info_sum) / N_PARAMS
        rest = ca.mtimes(coeffs, ca.DM(rest_constraint_matrix(period, harmonics).T))
        g = ca.vertcat(ca.vec(rest), ca.vec(link), ca.vec(cons_all))
        self.n_equal = 12 + 18 * n
        self.n_coeffs = 6 * nc
        self.coeffs = coeffs
        self.info_fn = ca.Function("info", [states, self.scale], [info_sum])
        params = ca.vertcat(ca.vec(self.lin), self.scale)
        self.nlp = {"x": ca.vertcat(ca.vec(coeffs), ca.vec(states)), "p": params, "f": objective, "g": g}

    def lift(self, coeffs: NDArray[np.float64]) -> NDArray[np.float64]:
        """Decision vector ``[vec(c); vec(S)]`` for coefficients ``c`` (6, 2H), column-major as CasADi."""
        phi_x, phi_v, phi_a = self._phis
        states = np.vstack([coeffs @ phi_x.T, coeffs @ phi_v.T, coeffs @ phi_a.T])
        return np.concatenate([coeffs.reshape(-1, order="F"), states.reshape(-1, order="F")])

    def states(self, coeffs: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.lift(coeffs)[self.n_coeffs:].reshape(18, -1, order="F")

    def build_solver(self, max_iter: int, tol: float, warm: bool = False) -> ca.Function:
        """IPOPT with a limited-memory Hessian; ``warm``: start from given primal and dual values (re-solves)."""
        opts: dict[str, Any] = {
            "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": max_iter, "ipopt.tol": tol,
            "ipopt.acceptable_tol": 1e-3, "ipopt.acceptable_iter": 5, "ipopt.mu_strategy": "adaptive",
        }
        if warm:
            opts.update({"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-6,
                         "ipopt.warm_start_mult_bound_push": 1e-6, "ipopt.warm_start_slack_bound_push": 1e-6,
                         "ipopt.mu_init": 1e-5})
        return ca.nlpsol("excitation_warm" if warm else "excitation", "ipopt", self.nlp, opts)


def _unpack_upper(vec: NDArray[np.float64]) -> NDArray[np.float64]:
    """Symmetric 16×16 matrix from its row-major upper triangle (``np.triu_indices`` order)."""
    m = np.zeros((N_PARAMS, N_PARAMS))
    iu = np.triu_indices(N_PARAMS)
    m[iu] = vec
    return m + np.triu(m, 1).T


def _linearisation(model: UR10eModel, traj: ExcitationTrajectory, grid: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Columns ``[J⁻¹·blkdiag(1, J_l(θ')), J⁻¹, q', θ', p']`` (column-major matrices) along ``traj`` at ``grid``,
    and the joint path ``q'`` (N, 6)."""
    x = traj.axes(grid)[0]
    samples = traj.sample(grid)
    qs = _joint_path(model, samples.pose, traj.start_q)
    cols = np.zeros((84, grid.size))
    for j in range(grid.size):
        jinv = np.linalg.inv(model.jacobian(qs[j]))
        m_lin = jinv.copy()
        m_lin[:, 3:] = jinv[:, 3:] @ left_jacobian(x[j, 3:])
        cols[0:36, j] = m_lin.reshape(-1, order="F")
        cols[36:72, j] = jinv.reshape(-1, order="F")
        cols[72:78, j] = qs[j]
        cols[78:81, j] = x[j, 3:]
        cols[81:84, j] = x[j, :3]
    return cols, qs


def _bounds(limits: ExcitationLimits, options: DesignOptions, start_pose: NDArray[np.float64],
            qs: NDArray[np.float64], n: int, shrink: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per-sample lower/upper bounds of the constraint vector of :class:`_Problem` (stacked column-major)."""
    s = options.safety * shrink
    big = 1e19
    lo, hi = np.zeros((20, n)), np.zeros((20, n))
    hi[0] = (s * limits.max_speed) ** 2
    hi[1] = (s * limits.max_acceleration) ** 2
    hi[2] = (s * limits.max_angular_speed) ** 2
    hi[3] = (s * limits.max_angular_acceleration) ** 2
    hi[4] = (s * limits.max_rotation) ** 2
    buf = options.workspace_buffer / shrink
    lo[5:8] = (limits.workspace_min - start_pose[:3] + buf)[:, None]
    hi[5:8] = (limits.workspace_max - start_pose[:3] - buf)[:, None]
    lo[8:14] = limits.joint_position_min[:, None] + 0.02
    hi[8:14] = limits.joint_position_max[:, None] - 0.02
    margin = limits.singularity_margin + options.singularity_buffer / shrink
    for row, joint in ((10, 2), (12, 4)):
        lo_s, hi_s = _interval(float(qs[0, joint]), margin)
        lo[row] = np.maximum(lo[row], lo_s)
        hi[row] = np.minimum(hi[row], hi_s)
    lo[14:20] = -s * limits.joint_speed_max[:, None]
    hi[14:20] = s * limits.joint_speed_max[:, None]
    lo[0:5] = -big
    return lo.reshape(-1, order="F"), hi.reshape(-1, order="F")


def _initial_guess(period: float, harmonics: int, limits: ExcitationLimits, seed: int,
                   fill: float, symmetric: bool = True) -> NDArray[np.float64]:
    """Random coefficients with 1/k decay, projected onto the rest constraints and scaled so the peak speeds and
    accelerations reach ``fill`` of their limits (a feasible, full-rank start)."""
    rng = np.random.default_rng(seed)
    k = np.arange(1, harmonics + 1)
    c = rng.standard_normal((6, 2 * harmonics)) / np.concatenate([k, k])[None, :]
    if symmetric:
        c[:, :harmonics] = 0.0
    e = rest_constraint_matrix(period, harmonics)
    proj = np.eye(2 * harmonics) - e.T @ np.linalg.solve(e @ e.T, e)
    c = c @ proj.T
    grid = np.linspace(0.0, period, int(period * 50) + 1)
    phi_x, phi_v, phi_a, _ = fourier_basis(grid, period, harmonics)
    for rows, vmax, amax, xmax in (((0, 1, 2), limits.max_speed, limits.max_acceleration, 0.08),
                                   ((3, 4, 5), limits.max_angular_speed, limits.max_angular_acceleration,
                                    limits.max_rotation)):
        sub = c[list(rows)]
        ratio = max(np.linalg.norm(phi_v @ sub.T, axis=1).max() / vmax,
                    np.linalg.norm(phi_a @ sub.T, axis=1).max() / amax,
                    np.linalg.norm(phi_x @ sub.T, axis=1).max() / xmax)
        c[list(rows)] = sub * (fill / ratio)
    return c


def optimise_excitation(
    duration: float,
    limits: ExcitationLimits,
    force_std: float,
    torque_std: float,
    rate_hz: float = 500.0,
    start_q: ArrayLike = HOME_Q,
    options: DesignOptions = DesignOptions(),
    model: UR10eModel | None = None,
    progress: Callable[[str], None] | None = None,
) -> DesignResult:
    """Optimise a ``duration``-second excitation starting and ending at rest at the flange pose of ``start_q``.

    Criterion: maximise ``log det M`` of the noise-weighted information matrix at ``rate_hz`` (module docstring);
    the grid sum over one period is scaled by ``rate_hz·duration/N_grid`` to the whole design.

    Sequential linearisation: pass 0 linearises the joints at the start pose along the initial guess; each further
    pass re-solves (warm-started) with the robot model linearised along the previous solution. After the last pass
    the design is checked exactly (:func:`check_trajectory`, IK on a dense grid); if it violates anything, one more
    pass with margins tightened is run, up to three times.

    Raises:
        RuntimeError: the solver found no feasible design.
    """
    model = model or UR10eModel()
    q0 = np.asarray(start_q, dtype=float)
    start_pose = model.fk_pose(q0)
    period, periods = _design_period(duration, options)
    h = options.harmonics
    n = max(int(round(period * options.grid_per_second)), 4 * h + 1)
    grid = np.arange(n) * (period / n)  # one period, periodic: t = T is t = 0
    weights = noise_weights(force_std, torque_std)
    scale_info = rate_hz * duration / n
    r_start = rotvec_to_matrix(start_pose[3:])
    t_start = time.perf_counter()
    problem = _Problem(period, h, grid, r_start, weights, scale_info)
    solver = problem.build_solver(options.max_iter, options.tol)
    warm_solver: ca.Function | None = None

    c0 = _initial_guess(period, h, limits, options.seed, options.initial_fill, options.symmetric)
    traj0 = ExcitationTrajectory(start_pose, period, periods, c0, q0)
    lin, qs = _linearisation(model, traj0, grid)
    ones = np.ones(N_PARAMS)
    info0 = _unpack_upper(np.asarray(problem.info_fn(problem.states(c0), ones)).ravel())
    # Parameter scaling for a well-conditioned log det: the initial guess's own diagonal.
    scale = 1.0 / np.sqrt(np.clip(np.diag(info0), 1e-12, None))
    iterations: list[dict[str, Any]] = []
    coeffs = c0
    lbx, ubx = _variable_bounds(problem.n_coeffs + 18 * n, h, options.symmetric)
    shrink = 1.0
    passes = 1 + max(0, options.relinearisations)
    extra = 0
    k = 0
    while True:
        lbg_s, ubg_s = _bounds(limits, options, start_pose, qs, n, shrink)
        lbg = np.concatenate([np.zeros(problem.n_equal), lbg_s])
        ubg = np.concatenate([np.zeros(problem.n_equal), ubg_s])
        p = np.concatenate([lin.reshape(-1, order="F"), scale])
        if k == 0:
            sol = resurface(solver, x0=problem.lift(coeffs), p=p, lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx)
            stats = solver.stats()
        else:
            # Re-solve from the previous solution and its multipliers: only the linearisation moved.
            warm_solver = warm_solver or problem.build_solver(options.max_iter, options.tol, warm=True)
            sol = resurface(warm_solver, x0=problem.lift(coeffs), p=p, lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx,
                              lam_x0=sol["lam_x"], lam_g0=sol["lam_g"])
            stats = warm_solver.stats()
        coeffs = _at_rest(np.asarray(sol["x"]).ravel()[:problem.n_coeffs].reshape(6, 2 * h, order="F"), period)
        traj = ExcitationTrajectory(start_pose, period, periods, coeffs, q0)
        iterations.append({"pass": k, "status": stats.get("return_status"), "iterations": stats.get("iter_count"),
                           "objective": float(sol["f"]), "time_s": time.perf_counter() - t_start})
        if progress:
            progress(f"pass {k}: {stats.get('return_status')}, {stats.get('iter_count')} iterations, "
                     f"log det {-float(sol['f']) * N_PARAMS:.2f}")
        k += 1
        try:
            lin, qs = _linearisation(model, traj, grid)
        except IKError as exc:
            raise RuntimeError(f"optimised excitation leaves the reachable workspace: {exc}") from None
        if k < passes:
            continue
        violations = check_trajectory(traj, limits, model, rate_hz=min(rate_hz, 250.0))
        if not violations:
            break
        extra += 1
        if extra > 3:
            raise RuntimeError("excitation design violates limits after re-linearisation: " + "; ".join(violations[:3]))
        shrink *= 0.97
        if progress:
            progress(f"tightening margins: {violations[0]}")
    return _design_result(traj, traj0, time.perf_counter() - t_start, force_std, torque_std, rate_hz, options.seed,
                          iterations)


def _design_period(duration: float, options: DesignOptions) -> tuple[float, int]:
    """The period (s) and how many of them fill ``duration``: the default, or the given period rounded so a whole
    number of them fits."""
    if options.period is None:
        return _default_period(duration)
    periods = max(1, int(round(duration / float(options.period))))
    return duration / periods, periods


def _variable_bounds(size: int, h: int, symmetric: bool) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bounds of the NLP's variables: free, except in a time-symmetric design, whose sine coefficients a_k are
    fixed at 0 (module docstring, "Latency"); IPOPT removes fixed variables from the problem."""
    lbx, ubx = np.full(size, -np.inf), np.full(size, np.inf)
    if symmetric:
        a_index = np.zeros((6, 2 * h), dtype=bool)
        a_index[:, :h] = True
        fixed = np.flatnonzero(a_index.reshape(-1, order="F"))
        lbx[fixed] = 0.0
        ubx[fixed] = 0.0
    return lbx, ubx


def _at_rest(coeffs: NDArray[np.float64], period: float) -> NDArray[np.float64]:
    """The coefficients projected onto the rest equalities exactly (removes the solver's ~tol residual)."""
    e = rest_constraint_matrix(period, coeffs.shape[1] // 2)
    return coeffs - (coeffs @ e.T) @ np.linalg.solve(e @ e.T, e)


def _design_result(traj: ExcitationTrajectory, traj0: ExcitationTrajectory, solve_time: float, force_std: float,
                   torque_std: float, rate_hz: float, seed: int, iterations: list[dict[str, Any]]) -> DesignResult:
    """The design with its information matrix, the initial guess's, and the metadata its file carries."""
    info = design_information(traj, force_std, torque_std, rate_hz)
    info_init = design_information(traj0, force_std, torque_std, rate_hz)
    metadata = {
        "criterion": "max log det of the noise-weighted information matrix (10 inertial + 6 bias parameters)",
        "force_std_N": force_std, "torque_std_Nm": torque_std, "rate_hz": rate_hz,
        "log_det": log_det(info), "log_det_initial": log_det(info_init), "solve_time_s": solve_time,
        "seed": seed, "harmonics": traj.harmonics,
        "predicted_std": {name: float(s) for name, s in zip(PARAMETER_NAMES, predicted_std(info))},
    }
    final = ExcitationTrajectory(traj.start_pose, traj.period, traj.periods, traj.coefficients, traj.start_q, metadata)
    return DesignResult(final, info, info_init, log_det(info), log_det(info_init), solve_time, rate_hz,
                        force_std, torque_std, iterations)


def design_information(traj: ExcitationTrajectory, force_std: float, torque_std: float,
                       rate_hz: float = 500.0) -> NDArray[np.float64]:
    """Information matrix of ``traj`` sampled at ``rate_hz`` over its whole duration (exact kinematics)."""
    n = int(round(traj.duration * rate_hz))
    t = np.arange(n) / rate_hz
    samples = traj.sample(t)
    return trajectory_information(samples, force_std, torque_std, traj.rotations(t))


# ================================================================================================ checks


def check_trajectory(traj: ExcitationTrajectory, limits: ExcitationLimits, model: UR10eModel | None = None,
                     rate_hz: float = 500.0) -> list[str]:
    """Exact check on a dense grid (``rate_hz``): every bound of the design, joints through IK. Returns the
    violations as messages (empty when the trajectory is fine)."""
    model = model or UR10eModel()
    n = int(round(traj.duration * rate_hz)) + 1
    t = np.linspace(0.0, traj.duration, n)
    s = traj.sample(t)
    out: list[str] = []

    def worst(values: NDArray[np.float64], bound: float, what: str, unit: str) -> None:
        j = int(np.argmax(values))
        if values[j] > bound * (1 + 1e-9):
            out.append(f"{what} {values[j]:.4g} {unit} > {bound:.4g} {unit} at t = {t[j]:.3f} s")

    worst(np.linalg.norm(s.twist[:, :3], axis=1), limits.max_speed, "TCP speed", "m/s")
    worst(np.linalg.norm(s.accel[:, :3], axis=1), limits.max_acceleration, "TCP acceleration", "m/s²")
    worst(np.linalg.norm(s.twist[:, 3:], axis=1), limits.max_angular_speed, "TCP angular speed", "rad/s")
    worst(np.linalg.norm(s.accel[:, 3:], axis=1), limits.max_angular_acceleration, "TCP angular acceleration", "rad/s²")
    for i, axis in enumerate("xyz"):
        worst(s.pose[:, i] - limits.workspace_max[i], 0.0, f"workspace {axis} above max by", "m")
        worst(limits.workspace_min[i] - s.pose[:, i], 0.0, f"workspace {axis} below min by", "m")
    try:
        qs = _joint_path(model, s.pose, traj.start_q)
    except IKError as exc:
        return out + [f"IK: {exc}"]
    for i in range(6):
        worst(qs[:, i] - limits.joint_position_max[i], 0.0, f"joint {i + 1} above its max by", "rad")
        worst(limits.joint_position_min[i] - qs[:, i], 0.0, f"joint {i + 1} below its min by", "rad")
    qd = np.stack([np.linalg.solve(model.jacobian(q), tw) for q, tw in zip(qs, s.twist)])
    for i in range(6):
        worst(np.abs(qd[:, i]), float(limits.joint_speed_max[i]), f"joint {i + 1} speed", "rad/s")
    elbow = np.array([UR10eModel.elbow_margin(q) for q in qs])
    wrist = np.array([UR10eModel.wrist_margin(q) for q in qs])
    worst(limits.singularity_margin - elbow, 0.0, "elbow q3 inside the singularity margin by", "rad")
    worst(limits.singularity_margin - wrist, 0.0, "wrist q5 inside the singularity margin by", "rad")
    return out
