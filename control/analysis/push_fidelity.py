"""Push-phase fidelity: how faithfully the emulated body responded *while* it was pushed. Pure: no I/O.

The paper validates coasts only. During contact the question is whether the emulated body took up the push as the
target dynamics would: Eqs. 10–11 and 12–15 (configured mass ``m``, full inertia ``I_B``, damping ``b_t``, decays
``λ_t``, ``λ_r``) driven by the *true* external wrench, which only the simulator knows (the log's
``true_external_wrench_0..5``: world axes, torque about the TCP). On a real-robot log the section is a marker that it
cannot be computed without ground truth.

Per push (:func:`detect_pushes`: contact where ``‖F_true‖ > force_threshold_n``, or ``‖τ_true‖`` above its threshold;
contacts closer than ``merge_gap_s`` are one push), over the window from the push's first row to ``settle_s`` after
its last (or the next push, or the end of the log):

* **Impulse** ``J = Σ F_true,k·dt`` (N·s, world); a row that stood for ``n_k`` periods (``model_periods``, late
  periods caught up) counts ``F_true,k·n_k·dt``, and the received impulse and the target dynamics below count its
  ``n_k`` steps likewise.
* **Momentum taken up by the emulated body**. Eqs. 10–11 give, per step, ``F_k·dt = m (v_{k+1}/λ_t − v_k) + b_t v_k dt``:
  the impulse the body received is ``P = Σ [m (v_{k+1}/λ_t − v_k) + b_t v_k dt]`` over the window, computed from the
  logged model velocity alone. This is its momentum change with its own designed dissipation (``b_t``, ``λ_t``) put
  back, so it can be held against ``J`` however long the window is; the speed cap and the brake, which do remove
  momentum, show up as a shortfall. ``momentum_error_pct = 100·‖P − J‖/‖J‖``. For the target body ``P = J`` exactly.
  The plain change ``m·Δv`` over the window is reported beside it, with the target's.
* **Velocity** ``velocity_rms_mm_s``: RMS over the window of ``‖v_model − v_target‖``, the target started from the
  model's state on the row before the push (so motion already present is shared).
* **Rotation** ``rotation_rms_deg``: ``θ_err,k = log(R_target,k · R_model,kᵀ)`` (world rotation vector); per-axis RMS
  over the window and the total ``sqrt(mean over axes of RMS²)`` (as the validation's rotation section).
* The same velocity and rotation errors for the robot's measured motion (``actual_TCP_speed``/``actual_TCP_pose``),
  which adds the servo's tracking lag (Table 4).

Row ``k`` of ``model_velocity``/``model_pose`` is the state after the step that read row ``k``'s wrench, so the target
is stepped with row ``k``'s true wrench to give its row ``k``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.config import ControllerParams
from control.logs import LogLike, optional_vector
from control.payload import InertialParams
from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix

GROUND_TRUTH_COLUMN = "true_external_wrench"
NO_GROUND_TRUTH = ("cannot be computed without ground truth: the log has no true_external_wrench columns (only the "
                   "simulator knows the external wrench; on a real robot the sensor reads it mixed with the mock-up's "
                   "inertial reaction)")
DEFAULT_SETTLE_S = 2.0
"""Window after the last contact row (s): the EMA drains in ~5 time constants (0.33 s at high speed)."""


@dataclass(frozen=True)
class PushWindow:
    """Rows ``[start, stop)`` analysed for one push; contact is rows ``[start, contact_stop)``."""

    start: int
    contact_stop: int
    stop: int
    start_s: float
    contact_s: float
    window_s: float


@dataclass(frozen=True)
class TargetTrajectory:
    """The target dynamics' state after each step: ``v`` (N, 3) m/s, ``ω`` (N, 3) rad/s, ``R`` (N, 3, 3)."""

    velocity: NDArray[np.float64]
    angular_velocity: NDArray[np.float64]
    rotation: NDArray[np.float64]


def detect_pushes(time_s: ArrayLike, true_wrench: ArrayLike, force_threshold_n: float = 0.05,
                  torque_threshold_nm: float = 0.005, merge_gap_s: float = 0.1,
                  settle_s: float = DEFAULT_SETTLE_S) -> list[PushWindow]:
    """Pushes in the true external wrench (N, N·m): contact rows, merged across gaps below ``merge_gap_s``."""
    t = np.asarray(time_s, dtype=float)
    w = np.asarray(true_wrench, dtype=float)
    if len(t) == 0:
        return []
    finite = np.all(np.isfinite(w), axis=1)
    contact = finite & ((np.linalg.norm(np.where(finite[:, None], w, 0.0)[:, :3], axis=1) > force_threshold_n)
                        | (np.linalg.norm(np.where(finite[:, None], w, 0.0)[:, 3:], axis=1) > torque_threshold_nm))
    rows = np.flatnonzero(contact)
    if rows.size == 0:
        return []
    groups: list[list[int]] = [[int(rows[0]), int(rows[0]) + 1]]
    for r in rows[1:]:
        if t[r] - t[groups[-1][1] - 1] <= merge_gap_s:
            groups[-1][1] = int(r) + 1
        else:
            groups.append([int(r), int(r) + 1])
    step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    out = []
    for i, (a, b) in enumerate(groups):
        limit = groups[i + 1][0] if i + 1 < len(groups) else len(t)
        stop = int(np.searchsorted(t, t[b - 1] + settle_s, side="right"))
        stop = max(b, min(stop, limit))
        out.append(PushWindow(a, b, stop, float(t[a]), float(t[b - 1] - t[a]) + step, float(t[stop - 1] - t[a]) + step))
    return out


def target_dynamics(true_wrench: ArrayLike, payload: InertialParams, params: ControllerParams, rotation0: ArrayLike,
                    velocity0: ArrayLike = (0.0, 0.0, 0.0), angular_velocity0: ArrayLike = (0.0, 0.0, 0.0),
                    periods: ArrayLike | None = None) -> TargetTrajectory:
    """Eqs. 10–15 driven by ``true_wrench`` (N, 6): no deadband, no filter, no caps, no brake.

    ``periods`` (the log's ``model_periods``): row ``k`` stands for that many steps, its wrench held over them (as
    the controller held its sample); the state after them is row ``k``'s. Default one step per row.

    Per step (``dt = 1/params.rate_hz``), from ``v, ω, R``::

        v⁺ = (v + dt (F − b_t v)/m) λ_t                                   Eqs. 10–11
        I_W = R I_B Rᵀ,  τ_CoM = τ − (R c) × F                            Eqs. 12–13
        ω⁺ = (ω + dt I_W⁻¹ (τ_CoM − ω × I_W ω)) λ_r                        Eqs. 14–15
        R⁺ = exp([ω⁺ dt]×) R
    """
    w = np.asarray(true_wrench, dtype=float)
    n = len(w)
    dt = params.dt
    m, b, lt, lr = payload.mass, params.translational_damping, params.translational_decay, params.rotational_decay
    ib, c = payload.inertia, payload.com
    ib_inv = np.linalg.inv(ib)
    v = np.asarray(velocity0, dtype=float).copy()
    om = np.asarray(angular_velocity0, dtype=float).copy()
    rm = np.asarray(rotation0, dtype=float).copy()
    reps = np.ones(n, dtype=int) if periods is None else np.asarray(periods, dtype=int).reshape(n)
    vs, ws, rs = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3, 3))
    for k in range(n):
        f, tau = w[k, :3], w[k, 3:]
        for _ in range(int(reps[k])):
            v = (v + dt * (f - b * v) / m) * lt
            tau_com = tau - np.cross(rm @ c, f)
            i_w = rm @ ib @ rm.T
            i_w_inv = rm @ ib_inv @ rm.T
            om = (om + dt * (i_w_inv @ (tau_com - np.cross(om, i_w @ om)))) * lr
            rm = rotvec_to_matrix(om * dt) @ rm
        vs[k], ws[k], rs[k] = v, om, rm
    return TargetTrajectory(vs, ws, rs)


def received_impulse(velocity: ArrayLike, velocity_before: ArrayLike, mass: float, params: ControllerParams,
                     periods: ArrayLike | None = None) -> NDArray[np.float64]:
    """``P = Σ_k [m (v_{k+1}/λ_t − v_k) + b_t v_k dt]`` (N·s): the impulse Eqs. 10–11 must have received to move from
    ``velocity_before`` through the rows of ``velocity`` (module docstring).

    A row that stood for ``n`` steps of one held force ``F`` (``periods``, the log's ``model_periods``) has
    ``v' = aⁿ v + (λ_t dt/m) F Σ_{j<n} aʲ`` with ``a = λ_t (1 − b_t dt/m)``, so it received
    ``n F dt = n m (v' − aⁿ v) / (λ_t Σ_{j<n} aʲ)``; for ``n = 1`` the expression above."""
    v = np.asarray(velocity, dtype=float)
    prev = np.vstack([np.asarray(velocity_before, dtype=float).reshape(1, 3), v[:-1]])
    lt, b, dt = params.translational_decay, params.translational_damping, params.dt
    if periods is None:
        return np.sum(mass * (v / lt - prev) + b * prev * dt, axis=0)
    n = np.asarray(periods, dtype=float).reshape(len(v), 1)
    a = lt * (1.0 - b * dt / mass)
    geometric = n if a == 1.0 else (1.0 - a**n) / (1.0 - a)
    return np.sum(n * mass * (v - a**n * prev) / (lt * geometric), axis=0)


def _rotation_errors(target: NDArray[np.float64], rotations: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([matrix_to_rotvec(rt @ ra.T) for rt, ra in zip(target, rotations)])


def _rms_axes(err: NDArray[np.float64]) -> tuple[list[float], float]:
    per = np.sqrt(np.mean(err**2, axis=0))
    return per.tolist(), float(math.sqrt(float(np.mean(per**2))))


def _num(x: Any, digits: int = 6) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return round(v, digits) if math.isfinite(v) else None


@dataclass(frozen=True)
class PushColumns:
    """The log's columns a push measurement reads (``None``: not logged; ``periods`` ``None``: one step per row)."""

    time: NDArray[np.float64]
    v_model: NDArray[np.float64]
    pose_model: NDArray[np.float64]
    w_model: NDArray[np.float64] | None
    pose_robot: NDArray[np.float64] | None
    speed_robot: NDArray[np.float64] | None
    periods: NDArray[np.float64] | None


def push_columns(log: LogLike) -> PushColumns | str:
    """The columns for :func:`measure_push`, or the reason they cannot be had."""
    t = np.asarray(log.time, dtype=float)
    v_model = optional_vector(log, "model_velocity", 3)
    pose_model = optional_vector(log, "model_pose", 6)
    if v_model is None or pose_model is None:
        return "the log has no model_velocity / model_pose columns (a `control run` log carries them)"
    periods = None
    if log.has("model_periods"):
        periods = np.asarray(log.scalar("model_periods"), dtype=float).reshape(len(t))
        if not np.all(np.isfinite(periods)) or np.any(periods < 1):
            return "the log's model_periods column holds values below 1 or not finite"
        if np.all(periods == 1.0):
            periods = None
    return PushColumns(t, v_model, pose_model, optional_vector(log, "model_angular_velocity", 3),
                       optional_vector(log, "actual_TCP_pose", 6), optional_vector(log, "actual_TCP_speed", 6), periods)


def measure_push(cols: PushColumns, win: PushWindow, wrench: NDArray[np.float64], payload: InertialParams,
                 params: ControllerParams) -> dict[str, Any]:
    """One push's entry (keys as :func:`push_phase_section`) against the target driven by ``wrench`` (N, 6): the
    true external wrench, or an estimate of it (zero outside the push's contact)."""
    dt = params.dt
    m = payload.mass
    a, z = win.start, win.stop
    before = a - 1
    if before >= 0:
        v0 = cols.v_model[before]
        w0 = cols.w_model[before] if cols.w_model is not None else np.zeros(3)
        r0 = rotvec_to_matrix(cols.pose_model[before, 3:])
    else:
        v0, w0 = np.zeros(3), np.zeros(3)
        r0 = rotvec_to_matrix(cols.pose_model[0, 3:])
    wt = np.where(np.isfinite(wrench[a:z]), wrench[a:z], 0.0)
    reps = None if cols.periods is None else cols.periods[a:z]
    target = target_dynamics(wt, payload, params, r0, v0, w0, reps)
    # The true wrench at each sample, held over the periods it stood for (what the controller was given).
    impulse = (wt[:, :3] * (1.0 if reps is None else reps[:, None])).sum(axis=0) * dt
    received = received_impulse(cols.v_model[a:z], v0, m, params, reps)
    j_norm = float(np.linalg.norm(impulse))
    err_pct = 100.0 * float(np.linalg.norm(received - impulse)) / j_norm if j_norm > 0 else math.nan
    v_err = np.linalg.norm(cols.v_model[a:z] - target.velocity, axis=1)
    r_model = np.array([rotvec_to_matrix(p[3:]) for p in cols.pose_model[a:z]])
    rot_err = _rotation_errors(target.rotation, r_model)
    axes_rms, total_rms = _rms_axes(np.degrees(rot_err))
    target_rot = np.degrees(np.linalg.norm(matrix_to_rotvec(target.rotation[-1] @ r0.T)))
    peak = np.linalg.norm(wt[:, :3], axis=1)
    k_peak = int(np.argmax(peak))
    entry: dict[str, Any] = {
        "start_s": _num(win.start_s), "contact_s": _num(win.contact_s), "window_s": _num(win.window_s),
        "axis": "XYZ"[int(np.argmax(np.abs(impulse)))] if j_norm > 0 else None,
        "peak_force_n": _num(peak[k_peak]),
        "impulse_n_s": [_num(x) for x in impulse],
        "received_impulse_n_s": [_num(x) for x in received],
        "momentum_error_pct": _num(err_pct, 4),
        "momentum_change_n_s": [_num(x) for x in m * (cols.v_model[z - 1] - v0)],
        "target_momentum_change_n_s": [_num(x) for x in m * (target.velocity[-1] - v0)],
        "velocity_rms_mm_s": _num(1e3 * math.sqrt(float(np.mean(v_err**2))), 4),
        "rotation_rms_deg": _num(total_rms, 5),
        "rotation_rms_axes_deg": [_num(x, 5) for x in axes_rms],
        "rotation_final_error_deg": _num(np.degrees(np.linalg.norm(rot_err[-1])), 5),
        "target_rotation_deg": _num(target_rot, 5),
        "robot_velocity_rms_mm_s": None,
        "robot_rotation_rms_deg": None,
    }
    if cols.speed_robot is not None:
        rv = np.linalg.norm(cols.speed_robot[a:z, :3] - target.velocity, axis=1)
        entry["robot_velocity_rms_mm_s"] = _num(1e3 * math.sqrt(float(np.mean(rv**2))), 4)
    if cols.pose_robot is not None:
        # The robot's orientation, re-based on the model's at the start so servo offsets do not count twice.
        rb0 = rotvec_to_matrix(cols.pose_robot[before if before >= 0 else 0, 3:])
        r_robot = np.array([rotvec_to_matrix(p[3:]) @ rb0.T @ r0 for p in cols.pose_robot[a:z]])
        entry["robot_rotation_rms_deg"] = _num(_rms_axes(np.degrees(_rotation_errors(target.rotation, r_robot)))[1], 5)
    return entry


def push_phase_section(log: LogLike, payload: InertialParams, params: ControllerParams,
                       settle_s: float = DEFAULT_SETTLE_S, force_threshold_n: float = 0.05) -> dict[str, Any]:
    """The ground-truth ``push_phase`` (``reference: ground_truth``); :mod:`control.analysis.push_estimate` adds the
    estimate and is what ``control validate`` calls.

    Returns ``{"available": bool, "reason": str | None, "pushes": [...]}``; each push holds ``start_s``,
    ``contact_s``, ``window_s``, ``axis``, ``peak_force_n``, ``impulse_n_s`` [3], ``received_impulse_n_s`` [3],
    ``momentum_error_pct``, ``momentum_change_n_s`` [3], ``target_momentum_change_n_s`` [3],
    ``velocity_rms_mm_s``, ``rotation_rms_deg``, ``rotation_rms_axes_deg`` [3], ``rotation_final_error_deg``,
    ``target_rotation_deg``, ``robot_velocity_rms_mm_s``, ``robot_rotation_rms_deg``, ``reference``. ``params``
    must hold at the log's rate.
    """
    truth = optional_vector(log, GROUND_TRUTH_COLUMN, 6)
    if truth is None:
        return {"available": False, "reason": NO_GROUND_TRUTH, "pushes": []}
    cols = push_columns(log)
    if isinstance(cols, str):
        return {"available": False, "reason": cols, "pushes": []}
    windows = detect_pushes(cols.time, truth, force_threshold_n, settle_s=settle_s)
    if not windows:
        return {"available": True, "reason": "no push in the true external wrench", "pushes": []}
    pushes = []
    for win in windows:
        entry = measure_push(cols, win, truth, payload, params)
        entry["reference"] = "ground_truth"
        pushes.append(entry)
    return {"available": True, "reason": None, "pushes": pushes}


def push_phase_figure(log: LogLike, payload: InertialParams, params: ControllerParams,
                      settle_s: float = DEFAULT_SETTLE_S) -> Any:
    """A matplotlib figure (or ``None`` without ground truth): per push, the speed along the push of the model, the
    robot and the target, and the rotation error of the model against the target. The caller saves it."""
    truth = optional_vector(log, GROUND_TRUTH_COLUMN, 6)
    v_model = optional_vector(log, "model_velocity", 3)
    pose_model = optional_vector(log, "model_pose", 6)
    if truth is None or v_model is None or pose_model is None:
        return None
    t = np.asarray(log.time, dtype=float)
    windows = detect_pushes(t, truth, settle_s=settle_s)
    if not windows:
        return None
    import matplotlib.figure

    speed_robot = optional_vector(log, "actual_TCP_speed", 6)
    w_model = optional_vector(log, "model_angular_velocity", 3)
    fig = matplotlib.figure.Figure(figsize=(11, 3.6 * len(windows)), layout="constrained")
    axes = fig.subplots(len(windows), 2, squeeze=False)
    for row, win in enumerate(windows):
        a, z = win.start, win.stop
        b = max(a - 1, 0)
        r0 = rotvec_to_matrix(pose_model[b, 3:])
        w0 = w_model[b] if (w_model is not None and a > 0) else np.zeros(3)
        v0 = v_model[b] if a > 0 else np.zeros(3)
        target = target_dynamics(truth[a:z], payload, params, r0, v0, w0)
        impulse = truth[a:z, :3].sum(axis=0)
        u = impulse / max(float(np.linalg.norm(impulse)), 1e-12)
        tt = t[a:z] - t[a]
        ax = axes[row, 0]
        ax.plot(tt, 1e3 * target.velocity @ u, "k--", label="target (true wrench, Eqs. 10–11)")
        ax.plot(tt, 1e3 * v_model[a:z] @ u, label="emulated body (model)")
        if speed_robot is not None:
            ax.plot(tt, 1e3 * speed_robot[a:z, :3] @ u, alpha=0.7, label="robot (actual TCP speed)")
        ax.axvspan(0.0, win.contact_s, color="0.9", label="contact")
        ax.set_xlabel("time since push start (s)")
        ax.set_ylabel("velocity along the push (mm/s)")
        ax.set_title(f"Push {row + 1} at t = {win.start_s:.2f} s: velocity")
        ax.legend(fontsize=8)
        r_model = np.array([rotvec_to_matrix(p[3:]) for p in pose_model[a:z]])
        err = np.degrees(_rotation_errors(target.rotation, r_model))
        ax = axes[row, 1]
        for i, name in enumerate("XYZ"):
            ax.plot(tt, err[:, i], label=f"R{name.lower()} error")
        ax.axvspan(0.0, win.contact_s, color="0.9")
        ax.set_xlabel("time since push start (s)")
        ax.set_ylabel("rotation error, target vs model (°)")
        ax.set_title(f"Push {row + 1}: rotation error")
        ax.legend(fontsize=8)
    return fig
