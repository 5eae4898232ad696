# Over 500 lines on purpose: one analysis (the paper's coast validation, Sections 3-4) whose sections share the log
# accessors, result types and Eq. 17 helpers; figures and the report already live beside it.
"""Coast-phase validation of the free-floating emulation (paper Sections 3 and 4). Pure analysis: no I/O.

Input is a log read by :func:`control.logs.read_log` (or anything with the same ``time`` / ``has`` / ``vector`` /
``scalar`` methods) and the payload and controller parameters that produced it (from the log's sidecar).
Every section is computed from whatever the log carries; a section that cannot be computed is ``None`` and a note
says why (:attr:`ValidationResult.notes`).

What is computed (SI inside, mm, mm/s and degrees only in the result fields that say so):

* **Coasts** (Section 3): :func:`trajectories.numerics.coasts.coast_segments` on ``force_counter`` with ``N_conf`` at the log rate,
  at least ``min_coast_s`` (1 s) long.
* **Simulation A** (controller replica): the logged ``wrench_filtered`` and ``brake_factor`` replayed through the
  controller's own :class:`control.law.body.FloatingBodyModel` from the sidecar's ``initial_pose``; position RMS
  against the logged ``model_pose`` (mm). A faithful log and a deterministic controller give exactly 0.0.
* **Simulation B** (coast-reset rigid body): at coast entry row ``s`` the same model class is reset to the robot's
  actual pose, velocity ``v0`` and angular velocity ``ω0`` and stepped with zero wrench and ``β = 1``, i.e. Eqs. 10,
  11, 14, 15 with ``F = τ = 0``: ``v_{k+1} = (v_k − b_t·v_k·dt/m)·λ_t``.
* **Eq. 17** (closed form), taken with the discrete damping factor as in the controller's own tests:
  ``s_k = s0 · λ_t^k · (1 − b_t·dt/m)^k`` after ``k = f_c·t`` steps, which is the exact solution of Eqs. 10–11 with
  ``F = 0`` (``v_{k+1} = v_k·(1 − b_t·dt/m)·λ_t``), so Simulation B must coincide with it to rounding
  (``analytic_vs_sim_b_max_mm_s``). The paper's continuous form ``s0 · λ_t^(f_c·t) · exp(−b_t·t/m)`` differs from
  both by the Euler step alone, a relative ``k·(b_t·dt/m)²/2`` after ``k`` steps (≈ 0.07 mm/s at most for a
  120 mm/s coast at 125 Hz); it is reported apart (``continuous_vs_sim_b_max_mm_s``).
* **Per coast** (Tables 2–3): dominant world axis of ``v0``, ``‖v0‖``, duration, speed RMS error
  ``sqrt(mean((‖v_robot‖ − ‖v_B‖)²))``, Pearson correlation of the two speed profiles, mean ``‖F‖`` and ``‖τ‖`` of
  ``wrench_unbiased`` during the coast, ``v0`` in ``{T}`` (``R(s)ᵀ v0``).
* **Rotation** (Figs. 7–8): ``θ(t) = log(R(t)·R(0)ᵀ)`` of the robot (``actual_TCP_pose``) and of the model
  (``model_pose``), world axes, per-axis absolute error, RMS per axis and total RMS ``sqrt(mean over axes of RMS²)``;
  robot angular velocity ``ω_k = log(R_{k+1}·R_{k−1}ᵀ)/(t_{k+1} − t_{k−1})`` smoothed by a centred 200 ms moving
  average, against ``model_angular_velocity``.
* **Servo tracking** (Table 4): commanded (``target_TCP_pose``, else ``model_pose``) against actual pose: position
  error ``‖p_cmd − p_act‖`` and rotation error ``‖log(R_cmd·R_actᵀ)‖``, RMS and peak.
* **Brake activations**: number of episodes with ``brake_factor < 1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Protocol, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.numerics.coasts import CoastSegment, coast_segments
from control.analysis.paper_convention import RotationConventions, mean_torque_about_com, rotation_conventions
from control.config import ControllerParams
from control.logs import LogLike, optional_vector
from control.payload import InertialParams
from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix, rotvec_to_matrix_batch, world_to_tcp
from trajectories.numerics.derivatives import angular_velocity_from_rotations, central_derivative

if TYPE_CHECKING:
    from control.analysis.wrench_estimate import EstimateInputs

AXES = ("X", "Y", "Z")
MOVING_AVERAGE_S = 0.2
"""Window of the moving average on the differentiated orientation (s), as in the paper's Fig. 8."""


class BodyModel(Protocol):
    """The controller's rigid-body model (:class:`control.law.body.FloatingBodyModel`)."""

    @property
    def velocity(self) -> Any: ...

    @property
    def angular_velocity(self) -> Any: ...

    def set_velocity(self, velocity: Sequence[float], angular_velocity: Sequence[float]) -> None: ...

    def step(self, wrench_filtered: ArrayLike, brake_factor: float) -> Any: ...

    def pose(self) -> Any: ...


ModelFactory = Callable[[InertialParams, ControllerParams, NDArray[np.float64]], BodyModel]
Replayer = Callable[..., tuple[Any, Any, Any]]


# ----------------------------------------------------------------------------------------------- result types


@dataclass
class CoastResult:
    """One coast (Table 2 and 3 row) and the series its figures need. Units in the field names."""

    index: int
    start_row: int
    stop_row: int
    start_s: float
    duration_s: float
    axis: str  # dominant world axis of v0
    v0_mm_s: float
    v0_world_mm_s: NDArray[np.float64]
    v0_tcp_mm_s: NDArray[np.float64]
    speed_rms_mm_s: float
    correlation: float
    residual_force_n: float | None
    residual_torque_nm: float | None
    replica_rms_mm: float | None
    analytic_vs_sim_b_max_mm_s: float
    continuous_vs_sim_b_max_mm_s: float  # the paper's continuous Eq. 17 against Sim. B (Euler-step gap)
    # series over the coast rows, t = 0 at coast entry
    t_s: NDArray[np.float64] = field(repr=False)
    robot_velocity: NDArray[np.float64] = field(repr=False)  # (n, 3) m/s, world
    sim_b_velocity: NDArray[np.float64] = field(repr=False)  # (n, 3) m/s, world
    eq17_speed: NDArray[np.float64] = field(repr=False)  # (n,) m/s
    residual_wrench: NDArray[np.float64] | None = field(default=None, repr=False)  # (n, 6) N, N·m, world
    residual_force_mean_n: float | None = None  # ‖mean F‖ over the coast (N): the systematic part, noise averaged out
    correction: dict[str, Any] | None = None  # the residuals without and with the sensor correction
    residual_torque_com_nm: float | None = None  # mean ‖τ_CoM‖ (Eq. 13, configured CoM), control.analysis.paper_convention

    @property
    def robot_speed(self) -> NDArray[np.float64]:
        """‖v_robot‖ (m/s)."""
        return np.linalg.norm(self.robot_velocity, axis=1)

    @property
    def sim_b_speed(self) -> NDArray[np.float64]:
        """‖v_B‖ (m/s)."""
        return np.linalg.norm(self.sim_b_velocity, axis=1)


@dataclass
class ReplicaResult:
    """Simulation A over the whole log: the controller model replayed from the logged filtered wrench."""

    rms_mm: float  # position RMS against model_pose over all rows
    max_rotation_deg: float  # largest orientation difference against model_pose
    poses: NDArray[np.float64] = field(repr=False)  # (N, 6) replayed poses
    velocities: NDArray[np.float64] = field(repr=False)  # (N, 3) m/s


@dataclass
class RotationResult:
    """Per-axis rotation from the start orientation (world axes) of robot and model (Figs. 7–8)."""

    robot_deg: NDArray[np.float64] = field(repr=False)  # (N, 3)
    model_deg: NDArray[np.float64] = field(repr=False)  # (N, 3)
    error_deg: NDArray[np.float64] = field(repr=False)  # (N, 3) |robot − model|
    rms_deg: NDArray[np.float64]  # (3,) RMS of the per-axis error
    total_rms_deg: float  # sqrt(mean of rms_deg²)
    robot_omega_deg_s: NDArray[np.float64] = field(repr=False)  # (N, 3) differentiated + 200 ms moving average
    model_omega_deg_s: NDArray[np.float64] | None = field(default=None, repr=False)  # (N, 3)
    omega_rms_deg_s: NDArray[np.float64] | None = None  # (3,)
    conventions: RotationConventions | None = None  # geodesic and paper-convention errors (paper_convention.py)


@dataclass
class TrackingResult:
    """Servo tracking (Table 4): commanded against actual pose."""

    source: str  # the commanded column used
    pos_rms_mm: float
    pos_peak_mm: float
    rot_rms_deg: float
    rot_peak_deg: float
    pos_error_mm: NDArray[np.float64] = field(repr=False)  # (N, 3) p_cmd − p_act
    rot_error_deg: NDArray[np.float64] = field(repr=False)  # (N, 3) world rotation vector cmd·actᵀ


@dataclass
class ValidationResult:
    """Everything ``control validate`` reports; ``None`` for a section the log cannot support (see ``notes``)."""

    rate_hz: float
    params: ControllerParams
    coasts: list[CoastResult]
    short_coasts: list[CoastSegment]
    replica: ReplicaResult | None
    rotation: RotationResult | None
    tracking: TrackingResult | None
    brake_activations: int | None
    notes: list[str] = field(default_factory=list)
    push_phase: dict[str, Any] | None = None  # control.analysis.push_fidelity.push_phase_section (JSON key push_phase)
    # model_pose (what servoL was sent) against actual_TCP_pose, when target_TCP_pose is the Table 4 reference:
    # the whole servo lag, not only the UR's internal tracking.
    command_tracking: TrackingResult | None = None


# ------------------------------------------------------------------------------------------- small helpers


def _default_model_factory() -> ModelFactory:
    from control.law.body import FloatingBodyModel  # late: the controller module is only needed here

    return FloatingBodyModel  # type: ignore[return-value]


def _default_replayer() -> Replayer:
    from control.law.controller import replay_model

    return replay_model




def _scalar(log: LogLike, name: str) -> NDArray[np.float64] | None:
    if not log.has(name):
        return None
    try:
        return np.asarray(log.scalar(name), dtype=float)
    except ValueError:
        return None


def rms(x: ArrayLike) -> float:
    """Root mean square over the finite entries of ``x`` (``nan`` when there are none)."""
    a = np.asarray(x, dtype=float).ravel()
    a = a[np.isfinite(a)]
    return float(math.sqrt(np.mean(a * a))) if a.size else float("nan")


def pearson(a: ArrayLike, b: ArrayLike) -> float:
    """Pearson correlation ``cov(a, b)/(σ_a σ_b)`` over rows where both are finite (``nan`` if a profile is flat)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.any():
        return float("nan")
    x, y = x[ok] - x[ok].mean(), y[ok] - y[ok].mean()
    den = math.sqrt(float(x @ x) * float(y @ y))
    return float(x @ y) / den if den > 0.0 else float("nan")


def moving_average(x: ArrayLike, window: int) -> NDArray[np.float64]:
    """Centred moving average over ``window`` samples along axis 0; the window shrinks at the ends (no zero padding)."""
    a = np.asarray(x, dtype=float)
    if window <= 1 or len(a) == 0:
        return a.copy()
    a2 = a.reshape(len(a), -1)
    kernel = np.ones(window)
    good = np.isfinite(a2)
    filled = np.where(good, a2, 0.0)
    out = np.empty_like(filled)
    for j in range(a2.shape[1]):
        s = np.convolve(filled[:, j], kernel, mode="same")
        c = np.convolve(good[:, j].astype(float), kernel, mode="same")
        out[:, j] = np.where(c > 0, s / np.maximum(c, 1.0), np.nan)
    return out.reshape(a.shape)


def rotation_from_start(poses: NDArray[np.float64]) -> NDArray[np.float64]:
    """``log(R(t)·R(0)ᵀ)`` per row (rad, world axes): the rotation since the first finite row."""
    n = len(poses)
    out = np.full((n, 3), np.nan)
    finite = np.flatnonzero(np.all(np.isfinite(poses[:, 3:]), axis=1))
    if finite.size == 0:
        return out
    r0t = rotvec_to_matrix(poses[finite[0], 3:]).T
    for i in finite:
        out[i] = matrix_to_rotvec(rotvec_to_matrix(poses[i, 3:]) @ r0t)
    return out


def eq17_speed(s0: float, steps: ArrayLike, params: ControllerParams, mass: float) -> NDArray[np.float64]:
    """Eq. 17 with the discrete damping factor: ``s_k = s0 · λ_t^k · (1 − b_t·dt/m)^k`` (m/s) after ``k`` steps.

    The exact solution of Eqs. 10–11 with zero force (``v_{k+1} = (v_k − b_t·v_k·dt/m)·λ_t``); ``k = f_c·t``.
    """
    k = np.asarray(steps, dtype=float)
    return s0 * (params.translational_decay * (1.0 - params.translational_damping * params.dt / mass)) ** k


def eq17_continuous_speed(s0: float, steps: ArrayLike, params: ControllerParams, mass: float) -> NDArray[np.float64]:
    """Eq. 17 as printed: ``s(t) = s0 · λ_t^(f_c·t) · exp(−b_t·t/m)`` at ``t = k/f_c`` (m/s)."""
    k = np.asarray(steps, dtype=float)
    return s0 * params.translational_decay ** k * np.exp(-params.translational_damping * k * params.dt / mass)


def brake_episodes(brake: ArrayLike) -> int:
    """Number of runs of consecutive rows with ``β < 1`` (NaN rows count as not braking)."""
    b = np.asarray(brake, dtype=float)
    on = np.isfinite(b) & (b < 1.0)
    if on.size == 0:
        return 0
    return int(on[0]) + int(np.count_nonzero(on[1:] & ~on[:-1]))


# ------------------------------------------------------------------------------------------------ sections


def _robot_twist(log: LogLike, notes: list[str]) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """Robot linear and angular velocity (world, m/s and rad/s): ``actual_TCP_speed``, else differentiated pose."""
    speed = optional_vector(log, "actual_TCP_speed", 6)
    pose = optional_vector(log, "actual_TCP_pose", 6)
    if speed is not None:
        return speed[:, :3], speed[:, 3:]
    if pose is not None:
        notes.append("no actual_TCP_speed: robot velocity differentiated from actual_TCP_pose")
        return (central_derivative(pose[:, :3], log.time),
                angular_velocity_from_rotations(rotvec_to_matrix_batch(pose[:, 3:]), log.time))
    return None, None


def simulate_coast(model_factory: ModelFactory, payload: InertialParams, params: ControllerParams,
                   pose0: ArrayLike, v0: ArrayLike, omega0: ArrayLike, steps: int | ArrayLike
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Simulation B: the controller's body model reset to ``(pose0, v0, ω0)`` and stepped with zero wrench, β = 1.

    ``steps``: an int ``n`` samples the state after ``0, 1, …, n − 1`` steps; an increasing array of step counts
    (a log's rows after late periods: :func:`coast_step_counts`) samples it after each of those.
    Returns the velocity and angular velocity at each sample (``(len, 3)`` each, m/s and rad/s, world).
    """
    counts = np.arange(int(steps)) if np.ndim(steps) == 0 else np.asarray(steps, dtype=int)
    if len(counts) and (counts[0] < 0 or np.any(np.diff(counts) < 0)):
        raise ValueError("simulate_coast: step counts must be non-negative and non-decreasing")
    model = model_factory(payload, params, np.asarray(pose0, dtype=float))
    _set_twist(model, np.asarray(v0, dtype=float), np.asarray(omega0, dtype=float))
    v = np.empty((len(counts), 3))
    w = np.empty((len(counts), 3))
    zero = np.zeros(6)
    done = 0
    for i, k in enumerate(counts.tolist()):
        while done < k:
            model.step(zero, 1.0)
            done += 1
        v[i] = np.asarray(model.velocity, dtype=float)
        w[i] = np.asarray(model.angular_velocity, dtype=float)
    return v, w


def coast_step_counts(periods: NDArray[np.float64] | None, start: int, stop: int) -> NDArray[np.int64]:
    """Controller steps from a coast's entry row ``start`` to each of its rows: ``0, 1, 2, …`` for an on-time log,
    the running sum of ``model_periods`` after the entry row when late periods were caught up (the body's time)."""
    if periods is None:
        return np.arange(stop - start)
    return np.concatenate([[0], np.cumsum(np.asarray(periods[start + 1:stop], dtype=int))])


def _set_twist(model: BodyModel, v: NDArray[np.float64], w: NDArray[np.float64]) -> None:
    """Give the model its coast-entry velocity and angular velocity (world, m/s, rad/s)."""
    model.set_velocity(v.tolist(), w.tolist())


def simulation_a(replayer: Replayer, payload: InertialParams, params: ControllerParams, pose0: ArrayLike,
                 wrench_filtered: NDArray[np.float64], brake: NDArray[np.float64],
                 model_pose: NDArray[np.float64]) -> ReplicaResult:
    """Simulation A: replay the logged filtered wrench and brake through the controller model; compare poses."""
    poses, velocities, _ = replayer(payload, params, np.asarray(pose0, dtype=float), wrench_filtered, brake)
    return replica_against(poses, velocities, model_pose)


def replica_against(poses: ArrayLike, velocities: ArrayLike, model_pose: NDArray[np.float64]) -> ReplicaResult:
    """A replay's poses and velocities held against the logged ``model_pose`` (Simulation A's figures)."""
    poses = np.asarray(poses, dtype=float).reshape(len(model_pose), 6)
    dpos = np.linalg.norm(poses[:, :3] - model_pose[:, :3], axis=1)
    drot = np.array([np.linalg.norm(matrix_to_rotvec(rotvec_to_matrix(a) @ rotvec_to_matrix(b).T))
                     for a, b in zip(poses[:, 3:], model_pose[:, 3:])])
    return ReplicaResult(rms_mm=rms(dpos) * 1e3, max_rotation_deg=float(np.degrees(np.nanmax(drot))) if len(drot) else 0.0,
                         poses=poses, velocities=np.asarray(velocities, dtype=float).reshape(len(model_pose), 3))


def _simulation_a_pipeline(log: LogLike, pipeline_replayer: Callable[..., list[Any]] | None,
                           payload: InertialParams, params: ControllerParams, pose0: ArrayLike,
                           bias: ArrayLike | None, periods: NDArray[np.float64], model_pose: NDArray[np.float64],
                           notes: list[str]) -> ReplicaResult | None:
    """Simulation A of a log with caught-up late periods: the whole controller replayed from the raw wrench and
    joints (the filtered wrench of the periods run in between is not logged, so the model alone cannot be)."""
    raw = [optional_vector(log, "actual_TCP_force", 6), optional_vector(log, "actual_q", 6), optional_vector(log, "actual_qd", 6)]
    if bias is None or any(a is None for a in raw):
        notes.append("Simulation A skipped: a log with caught-up late periods is replayed from actual_TCP_force, "
                     "actual_q, actual_qd and the sidecar's bias, and one of them is missing")
        return None
    if pipeline_replayer is None:
        from control.law.controller import replay_controller as pipeline_replayer  # late, as the default replayer
    results = pipeline_replayer(payload, params, np.asarray(pose0, dtype=float), np.asarray(bias, dtype=float),
                                raw[0], raw[1], raw[2], periods)
    notes.append("Simulation A replayed the whole pipeline from the raw columns (late periods were caught up)")
    return replica_against([r.pose for r in results], [r.velocity for r in results], model_pose)


def rotation_section(time_s: NDArray[np.float64], actual_pose: NDArray[np.float64], model_pose: NDArray[np.float64],
                     model_omega: NDArray[np.float64] | None, rate_hz: float) -> RotationResult:
    """Per-axis rotation since the start (robot vs model, world axes) and the angular velocities (Figs. 7–8)."""
    robot = np.degrees(rotation_from_start(actual_pose))
    model = np.degrees(rotation_from_start(model_pose))
    err = np.abs(robot - model)
    per_axis = np.array([rms(err[:, j]) for j in range(3)])
    total = float(math.sqrt(np.mean(per_axis ** 2)))
    window = max(1, int(round(MOVING_AVERAGE_S * rate_hz)))
    omega_rad = angular_velocity_from_rotations(rotvec_to_matrix_batch(actual_pose[:, 3:]), time_s)
    omega = np.degrees(moving_average(omega_rad, window))
    model_w = None if model_omega is None else np.degrees(model_omega)
    w_rms = None if model_w is None else np.array([rms(omega[:, j] - model_w[:, j]) for j in range(3)])
    return RotationResult(robot, model, err, per_axis, total, omega, model_w, w_rms)


def tracking_section(commanded: NDArray[np.float64], actual: NDArray[np.float64], source: str) -> TrackingResult:
    """Servo tracking: position error ``p_cmd − p_act`` (mm) and rotation error ``log(R_cmd·R_actᵀ)`` (°)."""
    n = len(actual)
    ok = np.all(np.isfinite(commanded), axis=1) & np.all(np.isfinite(actual), axis=1)
    pos = np.full((n, 3), np.nan)
    rot = np.full((n, 3), np.nan)
    pos[ok] = (commanded[ok, :3] - actual[ok, :3]) * 1e3
    for i in np.flatnonzero(ok):
        rot[i] = np.degrees(matrix_to_rotvec(rotvec_to_matrix(commanded[i, 3:]) @ rotvec_to_matrix(actual[i, 3:]).T))
    pn = np.linalg.norm(pos, axis=1)
    rn = np.linalg.norm(rot, axis=1)
    peak = (lambda a: float(np.nanmax(a)) if np.any(np.isfinite(a)) else float("nan"))
    return TrackingResult(source, rms(pn), peak(pn), rms(rn), peak(rn), pos, rot)


# ---------------------------------------------------------------------------------------------------- entry


@dataclass
class _Columns:
    """The log's columns the sections read, each ``None`` where the log lacks it (SI units, world frame)."""

    t: NDArray[np.float64]
    actual: NDArray[np.float64] | None
    model_pose: NDArray[np.float64] | None
    wrench_filtered: NDArray[np.float64] | None
    brake: NDArray[np.float64] | None
    unbiased: NDArray[np.float64] | None
    counter: NDArray[np.float64] | None
    periods: NDArray[np.float64] | None
    """``model_periods`` where some sample caught up late periods (> 1), else ``None`` (one step a row)."""
    target: NDArray[np.float64] | None
    v_robot: NDArray[np.float64] | None
    w_robot: NDArray[np.float64] | None


def _read_columns(log: LogLike, notes: list[str]) -> _Columns:
    periods = _scalar(log, "model_periods")
    caught_up = periods is not None and bool(np.any(periods > 1))
    if periods is not None and not caught_up:
        periods = None  # every sample stood for one period: the row index is the step count
    if periods is not None:
        notes.append(f"{int(np.sum(periods - 1))} late periods were caught up in {int(np.sum(periods > 1))} samples "
                     "(model_periods > 1): Simulations A and B count steps on the robot's clock")
    v_robot, w_robot = _robot_twist(log, notes)
    return _Columns(np.asarray(log.time, dtype=float), optional_vector(log, "actual_TCP_pose", 6), optional_vector(log, "model_pose", 6),
                    optional_vector(log, "wrench_filtered", 6), _scalar(log, "brake_factor"), optional_vector(log, "wrench_unbiased", 6),
                    _scalar(log, "force_counter"), periods, optional_vector(log, "target_TCP_pose", 6), v_robot, w_robot)


def _replica_section(log: LogLike, c: _Columns, payload: InertialParams, p: ControllerParams,
                     initial_pose: ArrayLike | None, bias: ArrayLike | None, replayer: Replayer | None,
                     pipeline_replayer: Callable[..., list[Any]] | None, notes: list[str]) -> ReplicaResult | None:
    """Simulation A: the logged filtered wrench (or, with caught-up periods, the raw columns) replayed."""
    missing = [n for n, a in (("wrench_filtered", c.wrench_filtered), ("model_pose", c.model_pose)) if a is None]
    if missing:
        notes.append(f"Simulation A (controller replica) skipped: the log has no {', '.join(missing)} columns")
        return None
    if initial_pose is None:
        notes.append("Simulation A (controller replica) skipped: the sidecar has no initial_pose")
        return None
    if c.brake is None:
        notes.append("no brake_factor column: Simulation A assumes β = 1")
    b = np.ones(len(c.t)) if c.brake is None else c.brake
    try:
        if c.periods is not None:
            return _simulation_a_pipeline(log, pipeline_replayer, payload, p, initial_pose, bias, c.periods,
                                          c.model_pose, notes)  # type: ignore[arg-type]
        return simulation_a(replayer or _default_replayer(), payload, p, np.asarray(initial_pose, dtype=float),
                            c.wrench_filtered, b, c.model_pose)  # type: ignore[arg-type]
    except ImportError as exc:
        notes.append(f"Simulation A skipped: the controller model is not available ({exc})")
    except (ValueError, ArithmeticError) as exc:  # e.g. a non-finite logged wrench the model refuses
        notes.append(f"Simulation A could not replay this log: {exc}")
    return None


def _coasts_section(c: _Columns, p: ControllerParams, payload: InertialParams, min_coast_s: float,
                    model_factory: ModelFactory | None, replica: ReplicaResult | None,
                    correction_delta: NDArray[np.float64] | None,
                    notes: list[str]) -> tuple[list[CoastResult], list[CoastSegment]]:
    """Simulation B and Eq. 17 on every coast of at least ``min_coast_s``; the shorter coasts apart."""
    coasts: list[CoastResult] = []
    if c.counter is None:
        notes.append("no coast analysis: the log has no force_counter column (a `control run` log carries it)")
        return coasts, []
    if c.v_robot is None:
        notes.append("no coast analysis: the log has neither actual_TCP_speed nor actual_TCP_pose")
        return coasts, []
    segments, short = coast_segments(c.t, c.counter, p.confirmation_steps, min_coast_s)
    for seg in short:
        notes.append(f"a coast at t = {seg.start_s:.3f} s lasted {seg.duration_s:.3f} s < {min_coast_s:g} s: "
                     "left out (a brief contact interruption)")
    if not segments:
        notes.append("no coast found: the force confirmation counter never left saturation for "
                     f"≥ {min_coast_s:g} s (was the mock-up pushed and released?)")
        return coasts, short
    try:
        factory = model_factory or _default_model_factory()
    except ImportError as exc:
        notes.append(f"Simulation B skipped: the controller model is not available ({exc})")
        return coasts, short
    for i, seg in enumerate(segments):
        try:
            coasts.append(_coast(i, seg, c.t, p, payload, factory, c.actual, c.v_robot, c.w_robot, c.unbiased,
                                 replica, c.model_pose, notes, c.periods, correction_delta))
        except (ValueError, ArithmeticError) as exc:
            notes.append(f"coast at t = {seg.start_s:.2f} s could not be analysed: {exc}")
    if coasts and c.unbiased is None:
        notes.append("no wrench_unbiased column: residual force and torque not computed")
    return coasts, short


def _rotation_of(log: LogLike, c: _Columns, rate_hz: float, notes: list[str]) -> RotationResult | None:
    if c.actual is None or c.model_pose is None:
        notes.append("rotation section skipped: it needs actual_TCP_pose and model_pose")
        return None
    model_omega = optional_vector(log, "model_angular_velocity", 3)
    rotation = rotation_section(c.t, c.actual, c.model_pose, model_omega, rate_hz)
    if model_omega is not None:
        rotation.conventions = rotation_conventions(c.t, c.actual, c.model_pose, model_omega)
    else:
        notes.append("no model_angular_velocity column: the paper-convention rotation error not computed")
    return rotation


def _tracking_of(c: _Columns, notes: list[str]) -> tuple[TrackingResult | None, TrackingResult | None]:
    """Servo tracking of the commanded pose, and (with a ``target_TCP_pose``) of the model pose apart."""
    commanded, source = (c.target, "target_TCP_pose") if c.target is not None else (c.model_pose, "model_pose")
    tracking: TrackingResult | None = None
    if c.actual is None or commanded is None:
        notes.append("servo tracking skipped: it needs actual_TCP_pose and target_TCP_pose (or model_pose)")
    else:
        tracking = tracking_section(commanded, c.actual, source)
    command_tracking = None
    if c.actual is not None and c.target is not None and c.model_pose is not None:
        command_tracking = tracking_section(c.model_pose, c.actual, "model_pose")
    return tracking, command_tracking


def _push_phase_of(log: LogLike, payload: InertialParams, p: ControllerParams, bias: ArrayLike | None,
                   estimate: EstimateInputs | None) -> dict[str, Any]:
    """The push phase (docs/how-it-works/push-phase.md): against the estimated external wrench, and the
    simulator's ground truth when the log has it."""
    from control.analysis.push_estimate import push_phase as push_phase_of
    from control.analysis.wrench_estimate import EstimateInputs

    if estimate is None:
        estimate = EstimateInputs(payload, bias=None if bias is None else np.asarray(bias, dtype=float))
    try:
        return push_phase_of(log, payload, p, estimate)
    except (ValueError, ArithmeticError) as exc:
        return {"available": False, "reason": f"could not be computed: {exc}", "pushes": []}


def validate(
    log: LogLike,
    payload: InertialParams,
    params: ControllerParams,
    initial_pose: ArrayLike | None = None,
    rate_hz: float | None = None,
    min_coast_s: float = 1.0,
    model_factory: ModelFactory | None = None,
    replayer: Replayer | None = None,
    bias: ArrayLike | None = None,
    pipeline_replayer: Callable[..., list[Any]] | None = None,
    estimate: EstimateInputs | None = None,
) -> ValidationResult:
    """Validate one controller log (see the module docstring for every quantity).

    Args:
        log: the log's columns (:class:`control.logs.LogData`).
        payload: the mock-up parameters the controller used (the sidecar's ``config.payload``).
        params: the controller parameters (the sidecar's ``config.controller``, per-step values at ``params.rate_hz``).
        initial_pose: the model's pose before its first step (sidecar ``initial_pose``); without it no Simulation A.
        rate_hz: the log's control rate (Hz); default the median of the timestamps. ``params`` is rescaled to it
            (:meth:`ControllerParams.at_rate`) when it holds at another rate.
        min_coast_s: shortest coast kept (s); shorter ones are listed in ``short_coasts``.
        model_factory, replayer: the controller model and its replay helper (default: :mod:`control.law.controller`).
        bias: the run's static bias (sidecar ``bias.wrench``, N and N·m). Needed for Simulation A of a log whose
            ``model_periods`` shows caught-up late periods: that log is replayed through the whole pipeline from its
            raw columns (``pipeline_replayer``, default :func:`control.law.controller.replay_controller`).
        estimate: what the external-wrench estimate of ``push_phase`` needs (identified payload and its σ, the UR's
            configured payload, the bias); default ``payload`` with ``bias``.
    """
    t = np.asarray(log.time, dtype=float)
    notes: list[str] = []
    if rate_hz is None:
        rate_hz = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else params.rate_hz
    p = params.for_rate(rate_hz)
    if p is not params:
        notes.append(f"controller parameters given at {params.rate_hz:g} Hz rescaled to the log's {rate_hz:g} Hz")
    actual = optional_vector(log, "actual_TCP_pose", 6)
    correction_delta = _correction_delta(log, p, actual, initial_pose, notes)
    c = _read_columns(log, notes)
    replica = _replica_section(log, c, payload, p, initial_pose, bias, replayer, pipeline_replayer, notes)
    coasts, short = _coasts_section(c, p, payload, min_coast_s, model_factory, replica, correction_delta, notes)
    rotation = _rotation_of(log, c, rate_hz, notes)
    tracking, command_tracking = _tracking_of(c, notes)
    brakes = None if c.brake is None else brake_episodes(c.brake)
    if c.brake is None:
        notes.append("no brake_factor column: brake activations unknown")
    push_phase = _push_phase_of(log, payload, p, bias, estimate)
    return ValidationResult(rate_hz, p, coasts, short, replica, rotation, tracking, brakes, notes, push_phase,
                            command_tracking)


def _coast(i: int, seg: CoastSegment, t: NDArray[np.float64], p: ControllerParams, payload: InertialParams,
           factory: ModelFactory, actual: NDArray[np.float64] | None, v_robot: NDArray[np.float64],
           w_robot: NDArray[np.float64], unbiased: NDArray[np.float64] | None, replica: ReplicaResult | None,
           model_pose: NDArray[np.float64] | None, notes: list[str],
           periods: NDArray[np.float64] | None = None,
           correction_delta: NDArray[np.float64] | None = None) -> CoastResult:
    s, e = seg.start, seg.stop
    v0 = v_robot[s].copy()
    w0 = w_robot[s].copy() if w_robot is not None and np.all(np.isfinite(w_robot[s])) else np.zeros(3)
    if not np.all(np.isfinite(v0)):
        notes.append(f"coast {i + 1}: the robot velocity at entry is not finite; Simulation B starts from rest")
        v0 = np.zeros(3)
    pose0 = actual[s] if actual is not None and np.all(np.isfinite(actual[s])) else np.zeros(6)
    counts = coast_step_counts(periods, s, e)
    vb, _ = simulate_coast(factory, payload, p, pose0, v0, w0, counts)
    s_b = np.linalg.norm(vb, axis=1)
    s0 = float(np.linalg.norm(v0))
    s_17 = eq17_speed(s0, counts, p, payload.mass)
    s_robot = np.linalg.norm(v_robot[s:e], axis=1)
    r0 = rotvec_to_matrix(pose0[3:])
    residual = unbiased[s:e] if unbiased is not None else None
    rep = None
    if replica is not None and model_pose is not None:
        rep = rms(np.linalg.norm(replica.poses[s:e, :3] - model_pose[s:e, :3], axis=1)) * 1e3
    return CoastResult(
        index=i + 1, start_row=s, stop_row=e, start_s=seg.start_s, duration_s=seg.duration_s,
        axis=AXES[int(np.argmax(np.abs(v0)))],
        v0_mm_s=s0 * 1e3, v0_world_mm_s=v0 * 1e3, v0_tcp_mm_s=world_to_tcp(r0, v0) * 1e3,
        speed_rms_mm_s=rms(s_robot - s_b) * 1e3, correlation=pearson(s_robot, s_b),
        residual_force_n=None if residual is None else float(np.nanmean(np.linalg.norm(residual[:, :3], axis=1))),
        residual_torque_nm=None if residual is None else float(np.nanmean(np.linalg.norm(residual[:, 3:], axis=1))),
        replica_rms_mm=rep,
        analytic_vs_sim_b_max_mm_s=float(np.max(np.abs(s_b - s_17))) * 1e3,
        continuous_vs_sim_b_max_mm_s=float(np.max(np.abs(s_b - eq17_continuous_speed(s0, counts, p, payload.mass)))) * 1e3,
        t_s=t[s:e] - t[s], robot_velocity=v_robot[s:e].copy(), sim_b_velocity=vb, eq17_speed=s_17,
        residual_wrench=None if residual is None else residual.copy(),
        residual_force_mean_n=None if residual is None else float(np.linalg.norm(np.nanmean(residual[:, :3], axis=0))),
        correction=None if residual is None or correction_delta is None else
        _coast_correction(residual, correction_delta[s:e], bool(p.sensor_correction and p.sensor_correction.apply)),
        residual_torque_com_nm=None if residual is None or actual is None else
        mean_torque_about_com(residual, actual[s:e], payload.com),
    )


def _residual_figures(w: NDArray[np.float64]) -> dict[str, float]:
    return {"residual_force_n": float(np.nanmean(np.linalg.norm(w[:, :3], axis=1))),
            "residual_force_mean_n": float(np.linalg.norm(np.nanmean(w[:, :3], axis=0))),
            "residual_torque_nm": float(np.nanmean(np.linalg.norm(w[:, 3:], axis=1)))}


def _coast_correction(residual: NDArray[np.float64], delta: NDArray[np.float64], applied: bool) -> dict[str, Any]:
    """The coast's residual without and with the sensor correction: the logged ``wrench_unbiased`` is one of the two
    (``applied``: the run subtracted ``delta``), the other is that ± ``delta``."""
    without, with_ = (residual + delta, residual) if applied else (residual, residual - delta)
    return {"applied": applied, "without": _residual_figures(without), "with": _residual_figures(with_)}


def _correction_delta(log: LogLike, p: ControllerParams, actual: NDArray[np.float64] | None,
                      initial_pose: ArrayLike | None, notes: list[str]) -> NDArray[np.float64] | None:
    """Per row, what the configured sensor correction subtracts from the unbiased reading,
    ``B·e(q̇, ĝ_T) − B₀·e(0, ĝ_T0)`` (:mod:`control.sensor_correction`; world axes, N and N·m), from ``actual_qd``
    and ``actual_TCP_pose`` (``R₀``: the initial pose, else the first row). None without a correction."""
    sc = p.sensor_correction
    if sc is None:
        return None
    qd = optional_vector(log, "actual_qd", 6)
    if qd is None or actual is None:
        notes.append("the sensor correction is configured but the log lacks actual_qd or actual_TCP_pose: "
                     "residuals with and without it not computed")
        return None

    rot = rotvec_to_matrix_batch(actual[:, 3:])
    pose0 = np.asarray(initial_pose if initial_pose is not None else actual[0], dtype=float)
    rest = sc.error_world(np.zeros((1, 6)), rotvec_to_matrix(pose0[3:])[None])
    return sc.error_world(qd, rot) - rest


# ------------------------------------------------------------------------------------------------- metrics


def _num(x: float | None, digits: int | None = 6) -> float | None:
    if x is None or not math.isfinite(float(x)):
        return None
    return float(x) if digits is None else round(float(x), digits)


def metrics(result: ValidationResult) -> dict[str, Any]:
    """The documented ``--json`` object: exactly ``coasts``, ``rotation``, ``tracking``, ``brake_activations``.

    Non-finite or unavailable numbers are ``null``; a section the log cannot support is ``null``.
    """
    coasts = [{
        "start_s": _num(c.start_s), "duration_s": _num(c.duration_s), "v0_mm_s": _num(c.v0_mm_s),
        "speed_rms_mm_s": _num(c.speed_rms_mm_s), "correlation": _num(c.correlation, 8),
        "residual_force_n": _num(c.residual_force_n), "residual_torque_nm": _num(c.residual_torque_nm),
        "residual_torque_com_nm": _num(c.residual_torque_com_nm),
        "residual_force_mean_n": _num(c.residual_force_mean_n),
        "sensor_correction": None if c.correction is None else {
            "applied": c.correction["applied"],
            **{k: {n: _num(v) for n, v in c.correction[k].items()} for k in ("without", "with")}},
        "v0_tcp_mm_s": [_num(x) for x in c.v0_tcp_mm_s], "replica_rms_mm": _num(c.replica_rms_mm, 12),
        "analytic_vs_sim_b_max_mm_s": _num(c.analytic_vs_sim_b_max_mm_s, None),  # unrounded: shows the rounding level
    } for c in result.coasts]
    rot = result.rotation
    trk = result.tracking
    return {
        "coasts": coasts,
        "rotation": None if rot is None else {"rms_deg": [_num(x) for x in rot.rms_deg],
                                              "total_rms_deg": _num(rot.total_rms_deg),
                                              **_convention_metrics(rot.conventions)},
        "tracking": None if trk is None else {"pos_rms_mm": _num(trk.pos_rms_mm), "pos_peak_mm": _num(trk.pos_peak_mm),
                                              "rot_rms_deg": _num(trk.rot_rms_deg), "rot_peak_deg": _num(trk.rot_peak_deg)},
        "brake_activations": result.brake_activations,
        # only with ground truth (a simulator log); metrics.json always carries it, with the reason if not
        **({"push_phase": result.push_phase} if result.push_phase and result.push_phase.get("available") else {}),
    }


def _convention_metrics(conv: RotationConventions | None) -> dict[str, Any]:
    """The two named rotation errors of ``metrics()['rotation']`` (docs/how-it-works/paper-experiment.md)."""
    if conv is None:
        return {}
    return {"geodesic_rms_deg": _num(conv.geodesic_rms_deg),
            "paper_convention_rms_deg": [_num(x) for x in conv.paper_rms_deg],
            "paper_convention_total_rms_deg": _num(conv.paper_total_rms_deg)}


def summary_stats(values: Sequence[float | None]) -> tuple[float, float] | None:
    """Mean and sample standard deviation of the finite values (Table 2's last rows), or ``None``."""
    a = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if a.size == 0:
        return None
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0
