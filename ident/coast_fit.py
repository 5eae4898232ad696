"""``ident fit --coast``: the controller's damping and decay parameters (b_t, λ_t, λ_r) and the residual drag from
``control run`` logs. Reads the logs; the fits themselves are :mod:`ident.damping`'s.

Per log: the coasts (:func:`trajectories.numerics.coasts.coast_segments`: the force counter leaves saturation, ≥ 1 s,
no brake), the robot's velocity and angular momentum over them (decay rates), the model's logged push recursion
(b_t, λ_t) and, from the bias-corrected reading, the drag (N·s/m) that acts during the coasts.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajectories.numerics.coasts import CoastSegment, coast_segments
from control.config import ConfigError, ControllerParams, controller_over, partial_body
from control.logs import LogData, LogError, read_header, read_log
from ident.damping import (DampingResult, PushFit, angular_momentum, coast_profiles, combine, fit_decay_settled,
                           fit_push_recursion, fit_residual_drag, servo_settle_s)
from ident.log_checks import MAX_NAN_FRACTION, check_rate, sha256_file
from trajectories.numerics.derivatives import angular_velocity_from_rotations, central_derivative
from trajectories.numerics.filters import lowpass
from trajectories.frames import rotvec_to_matrix_batch


def _sidecar_config(meta: dict[str, Any] | None, fallback: ControllerParams,
                    path: Path) -> tuple[ControllerParams, float | None, NDArray[np.float64] | None]:
    """What the recording ran with, from the sidecar's ``config`` (read by the config schema, key by key; absent
    controller keys are ``fallback``'s): the controller, the payload's mass (kg) and inertia about the CoM ({T}
    axes, kg·m²), ``None`` where the sidecar has none."""
    cfg = (meta or {}).get("config")
    if not isinstance(cfg, dict):
        return fallback, None, None
    try:
        ctrl = controller_over(fallback, cfg.get("controller") or {}, "sidecar config", "controller")
        mass, inertia = partial_body(cfg.get("payload"), "sidecar config", "payload")
    except ConfigError as exc:
        raise LogError(path, f"the sidecar's config is not valid: {exc.key}: {exc.problem}",
                       "the log was not written by `control run`; delete or repair its sidecar") from None
    return ctrl, mass, inertia


def _robot_twist(log: LogData, path: Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The robot's ``v`` (m/s) and ``ω`` (rad/s), world axes: ``actual_TCP_speed``, else differentiated poses."""
    t = log.time
    if log.has("actual_TCP_speed"):
        sp = log.vector("actual_TCP_speed", 6)
        return sp[:, :3], sp[:, 3:]
    if log.has("actual_TCP_pose"):
        pose = log.vector("actual_TCP_pose", 6)
        return (central_derivative(pose[:, :3], t),
                angular_velocity_from_rotations(rotvec_to_matrix_batch(pose[:, 3:]), t))
    raise LogError(path, "has neither actual_TCP_speed nor actual_TCP_pose")


def _push_steps(log: LogData, finite: NDArray[np.bool_], brake: NDArray[np.float64], max_speed: float
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None:
    """The model's steps under a push (``v_k``, ``v_{k+1}``, ``F_{k+1}``: m/s, N), one control step each, unbraked
    and below the speed cap; ``None`` when the log has no push (or not the columns)."""
    if not (log.has("wrench_filtered") and log.has("model_velocity")):
        return None
    f = log.vector("wrench_filtered", 6)[:, :3]
    mv = log.vector("model_velocity", 3)
    ok = finite[1:] & finite[:-1] & (brake[1:] >= 0.999) & np.all(np.isfinite(f[1:]), axis=1)
    ok &= np.linalg.norm(mv[1:], axis=1) < 0.99 * max_speed
    if log.has("model_periods"):  # a row that stood for several steps is not one step of the recursion
        ok &= log.scalar("model_periods")[1:] == 1.0
    if np.max(np.abs(f[1:][ok]), initial=0.0) > 1.0:
        return mv[:-1][ok], mv[1:][ok], f[1:][ok]
    return None


def fit_damping_logs(paths: list[Path], base: ControllerParams, mass_out: float) -> tuple[DampingResult, list[dict[str, Any]]]:
    """Coasts (force counter leaves saturation, ≥ 1 s) → decay rates; pushes → b_t and λ_t when logged."""
    t_tr, s_tr, t_rot, s_rot = [], [], [], []
    push_rows: list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]] = []
    push_dt: list[float] = []
    push_mass: list[float] = []
    drag_v: list[NDArray[np.float64]] = []
    drag_f: list[NDArray[np.float64]] = []
    drag_a: list[NDArray[np.float64]] = []
    summaries = []
    notes: list[str] = []
    settle, rot_quantity = 0.0, "angular momentum"
    for path in paths:
        header = read_header(path)
        if "force_counter" not in header:
            raise LogError(path, "has no column force_counter", "coasts come from a `control run` log")
        cols = ["force_counter", "actual_TCP_speed", "actual_TCP_pose", "model_velocity", "wrench_filtered",
                "brake_factor", "wrench_unbiased", "model_periods"]
        log = read_log(path, columns=cols)
        rate = check_rate(log)
        t = log.time
        v, w = _robot_twist(log, path)
        counter = log.scalar("force_counter")
        finite = np.isfinite(counter) & np.all(np.isfinite(v), axis=1) & np.all(np.isfinite(w), axis=1)
        if (~finite).sum() > MAX_NAN_FRACTION * len(t):
            raise LogError(path, f"has {(~finite).sum()} rows with NaN values")
        ctrl, rec_mass, inertia = _sidecar_config(log.meta, base, path)
        n_conf = ctrl.for_rate(rate).confirmation_steps
        segs, short = coast_segments(t, np.where(finite, counter, 0.0), n_conf)
        brake = log.scalar("brake_factor") if log.has("brake_factor") else np.ones(len(t))
        clean = [s for s in segs if np.all(brake[s.start:s.stop] >= 0.999) and np.all(finite[s.start:s.stop])]
        if len(clean) < len(segs):
            notes.append(f"{path.name}: {len(segs) - len(clean)} coast(s) with brake activity or NaN left out")
        settle = max(settle, servo_settle_s(ctrl.servo_lookahead, ctrl.servo_gain))
        tt, ss = coast_profiles(t, v, clean, min_speed=0.005, values=v)
        t_tr += tt
        s_tr += ss
        if inertia is not None and log.has("actual_TCP_pose"):
            rows = angular_momentum(rotvec_to_matrix_batch(log.vector("actual_TCP_pose", 6)[:, 3:]), inertia, w)
        else:
            rows, rot_quantity = w, "angular velocity"
            notes.append(f"{path.name}: no payload inertia in the sidecar: λ_r from ω, whose norm an asymmetric "
                         "body's gyroscopic term bends")
        tr_, sr_ = coast_profiles(t, w, clean, min_speed=0.01, values=rows)
        t_rot += tr_
        s_rot += sr_
        if log.has("wrench_unbiased") and clean:
            v_d, f_d, a_d = drag_rows(t, v, log.vector("wrench_unbiased", 6)[:, :3], clean, rate)
            drag_v += v_d
            drag_f += f_d
            drag_a += a_d
        rows_of_push = _push_steps(log, finite, brake, ctrl.max_speed)
        if rows_of_push is not None:
            push_rows.append(rows_of_push)
            push_dt.append(1.0 / rate)
            push_mass.append(rec_mass if rec_mass is not None else mass_out)
        summaries.append({"path": str(path), "sha256": sha256_file(path), "rate_hz": round(rate, 6),
                          "coasts": len(clean), "short_coasts_left_out": len(short),
                          "confirmation_steps": int(n_conf)})
    trans = fit_decay_settled(t_tr, s_tr, settle, "velocity") if t_tr else None
    rot = fit_decay_settled(t_rot, s_rot, settle, rot_quantity) if t_rot else None
    if trans is not None or rot is not None:
        notes.append(f"decay rates from the robot's coasts after their first {settle:.2f} s (the servo's transient; "
                     "σ includes the shifts with twice that window and between its halves)")
    push: PushFit | None = None
    if push_rows:
        if len(set(round(d, 9) for d in push_dt)) > 1 or len(set(push_mass)) > 1:
            notes.append("push phases at different rates or masses: only the first log's pushes are fitted")
        vp, vn, f = push_rows[0]
        push = fit_push_recursion(vp, vn, f, push_dt[0], push_mass[0])
    if trans is None and push is None:
        notes.append("no usable translational coast (≥ 1 s, ≥ 5 mm/s at entry): translational damping kept")
    if rot is None:
        notes.append("no coast with angular motion (≥ 0.01 rad/s): λ_r kept as configured")
    result = combine(trans, rot, push, mass_out, base.translational_damping, base.translational_decay,
                     base.rotational_decay, base.rate_hz)
    if drag_v:
        result.residual_drag = fit_residual_drag(drag_v, drag_f, drag_a, mass_out)
        d = result.residual_drag
        result.notes.append(f"residual drag in the coasts' readings: {d.coefficient:.3f} ± {d.std:.3f} N·s/m "
                            + ("(written to controller.push_phase.residual_drag, used by the improved push phase)"
                               if d.significant else "(within 3σ of zero: written as 0)"))
    result.notes = notes + result.notes
    return result, summaries


DRAG_SKIP_S = 0.3
"""Left out at the start of each coast for the drag fit (s): the robot is still catching up with the body."""


def drag_rows(t: NDArray[np.float64], v: NDArray[np.float64], reading: NDArray[np.float64],
              segments: list[CoastSegment], rate_hz: float, min_speed: float = 0.005
              ) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """Per coast: robot velocity, bias-corrected reading and robot acceleration (zero-phase low-passed velocity,
    differentiated) on the rows after :data:`DRAG_SKIP_S` where the robot moves faster than ``min_speed``."""
    vs, fs, accs = [], [], []
    for seg in segments:
        sl = slice(seg.start, seg.stop)
        tt, vv, ff = t[sl], v[sl], reading[sl]
        if len(tt) < 20 or not np.all(np.isfinite(ff)):
            continue
        acc = central_derivative(lowpass(vv, rate_hz), tt)
        keep = (tt >= tt[0] + DRAG_SKIP_S) & (np.linalg.norm(vv, axis=1) > min_speed)
        if keep.sum() >= 10:
            vs.append(vv[keep])
            fs.append(ff[keep])
            accs.append(acc[keep])
    return vs, fs, accs
