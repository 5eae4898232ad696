# Over 500 lines on purpose: the one pipeline every method, covariance, diagnostic, static and held-out result
# passes through (prepare the logs once, accumulate once, then each estimator reads the same prepared arrays);
# the coasts' damping fit (ident.coast_fit) and the log checks (ident.log_checks) are modules of their own.
"""``ident fit`` pipeline: logs → checked, filtered motion and wrench → normal equations → estimators → result.

This module does the I/O (reading logs, hashing inputs); the math lives in :mod:`trajectories.numerics`,
:mod:`ident.regressor`, :mod:`ident.inertial`, :mod:`ident.paper_method`, :mod:`ident.damping` (through
:mod:`ident.coast_fit`), :mod:`ident.covariance`, :mod:`ident.diagnostics`, :mod:`ident.static_fit`,
:mod:`ident.validation` and, with ``--sensor-correction``, :mod:`ident.sensor_correction_fit`.
Every problem with an input becomes one :class:`control.logs.LogError` naming the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control.config import DEFAULT_MOCKUP, ConfigError, ControllerParams, MockupConfig, load_mockup
from control.logs import LogData, LogError, check_timestamps, finite_plain, read_header, read_log
from control.payload import InertialParams
from ident.coast_fit import fit_damping_logs
from ident.damping import DampingResult
from ident.log_checks import MAX_NAN_FRACTION, check_rate, sha256_file
from ident.covariance import RobustCovariance, hac_covariance
from ident.diagnostics import ChannelDiagnostics, LogSignals, diagnose, warning_lines
from ident.static_fit import STATIC_INDEX, StaticFit, fit_static, pose_means
from ident.validation import HeldOutScore, score_held_out, warning_line as held_out_warning
from ident.inertial import (INITIAL_NOISE_STD, DerivedUncertainty, IdentificationError, InertialEstimate,
                            fit_consistent, fit_wls, propagate_uncertainty)
from trajectories.numerics.gaps import cycle_indices, fill_missed_cycles
from trajectories.numerics.filters import DEFAULT_CUTOFF_HZ, edge_samples, lowpass
from trajectories.numerics.motion import Motion, commanded_motion, estimate_motion
from trajectories.numerics.derivatives import angular_velocity_from_rotations
from ident.paper_method import PaperResult, PaperSweep, fit_paper
from ident.verdicts import NOT_DETERMINED, parameter_verdicts
from ident.regressor import N_INERTIAL, NormalEquations, tcp_regressor_rows
from ident.sensor_correction_fit import (VELOCITY_TOLERANCES, CorrectionEquations, FittedCorrection, concentrate,
                                         solve as solve_correction)
from control.sensor_correction import N_FEATURES as CORRECTION_FEATURES, features as correction_features, \
    gravity_direction_tcp, tcp_wrench_to_world
from ident.options import METHODS, WRENCH_CHOICES  # noqa: F401
from trajectories.frames import GRAVITY, rotvec_to_matrix_batch, wrench_world_to_tcp

CONTROLLER_COLUMNS = ("force_counter", "model_velocity_0")
ANALYTIC_COMMAND_COLUMNS = ("commanded_pose", "commanded_twist", "commanded_accel")
"""A sweep log's own command (ident.sweep): what --motion commanded uses when present."""
MIN_DURATION_S = 1.0
# A wrench row beyond these is not a reading: the UR10e's payload is at most 12.5 kg (123 N) and its sensor's range
# about 100 N / 10 N·m (unofficial copies of its specification; UR's datasheet was not found); ten times that is a unit or recording error.
MAX_FORCE_N = 1000.0
MAX_TORQUE_NM = 100.0
MIN_ACCEL = 0.05  # m/s²: below this everywhere a log has no translational excitation
MIN_ALPHA = 0.05  # rad/s²
CHUNK = 8_192  # samples per regressor block: small enough to stay in cache and malloc arenas


@dataclass
class FitOptions:
    logs: list[Path]
    coast_logs: list[Path] = field(default_factory=list)
    method: str = "consistent"
    wrench: str = "auto"
    motion: str = "actual"  # 'actual' (logged pose/speed) | 'commanded' (the sweep's command, the paper's variant)
    cutoff_hz: float = DEFAULT_CUTOFF_HZ
    config: Path | None = None  # base config (controller section kept); default: --out if it exists
    out: Path | None = None
    prior: Path | None = None
    prior_weight: float = 0.0
    keep_arrays: bool = False  # keep per-log motion/wrench for plots
    bias: str = "shared"  # 'shared' (one sensor bias for all logs) | 'per-log'
    report: Path | None = None  # where --report writes (named in the diagnostics' warnings)
    validate_logs: list[Path] = field(default_factory=list)  # held out: predicted, not fitted (--validate)
    sensor_correction: bool = False  # fit the sensor's systematic errors jointly (--sensor-correction)


@dataclass
class PreparedLog:
    """One inertial log after checks, with what the report needs to say about it."""

    path: Path
    sha256: str
    samples: int
    used_samples: int
    rate_hz: float
    wrench_column: str
    sidecar: bool
    controller_payload: dict[str, Any] | None
    nan_rows: int
    notes: list[str]
    motion: Motion | None = None
    position: NDArray[np.float64] | None = None
    omega_raw: NDArray[np.float64] | None = None
    wrench_raw: NDArray[np.float64] | None = None
    wrench_filtered: NDArray[np.float64] | None = None
    valid: NDArray[np.bool_] | None = None
    bias: NDArray[np.float64] | None = None  # this log's own sensor bias (--bias per-log), N and N·m, {T}
    bias_std: NDArray[np.float64] | None = None
    joint_speed: NDArray[np.float64] | None = None  # actual_qd (N, 6), rad/s: the sensor correction's input
    cutoff_hz: float = DEFAULT_CUTOFF_HZ

    def summary(self) -> dict[str, Any]:
        out = {"path": str(self.path), "sha256": self.sha256, "samples": self.samples,
               "used_samples": self.used_samples, "rate_hz": round(self.rate_hz, 6),
               "wrench_column": self.wrench_column, "sidecar": self.sidecar,
               "controller_payload_added_back": self.controller_payload, "nan_rows_dropped": self.nan_rows,
               "notes": list(self.notes)}
        if self.bias is not None:
            out["bias"] = finite_plain(self.bias)
            out["bias_std"] = finite_plain(self.bias_std)
        return out


@dataclass
class FitResult:
    method: str
    params: InertialParams
    inertia_identified: bool
    uncertainty: DerivedUncertainty
    bias: NDArray[np.float64]
    bias_std: NDArray[np.float64]
    consistent: bool
    condition_number: float | None
    wls: InertialEstimate | None
    estimate: InertialEstimate | None
    paper: PaperResult | None
    logs: list[PreparedLog]
    coast_logs: list[dict[str, Any]]
    damping: DampingResult | None
    base: MockupConfig | None
    fallback: InertialParams
    notes: list[str]
    options: FitOptions
    covariance: dict[str, Any] = field(default_factory=dict)  # which covariance the 1σ come from, and its settings
    verdicts: dict[str, str] = field(default_factory=dict)  # ident.verdicts, per user-facing parameter
    residuals: list[NDArray[np.float64]] = field(default_factory=list)  # per log (N_used, 6), {T}, N and N·m
    diagnostics: list[ChannelDiagnostics] = field(default_factory=list)  # ident.diagnostics, per channel
    warnings: list[str] = field(default_factory=list)  # one line each (misfit the model lacks, poor prediction)
    validation: list[HeldOutScore] = field(default_factory=list)  # ident.validation, per --validate log
    static: StaticFit | None = None  # the static poses' own fit (ident.static_fit), when static logs were given
    static_logs: list[dict[str, Any]] = field(default_factory=list)
    sensor_correction: FittedCorrection | None = None  # --sensor-correction: fitted jointly with the payload
    correction_rms: dict[str, list[float]] = field(default_factory=dict)  # residual RMS per channel without/with it


def _drop_bad_timestamps(log: LogData, notes: list[str]) -> None:
    """Rows whose timestamp is not a number are dropped (a few) like NaN rows; then time must increase strictly."""
    t = log.time
    bad = ~np.isfinite(t)
    if bad.any():
        if bad.sum() > MAX_NAN_FRACTION * len(t):
            raise LogError(log.path, f"has {int(bad.sum())} non-finite timestamps")
        for name in list(log.columns):
            log.columns[name] = log.columns[name][~bad]
        notes.append(f"dropped {int(bad.sum())} rows without a timestamp")
        log.dropped_rows += int(bad.sum())
        t = log.time
    check_timestamps(log.path, t)


def _nan_mask(log: LogData, arrays: list[NDArray[np.float64]]) -> NDArray[np.bool_]:
    bad = np.zeros(len(log), dtype=bool)
    for a in arrays:
        bad |= ~np.all(np.isfinite(a.reshape(len(a), -1)), axis=1)
    return bad


def _implausible_wrench(wrench: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Rows whose force or torque exceeds :data:`MAX_FORCE_N` / :data:`MAX_TORQUE_NM` on some axis."""
    with np.errstate(invalid="ignore"):
        return (np.max(np.abs(wrench[:, :3]), axis=1) > MAX_FORCE_N) | (np.max(np.abs(wrench[:, 3:]), axis=1) > MAX_TORQUE_NM)


def _rows_at(mask: NDArray[np.bool_], shown: int = 3) -> str:
    """Where the ``mask`` rows are, as file rows (the header is row 1): ``rows 12, 40, 977, …``."""
    rows = np.flatnonzero(mask) + 2
    more = ", …" if len(rows) > shown else ""
    return ("row " if len(rows) == 1 else "rows ") + ", ".join(str(int(r)) for r in rows[:shown]) + more


def _fill_rows(t: NDArray[np.float64], a: NDArray[np.float64], bad: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Linear interpolation over dropped rows, only so the filter sees an unbroken series (they are not fitted)."""
    if not bad.any():
        return a
    out = a.copy()
    good = ~bad
    flat = out.reshape(len(out), -1)
    for j in range(flat.shape[1]):
        flat[bad, j] = np.interp(t[bad], t[good], flat[good, j])
    return out


def choose_wrench(header: list[str], choice: str, path: Path) -> str:
    has = {name: f"{name}_0" in header for name in ("ft_raw_wrench", "actual_TCP_force")}
    if choice == "auto":
        if has["ft_raw_wrench"]:
            return "ft_raw_wrench"
        if has["actual_TCP_force"]:
            return "actual_TCP_force"
        raise LogError(path, "has no wrench column (ft_raw_wrench_* or actual_TCP_force_*)",
                       "record getFtRawWrench or getActualTCPForce")
    if not has[choice]:
        raise LogError(path, f"has no column {choice}_0", f"pick another --wrench (present: "
                       f"{', '.join(k for k, v in has.items() if v) or 'none'})")
    return choice


def is_controller_log(header: list[str]) -> bool:
    return all(c in header for c in CONTROLLER_COLUMNS)


@dataclass
class _ColumnPlan:
    """Which columns of one log the fit reads, chosen from its header and the fit options."""

    pose: str
    wrench: str
    analytic: bool
    """The sweep's analytic command (``commanded_pose``, ``_twist``, ``_accel``) is the motion."""
    use_speed: bool
    """The logged ``actual_TCP_speed`` is read (the motion itself, or the paper method's measured ω)."""
    joint_speed: bool

    def wanted(self) -> list[str]:
        return [self.pose, self.wrench] + (["actual_TCP_speed"] if self.use_speed else []) + \
            (["commanded_twist", "commanded_accel"] if self.analytic else []) + \
            (["actual_qd"] if self.joint_speed else [])


def _plan_columns(path: Path, options: FitOptions) -> _ColumnPlan:
    header = read_header(path)
    wrench_col = choose_wrench(header, options.wrench, path)
    # --motion commanded: the sweep's own analytic command when the log carries it (the paper's variant), else the
    # controller's target pose, differentiated.
    analytic = options.motion == "commanded" and all(f"{c}_0" in header for c in ANALYTIC_COMMAND_COLUMNS)
    pose_col = "commanded_pose" if analytic else ("target_TCP_pose" if options.motion == "commanded" else "actual_TCP_pose")
    if f"{pose_col}_0" not in header:
        raise LogError(path, f"has no column {pose_col}_0",
                       "the fit needs the flange pose" + (" (or use --motion actual)" if options.motion == "commanded" else ""))
    # The measured twist: the motion itself with --motion actual; with the analytic command, only the paper method's
    # measured angular velocity (Section 2.2 differentiates the robot's own reading for the inertia).
    use_speed = (options.motion == "actual" or analytic) and "actual_TCP_speed_0" in header
    if options.sensor_correction and "actual_qd_0" not in header:
        raise LogError(path, "has no actual_qd columns: the sensor correction is a model in the joint speeds",
                       "record with `ident sweep` (it logs actual_qd), or drop --sensor-correction")
    return _ColumnPlan(pose_col, wrench_col, analytic, use_speed, options.sensor_correction)


@dataclass
class _Series:
    """One log's series on its time base ``t`` (s): flange pose, wrench (N, N·m), optional TCP and joint speeds and
    analytic command, and the rows that are not measurements (``bad``: dropped or filled)."""

    t: NDArray[np.float64]
    pose: NDArray[np.float64]
    wrench: NDArray[np.float64]
    speed: NDArray[np.float64] | None
    qd: NDArray[np.float64] | None
    command: tuple[NDArray[np.float64], NDArray[np.float64]] | None
    bad: NDArray[np.bool_] | None = None


def _fill_bad_rows(path: Path, log: LogData, s: _Series, wrench_col: str, notes: list[str]) -> None:
    """Rows with NaN or a wrench no UR10e reading reaches are interpolated over (``s.bad``); too many is an error."""
    nonfinite = _nan_mask(log, [a for a in (s.pose, s.wrench, s.speed, s.qd) if a is not None])
    absurd = _implausible_wrench(s.wrench) & ~nonfinite
    bad = nonfinite | absurd
    n = len(s.t)
    if int(bad.sum()) > MAX_NAN_FRACTION * n:
        limit = f"at most {100 * MAX_NAN_FRACTION:g} % are dropped"
        if absurd.sum() >= nonfinite.sum():
            peak = float(np.max(np.abs(s.wrench[absurd][:, :3])))
            raise LogError(path, f"has {int(absurd.sum())} rows with a wrench beyond {MAX_FORCE_N:g} N or "
                           f"{MAX_TORQUE_NM:g} N·m (peak force {peak:.3g} N; {_rows_at(absurd)}), which no UR10e "
                           f"reading reaches; {limit}", f"is {wrench_col} in N and N·m?")
        raise LogError(path, f"has {int(nonfinite.sum())} rows with NaN, inf or missing values "
                       f"({100 * nonfinite.sum() / n:.1f} % of {n}; {_rows_at(nonfinite)}); {limit}",
                       "check the recording")
    if nonfinite.any():
        notes.append(f"dropped {int(nonfinite.sum())} rows with NaN values")
    if absurd.any():
        notes.append(f"dropped {int(absurd.sum())} rows with a wrench beyond {MAX_FORCE_N:g} N or {MAX_TORQUE_NM:g} N·m")
    if bad.any():
        s.pose = _fill_rows(s.t, s.pose, bad)
        s.wrench = _fill_rows(s.t, s.wrench, bad)
        s.speed = _fill_rows(s.t, s.speed, bad) if s.speed is not None else None
        s.qd = _fill_rows(s.t, s.qd, bad) if s.qd is not None else None
    s.bad = bad


def _fill_missed(s: _Series, rate: float, notes: list[str]) -> NDArray[np.bool_]:
    """Missed cycles (a client that fell behind the robot) back onto the grid, so the filter sees an unbroken series;
    the filled rows are interpolated, not measured: the mask returned marks them, to be filtered through, not fitted."""
    assert s.bad is not None
    logged_time = s.t
    extra = [a for a in (s.speed, s.qd) if a is not None] + (list(s.command) if s.command is not None else [])
    s.t, s.pose, filled_cols, n_filled = fill_missed_cycles(s.t, s.pose, s.wrench, s.bad.astype(float), *extra)
    missed = np.zeros(len(s.t), dtype=bool)
    if n_filled:
        logged = np.zeros(len(s.t), dtype=bool)
        logged[cycle_indices(logged_time)[0]] = True  # type: ignore[index]
        missed = ~logged
        s.wrench, bad_f, *rest = filled_cols
        s.bad = bad_f > 0.5
        s.speed = rest.pop(0) if s.speed is not None else None
        s.qd = rest.pop(0) if s.qd is not None else None
        s.command = (rest[0], rest[1]) if s.command is not None else None
        notes.append(f"{n_filled} missed cycles ({100 * n_filled / len(s.t):.1f} %) filled back onto the "
                     f"{rate:.4g} Hz grid for the filter; they are not fitted")
    return missed


def _add_back_controller_payload(path: Path, meta: dict[str, Any] | None, s: _Series,
                                 notes: list[str]) -> dict[str, Any] | None:
    """``actual_TCP_force`` has the controller's configured payload taken off: its gravity (world frame, cog in
    ``{T}``: force ``m·g``, torque ``(R·c) × m·g``) is added back. Returns the payload as ``{mass, cog}`` or ``None``."""
    payload_cfg = (meta or {}).get("controller_payload")
    if meta is None:
        notes.append("no sidecar: assumed no payload was configured on the controller (payload 0)")
    elif payload_cfg is None:
        notes.append("the sidecar names no controller_payload: assumed payload 0 on the controller")
    if not payload_cfg:
        return payload_cfg
    try:
        pm = float(payload_cfg.get("mass", 0.0))
        pc = np.asarray(payload_cfg.get("cog", payload_cfg.get("com", [0, 0, 0])), dtype=float).reshape(3)
    except (TypeError, ValueError, AttributeError):
        raise LogError(path, f"sidecar controller_payload is not {{mass: kg, cog: [x, y, z] m}}: {payload_cfg!r}") from None
    if pm != 0.0:
        rot = rotvec_to_matrix_batch(s.pose[:, 3:])
        force = pm * GRAVITY
        c_w = rot @ pc
        s.wrench = s.wrench + np.hstack([np.broadcast_to(force, (len(s.t), 3)), np.cross(c_w, force)])
        notes.append(f"added back the controller payload's gravity (mass {pm:g} kg, cog {pc.tolist()} m)")
    return {"mass": pm, "cog": pc.tolist()}


def prepare_log(path: Path, options: FitOptions) -> PreparedLog:
    """Read the needed columns of one log, check them and compute its filtered motion and wrench."""
    plan = _plan_columns(path, options)
    log = read_log(path, columns=plan.wanted(), check_time=False)
    notes = list(log.notes)
    _drop_bad_timestamps(log, notes)
    rate = check_rate(log)
    s = _Series(log.time, log.vector(plan.pose, 6), log.vector(plan.wrench, 6),
                log.vector("actual_TCP_speed", 6) if plan.use_speed else None,
                log.vector("actual_qd", 6) if plan.joint_speed else None,
                (log.vector("commanded_twist", 6), log.vector("commanded_accel", 6)) if plan.analytic else None)
    if not plan.use_speed and options.motion == "actual":
        notes.append("no actual_TCP_speed: velocities differentiated from the pose")
    if options.motion == "commanded":
        notes.append("motion from the sweep's analytic command (commanded_pose, _twist, _accel): it leads the arm by "
                     "the servo lag" if plan.analytic else "motion from target_TCP_pose, differentiated (the log has "
                     "no commanded_* columns)")
    _fill_bad_rows(path, log, s, plan.wrench, notes)
    missed = _fill_missed(s, rate, notes)
    payload_cfg = _add_back_controller_payload(path, log.meta, s, notes) if plan.wrench == "actual_TCP_force" else None
    prepared = prepare_arrays(path, s.t, s.pose, s.wrench, s.speed, rate, options.cutoff_hz, s.bad, notes,
                              sha256_file(path), plan.wrench, log.meta is not None, payload_cfg, s.command)
    prepared.joint_speed = s.qd
    if missed.any():
        assert prepared.valid is not None
        prepared.valid &= ~missed
        prepared.used_samples = int(prepared.valid.sum())
    return prepared


def prepare_arrays(path: Path, t: NDArray[np.float64], pose: NDArray[np.float64], wrench: NDArray[np.float64],
                   speed: NDArray[np.float64] | None, rate: float, cutoff_hz: float = DEFAULT_CUTOFF_HZ,
                   bad: NDArray[np.bool_] | None = None, notes: list[str] | None = None, sha256: str = "",
                   wrench_col: str = "ft_raw_wrench", sidecar: bool = False,
                   payload_cfg: dict[str, Any] | None = None,
                   command: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None) -> PreparedLog:
    """Filtered motion and wrench of one log's arrays (already checked; ``bad`` rows were filled and are left out).

    ``path`` only names the data in messages. Used by :func:`prepare_log` and by benchmarks that skip files.
    """
    if not cutoff_hz < 0.5 * rate:
        # lowpass() would pass the data through unfiltered: the cutoff asked for means nothing at this rate.
        raise LogError(path, f"--cutoff {cutoff_hz:g} Hz is not below this log's Nyquist rate ({0.5 * rate:g} Hz, "
                             f"half its {rate:g} Hz sample rate), so nothing would be filtered; choose a cutoff "
                             f"below {0.5 * rate:g} Hz (default {DEFAULT_CUTOFF_HZ:g})")
    notes = [] if notes is None else notes
    bad = np.zeros(len(t), dtype=bool) if bad is None else bad
    nan_rows = int(bad.sum())
    if command is not None:
        motion = commanded_motion(t, pose, command[0], command[1], rate, cutoff_hz)
    else:
        motion = estimate_motion(t, pose, speed, rate, cutoff_hz)
    valid = motion.valid.copy()
    if nan_rows:
        # Dropped rows and the filter's reach around them stay out of the fit.
        e = edge_samples(rate, cutoff_hz)
        grow = np.convolve(bad.astype(float), np.ones(2 * e + 1), mode="same") > 0
        valid &= ~grow
    if valid.sum() < max(50, MIN_DURATION_S * rate):
        if nan_rows and motion.valid.sum() >= max(50, MIN_DURATION_S * rate):
            raise LogError(path, f"has {nan_rows} unusable rows (NaN, inf or an implausible wrench) spread through "
                           f"the log ({_rows_at(bad)}): without them and the filter's reach of "
                           f"{edge_samples(rate, cutoff_hz)} samples around each, {int(valid.sum())} of {len(t)} "
                           f"samples are left", "record again, or cut the log to a stretch without them")
        raise LogError(path, f"is too short: {len(t)} samples ({t[-1] - t[0]:.2f} s at {rate:.4g} Hz), "
                       f"{int(valid.sum())} usable after the filter's edges", "record at least a few seconds of sweep")
    wrench_f = lowpass(wrench, rate, cutoff_hz)
    omega_raw = speed[:, 3:] if speed is not None else angular_velocity_from_rotations(motion.rotation, t)
    a_max = float(np.max(np.linalg.norm(motion.accel[valid], axis=1)))
    al_max = float(np.max(np.linalg.norm(motion.alpha[valid], axis=1)))
    prepared = PreparedLog(path, sha256, len(t), int(valid.sum()), rate, wrench_col, sidecar, payload_cfg, nan_rows, notes, motion, pose[:, :3].copy(), omega_raw, wrench, wrench_f, valid, cutoff_hz=cutoff_hz)
    prepared.notes.append(f"peak |a_o| {a_max:.3g} m/s², peak |α| {al_max:.3g} rad/s²")
    if a_max < MIN_ACCEL and al_max < MIN_ALPHA:
        prepared.notes.append("no excitation")
    return prepared


def filtered_correction_features(prepared: PreparedLog, velocity_tolerance: float) -> NDArray[np.float64]:
    """The sensor correction's features ``z`` ``(N, 15)`` of a log, through the same zero-phase filter as its wrench
    (the fit compares filtered with filtered)."""
    assert prepared.joint_speed is not None and prepared.motion is not None
    z = correction_features(prepared.joint_speed, gravity_direction_tcp(prepared.motion.rotation), velocity_tolerance)
    return lowpass(z, prepared.rate_hz, prepared.cutoff_hz)


def accumulate(prepared: PreparedLog, ne: NormalEquations, chunk: int = CHUNK,
               corrections: list[CorrectionEquations] | None = None) -> None:
    """Add one log's valid samples to the normal equations, ``chunk`` samples at a time (and to the sensor
    correction's, one per candidate ε, when given)."""
    m = prepared.motion
    assert m is not None and prepared.valid is not None
    idx = np.flatnonzero(prepared.valid)
    feats = [filtered_correction_features(prepared, c.velocity_tolerance) for c in corrections or []]
    for s in range(0, len(idx), chunk):
        k = idx[s:s + chunk]
        rot = m.rotation[k]
        rows = tcp_regressor_rows(rot, m.accel[k], m.omega[k], m.alpha[k])
        # Sensor frame: where the noise lives per channel; the rotation goes onto the 6-vector, not the regressor.
        w_f, w_r = wrench_world_to_tcp(rot, prepared.wrench_filtered[k]), wrench_world_to_tcp(rot, prepared.wrench_raw[k])
        ne.add_rows(rows, w_f, w_r)
        for c, z in zip(corrections or [], feats):
            c.add_rows(z[k], rows, w_f, w_r)


def subtract_correction(prepared: PreparedLog, coefficients: NDArray[np.float64], velocity_tolerance: float) -> None:
    """Take the fitted correction ``B·K·z`` out of a log's wrench: with the filtered features from the filtered
    wrench (as fitted), with the raw ones from the raw wrench (whose Coulomb steps the filter would smear)."""
    m = prepared.motion
    assert m is not None and prepared.joint_speed is not None
    assert prepared.wrench_raw is not None and prepared.wrench_filtered is not None
    r = m.rotation
    z_raw = correction_features(prepared.joint_speed, gravity_direction_tcp(r), velocity_tolerance)
    for name, z in (("wrench_raw", z_raw), ("wrench_filtered", lowpass(z_raw, prepared.rate_hz, prepared.cutoff_hz))):
        setattr(prepared, name, getattr(prepared, name) - tcp_wrench_to_world(r, z @ coefficients.T))


def scores_and_residuals(prepared: PreparedLog, theta: NDArray[np.float64], weights: NDArray[np.float64],
                         free: NDArray[np.bool_], per_log: NormalEquations | None = None,
                         chunk: int = CHUNK) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One log's per-sample score ``s_k = Σ_j q_j Y_kj[free]ᵀ e_kj`` ``(N, n_free)`` and residual ``e`` ``(N, 6)``
    of the unfiltered wrench in ``{T}`` (N, N·m) against the fitted model, on the samples the fit used.

    With ``per_log`` (this log's own normal equations, ``--bias per-log``) the log's own offsets are taken out of the
    residual and its mean regressor out of the score, as the concentrated fit does."""
    m = prepared.motion
    assert m is not None and prepared.valid is not None
    idx = np.flatnonzero(prepared.valid)
    th = theta.copy()
    mean_rows = offsets = None
    if per_log is not None:
        th[N_INERTIAL:] = 0.0
        n = per_log.samples
        mean_rows = np.array([per_log.a[j][N_INERTIAL + j] / n for j in range(6)])
        offsets = np.array([per_log.b[j][N_INERTIAL + j] / n - mean_rows[j] @ th for j in range(6)])
    fidx = np.flatnonzero(free)
    scores = np.zeros((len(idx), len(fidx)))
    resid = np.zeros((len(idx), 6))
    for s in range(0, len(idx), chunk):
        k = idx[s:s + chunk]
        rot = m.rotation[k]
        rows = tcp_regressor_rows(rot, m.accel[k], m.omega[k], m.alpha[k])
        # The unfiltered wrench: the same zero-frequency content of the score as the filtered one (unit DC gain,
        # slowly varying regressor) without the filter's own correlation, so the batches can be short.
        w_t = wrench_world_to_tcp(rot, prepared.wrench_raw[k])
        for j in range(6):
            e = w_t[:, j] - th @ rows[j]
            y = rows[j][fidx]
            if offsets is not None:
                e = e - offsets[j]
                y = y - mean_rows[j][fidx, None]
            resid[s:s + len(k), j] = e
            scores[s:s + len(k)] += weights[j] * (y * e).T
    return scores, resid


def robust_covariance(prepared: list[PreparedLog], est: InertialEstimate, info: NDArray[np.float64],
                      per_log_ne: list[NormalEquations] | None) -> tuple[NDArray[np.float64], RobustCovariance,
                                                                        list[NDArray[np.float64]]]:
    """The HAC covariance of ``est`` (:mod:`ident.covariance`) from the logs' scores; NaN where not free.
    Also returns each log's residual series (for the diagnostics)."""
    q = 1.0 / est.noise_std**2
    free = np.isfinite(np.diag(est.cov))
    scores, resids = [], []
    for i, pl in enumerate(prepared):
        sc, e = scores_and_residuals(pl, est.theta, q, free, per_log_ne[i] if per_log_ne else None)
        scores.append(sc)
        resids.append(e)
    fidx = np.flatnonzero(free)
    sub = info[np.ix_(fidx, fidx)]
    d = np.sqrt(np.diag(sub))
    h_inv = np.linalg.inv(sub / np.outer(d, d)) / np.outer(d, d)
    rc = hac_covariance(h_inv, scores, resids)
    cov = np.full(est.cov.shape, np.nan)
    cov[np.ix_(fidx, fidx)] = rc.cov
    return cov, rc, resids


STATIC_COLUMN = "static_pose_index"
"""The column that makes a log a static-pose log (``ident sweep --static``, :mod:`ident.static_sweep`)."""


def is_static_log(header: list[str]) -> bool:
    return STATIC_COLUMN in header


def read_static_log(path: Path, options: FitOptions) -> tuple[list[Any], dict[str, Any]]:
    """One static log's per-pose means (:func:`ident.static_fit.pose_means`, wrench in ``{T}``) and a summary."""
    header = read_header(path)
    wrench_col = choose_wrench(header, options.wrench, path)
    if wrench_col == "actual_TCP_force":
        raise LogError(path, "static poses need ft_raw_wrench (the payload wizard's raw reading)",
                       "record getFtRawWrench, or use --wrench auto")
    if "actual_TCP_pose_0" not in header:
        raise LogError(path, "has no column actual_TCP_pose_0", "the static fit needs the flange orientation")
    log = read_log(path, columns=["actual_TCP_pose", wrench_col, STATIC_COLUMN])
    index = log.scalar(STATIC_COLUMN)
    pose = log.vector("actual_TCP_pose", 6)
    wrench = log.vector(wrench_col, 6)
    ok = np.all(np.isfinite(pose), axis=1) & np.all(np.isfinite(wrench), axis=1) & ~_implausible_wrench(wrench)
    holds = []
    for k in sorted(set(int(i) for i in index[np.isfinite(index)] if i >= 0)):
        rows = (index == k) & ok
        if rows.sum() < 10:
            continue
        rot = rotvec_to_matrix_batch(pose[rows, 3:])
        holds.append((rot, wrench_world_to_tcp(rot, wrench[rows])))
    means = pose_means(holds) if len(holds) >= 3 else []
    if len(means) < 3:
        raise LogError(path, f"has {len(means)} usable static poses", "record at least 3 (ident sweep --static)")
    return means, {"path": str(path), "sha256": sha256_file(path), "static_poses": len(means),
                   "wrench_column": wrench_col, "samples": int(len(index))}


def fuse_static(est: InertialEstimate, static: StaticFit) -> None:
    """Combine the dynamic estimate with the static poses' (independent data): information-weighted,
    ``θ = (H_d + H_s)⁻¹ (H_d θ_d + H_s θ_s)`` over the parameters the dynamic fit determines, ``H = Σ⁻¹``,
    with ``H_s`` the static fit's information on m, m·c and the bias; the covariance is ``(H_d + H_s)⁻¹``."""
    free = np.isfinite(np.diag(est.cov))
    fidx = np.flatnonzero(free)
    pos = {int(i): n for n, i in enumerate(fidx)}
    h_d = np.linalg.inv(est.cov[np.ix_(fidx, fidx)])
    h_s = np.zeros_like(h_d)
    theta_s = np.zeros(len(fidx))
    sidx = [pos[int(i)] for i in STATIC_INDEX]
    h_s[np.ix_(sidx, sidx)] = np.linalg.inv(static.cov)
    theta_s[sidx] = static.theta
    cov = np.linalg.inv(h_d + h_s)
    theta = est.theta.copy()
    theta[fidx] = cov @ (h_d @ est.theta[fidx] + h_s @ theta_s)
    full = np.full(est.cov.shape, np.nan)
    full[np.ix_(fidx, fidx)] = 0.5 * (cov + cov.T)
    est.theta, est.cov = theta, full
    est.params = InertialParams.from_vector(theta[:N_INERTIAL])
    est.consistent = est.params.is_physically_consistent()


DIAGNOSTIC_SAMPLES = 20_000
"""Samples per log the diagnostics look at (a longer log is decimated for them; the fit uses every sample)."""
RESIDUAL_FIGURE = "residual_diagnostics.png"


def log_signals(prepared: PreparedLog, residual: NDArray[np.float64]) -> LogSignals:
    """The diagnostics' inputs for one log (:class:`ident.diagnostics.LogSignals`) on the residual's samples:
    the fitted prediction is the unfiltered wrench in ``{T}`` minus the residual (so a per-log bias is in it)."""
    m = prepared.motion
    assert m is not None and prepared.valid is not None and prepared.wrench_raw is not None
    idx = np.flatnonzero(prepared.valid)
    prediction = wrench_world_to_tcp(m.rotation[idx], prepared.wrench_raw[idx]) - residual
    step = max(1, int(math.ceil(len(idx) / DIAGNOSTIC_SAMPLES)))
    # The rate probe is differentiated at the full rate, before any decimation.
    rate = np.gradient(prediction, m.time[idx], axis=0) if len(idx) > 2 else np.zeros_like(prediction)
    k = idx[::step]
    return LogSignals(m.time[k], residual[::step], tcp_regressor_rows(m.rotation[k], m.accel[k], m.omega[k], m.alpha[k]),
                      prediction[::step], rate[::step], m.rotation[k], m.velocity[k], m.omega[k])


def residual_diagnostics(prepared: list[PreparedLog], residuals: list[NDArray[np.float64]], est: InertialEstimate,
                         report: Path | None) -> tuple[list[ChannelDiagnostics], list[str]]:
    """Per-channel diagnostics of the fit's residuals and the warnings for structure the model lacks."""
    signals = [log_signals(p, e) for p, e in zip(prepared, residuals)]
    diags = diagnose(signals, est.noise_std)
    figure = (str(Path(report) / RESIDUAL_FIGURE) if report is not None
              else f"the residual figure (ident fit --report DIR: DIR/{RESIDUAL_FIGURE})")
    return diags, warning_lines(diags, figure)


def validation_figure(log: Path) -> str:
    return f"validation_{Path(log).stem}.png"


def validate_held_out(paths: list[Path], options: FitOptions, params: InertialParams,
                      noise_std: NDArray[np.float64], correction: FittedCorrection | None = None
                      ) -> tuple[list[HeldOutScore], list[str]]:
    """Each held-out log read and filtered like a training log, predicted from ``params`` (and the sensor
    correction, when fitted) with its own bias (:mod:`ident.validation`); the warnings for those predicted worse
    than a constant."""
    scores, warnings = [], []
    for path in paths:
        pl = prepare_log(Path(path), options)
        if correction is not None:
            subtract_correction(pl, correction.model.coefficients, correction.model.velocity_tolerance)
        m = pl.motion
        assert m is not None and pl.valid is not None and pl.wrench_filtered is not None
        k = np.flatnonzero(pl.valid)
        sc = score_held_out(pl.path.name, m.rotation[k], m.accel[k], m.omega[k], m.alpha[k], pl.wrench_filtered[k],
                            params.to_vector(), noise_std, pl.rate_hz, options.cutoff_hz, m.time[k] - m.time[0],
                            keep=options.keep_arrays)
        scores.append(sc)
        if sc.flagged:
            figure = (str(Path(options.report) / validation_figure(path)) if options.report is not None
                      else "the validation figure (ident fit --report DIR)")
            warnings.append(held_out_warning(sc, figure))
    return scores, warnings


def release_arrays(prepared: PreparedLog) -> None:
    prepared.motion = prepared.position = prepared.omega_raw = prepared.joint_speed = None
    prepared.wrench_raw = prepared.wrench_filtered = prepared.valid = None




def load_base(options: FitOptions) -> MockupConfig | None:
    """The config whose controller section is kept: --config, else the existing --out file, else None."""
    if options.config is not None:
        return load_mockup(options.config)
    if options.out is not None and Path(options.out).exists():
        try:
            return load_mockup(options.out)
        except ConfigError as exc:
            # Falling back to the defaults here would silently replace the user's controller section.
            raise ConfigError(exc.path, exc.key, f"the existing --out config cannot be kept: {exc.problem}",
                              "repair it, pass --config FILE to take the controller section from another file, "
                              "or --out a new path") from None
    return None


@dataclass
class _LogSet:
    """The logs of one fit, sorted by what they carry."""

    inertial: list[Path]
    static: list[Path]
    coast: list[Path]


def _sort_logs(options: FitOptions, notes: list[str]) -> _LogSet:
    """Sweeps, static poses and controller logs (damping only); the held-out logs checked to be predictable."""
    logs = _LogSet([], [], [Path(p) for p in options.coast_logs])
    for p in options.logs:
        path = Path(p)
        if not path.is_file():
            raise LogError(path, "file not found", "check the path")
        header = read_header(path)
        if is_controller_log(header):
            logs.coast.append(path)
            notes.append(f"{path.name}: a controller log (operator pushes act on the mock-up): used for damping only")
        elif is_static_log(header):
            logs.static.append(path)
        else:
            logs.inertial.append(path)
    for p in options.validate_logs:
        path = Path(p)
        if not path.is_file():
            raise LogError(path, "file not found (--validate)", "check the path")
        if any(path.resolve() == Path(q).resolve() for q in options.logs):
            raise LogError(path, "is both fitted and held out (--validate)", "hold out a log the fit does not use")
        if is_controller_log(read_header(path)):
            raise LogError(path, "is a controller log: operator pushes act on it, it cannot be predicted (--validate)",
                           "hold out a sweep log")
    return logs


@dataclass
class _SweepEquations:
    """The sweeps prepared and their normal equations (one bias, or each log's bias concentrated out)."""

    prepared: list[PreparedLog]
    ne: NormalEquations
    per_log_ne: list[NormalEquations]
    corrections: list[CorrectionEquations] | None


def _sweep_equations(paths: list[Path], options: FitOptions, notes: list[str]) -> _SweepEquations:
    per_log = options.bias == "per-log"
    corrections: list[CorrectionEquations] | None = None
    if options.sensor_correction:
        if per_log or options.method == "paper":
            raise LogError("--sensor-correction", "is fitted jointly with one shared sensor bias by wls or consistent",
                           "drop --bias per-log / --method paper")
        corrections = [CorrectionEquations(eps) for eps in VELOCITY_TOLERANCES]
    eq = _SweepEquations([], NormalEquations(), [], corrections)
    for path in paths:
        pl = prepare_log(path, options)
        rate = pl.rate_hz
        if eq.prepared and abs(rate - eq.prepared[0].rate_hz) > 1e-3 * rate:
            notes.append(f"{path.name} is at {rate:.4g} Hz, {eq.prepared[0].path.name} at "
                         f"{eq.prepared[0].rate_hz:.4g} Hz: each log is filtered at its own rate")
        sub = NormalEquations()
        accumulate(pl, sub, corrections=corrections)
        if per_log:
            # Each log's bias concentrated out of its own equations: the joint fit with one bias per log.
            eq.per_log_ne.append(sub)
            eq.ne.merge(sub.without_offsets())
        else:
            eq.ne.merge(sub)
        eq.prepared.append(pl)
    return eq


@dataclass
class _SweepFit:
    """What the sweeps give: the estimates, their robust covariance, the residuals and what they say."""

    wls: InertialEstimate | None = None
    est: InertialEstimate | None = None
    paper: PaperResult | None = None
    robust: RobustCovariance | None = None
    residuals: list[NDArray[np.float64]] = field(default_factory=list)
    diagnostics: list[ChannelDiagnostics] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    correction: FittedCorrection | None = None
    correction_rms: dict[str, list[float]] = field(default_factory=dict)


def _fit_sweeps(eq: _SweepEquations, options: FitOptions, fallback: InertialParams, prior: InertialParams | None,
                notes: list[str]) -> _SweepFit:
    """WLS (and the consistent fit), the joint sensor correction, the HAC covariance, diagnostics, the paper fit."""
    out = _SweepFit()
    prepared, ne = eq.prepared, eq.ne
    if not prepared:
        return out
    excited = [p for p in prepared if "no excitation" not in p.notes]
    if not excited:
        raise LogError(", ".join(str(p.path) for p in prepared), "has no excitation (the payload hardly moves: "
                       f"peak acceleration below {MIN_ACCEL} m/s² and {MIN_ALPHA} rad/s²)",
                       "run identification sweeps (`ident sweep`)")
    for p in prepared:
        if p not in excited:
            notes.append(f"{p.path.name}: no excitation; it only helps the bias estimate")
    names = ", ".join(str(p.path) for p in prepared)
    try:
        conc = chi2_by_eps = None
        if eq.corrections is not None:
            rms_before = np.sqrt(ne.rss(fit_wls(ne, fallback).theta, raw=True) / max(ne.samples, 1))
            conc, chi2_by_eps = _concentrated(ne, eq.corrections, fallback)
            ne = conc.ne
        wls = fit_wls(ne, fallback)
        est = wls
        if options.method == "consistent":
            est = fit_consistent(ne, wls, fallback, prior, options.prior_weight)
    except IdentificationError as exc:
        raise LogError(names, str(exc)) from None
    if conc is not None:
        # The residuals, scores and diagnostics below are those of the joint fit: the correction at θ̂ out.
        first = solve_correction(conc, est.theta, est.cov, est.noise_std)
        for p in prepared:
            subtract_correction(p, first.model.coefficients, first.model.velocity_tolerance)
    # Coloured noise and misfit: the sandwich covariance replaces the white-noise one for every estimator.
    robust_cov, out.robust, out.residuals = robust_covariance(
        prepared, est, ne.information(1.0 / est.noise_std**2), eq.per_log_ne if options.bias == "per-log" else None)
    wls.cov = robust_cov
    est.cov = robust_cov.copy()
    out.wls, out.est = wls, est
    if conc is not None:
        out.correction = solve_correction(conc, est.theta, est.cov, est.noise_std, out.robust.inflation, chi2_by_eps)
        rms_after = np.sqrt(np.mean(np.vstack(out.residuals) ** 2, axis=0))
        out.correction_rms = {"without": [float(x) for x in rms_before], "with": [float(x) for x in rms_after]}
        notes.append(f"sensor correction fitted jointly (ε = {conc.eqs.velocity_tolerance:g} rad/s of "
                     f"{', '.join(f'{e:g}' for e in VELOCITY_TOLERANCES)}; "
                     f"{sum(out.correction.ranks)} of {6 * CORRECTION_FEATURES} terms' directions determined)")
    out.diagnostics, out.warnings = residual_diagnostics(prepared, out.residuals, est, options.report)
    if options.method == "paper":
        sweeps = [PaperSweep(p.path.name, p.motion.time, p.motion.rotation, p.position, p.motion.accel,
                             p.omega_raw, p.wrench_raw, p.valid, p.wrench_filtered) for p in prepared]  # type: ignore[union-attr]
        try:
            out.paper = fit_paper(sweeps)
        except ValueError as exc:
            raise LogError(names, str(exc)) from None
    if not options.keep_arrays:
        for p in prepared:
            release_arrays(p)
    return out


def _fit_static_logs(paths: list[Path], options: FitOptions, est: InertialEstimate | None,
                     notes: list[str]) -> tuple[StaticFit | None, list[dict[str, Any]]]:
    """The static poses' own fit, fused into the sweeps' estimate ``est`` when there is one."""
    if not paths:
        return None, []
    if options.method == "paper" or options.bias == "per-log":
        raise LogError(paths[0], "static poses go with --method wls or consistent and one shared bias",
                       "drop --method paper / --bias per-log, or fit the static log on its own")
    means, summaries = [], []
    for path in paths:
        m_k, summ = read_static_log(path, options)
        means += m_k
        summaries.append(summ)
    try:
        static = fit_static(means)
    except ValueError as exc:
        raise LogError(", ".join(map(str, paths)), str(exc)) from None
    if est is not None:
        fuse_static(est, static)
        notes.append(f"{len(means)} static poses fused with the sweeps' fit (information-weighted; their own "
                     f"fit: mass {static.mass:.4f} kg, Birge ratio {static.birge:.2f})")
    else:
        notes.append(f"{len(means)} static poses alone: mass, CoM and sensor bias from gravity (Birge ratio "
                     f"{static.birge:.2f}); the inertia is kept from the prior or the existing config")
    return static, summaries


@dataclass
class _Payload:
    """The fit's answer: the body, whether its inertia was identified, its 1σ and the sensor bias."""

    params: InertialParams
    inertia_ok: bool
    derived: DerivedUncertainty
    bias: NDArray[np.float64]
    bias_std: NDArray[np.float64]
    consistent: bool
    cond: float | None


def _nan_derived(params: InertialParams, identified: NDArray[np.bool_]) -> DerivedUncertainty:
    return propagate_uncertainty(params, np.full((16, 16), np.nan), identified)


def _select_payload(sw: _SweepFit, eq: _SweepEquations, static: StaticFit | None, options: FitOptions,
                    fallback: InertialParams, prior: InertialParams | None, notes: list[str]) -> _Payload:
    """Which estimate is the answer: the static poses alone, the paper method's, the sweeps' (WLS or consistent,
    fused with any static poses), or the existing config's payload when nothing was fitted."""
    est, paper = sw.est, sw.paper
    if est is None and static is not None:
        keep = prior if prior is not None else fallback
        params = InertialParams(static.mass, static.com, keep.inertia)
        cov16 = np.full((16, 16), np.nan)
        cov16[np.ix_(STATIC_INDEX, STATIC_INDEX)] = static.cov
        derived = propagate_uncertainty(params, cov16, np.array([True] * 4 + [False] * 6))
        return _Payload(params, False, derived, static.bias.copy(), np.sqrt(np.diag(static.cov)[4:]),
                        params.is_physically_consistent(), None)
    if options.method == "paper" and paper is not None:
        params = paper.params(fallback.inertia)
        derived = _nan_derived(params, np.ones(10, dtype=bool))
        inertia_std = np.full((3, 3), np.nan)
        if paper.inertia_diag_std is not None:
            np.fill_diagonal(inertia_std, paper.inertia_diag_std)
        derived.mass_std, derived.com_std, derived.inertia_std = paper.mass_std, paper.com_std, inertia_std
        derived.principal_moments_std = np.full(3, np.nan)
        derived.principal_axes_std_rad = np.full(3, np.nan)
        notes += paper.notes
        return _Payload(params, paper.inertia_diag is not None, derived, paper.bias, np.full(6, np.nan),
                        params.is_physically_consistent(), sw.wls.condition_number if sw.wls else None)
    if est is not None:
        chosen = _Payload(est.params, est.inertia_identified, propagate_uncertainty(est.params, est.cov, est.identified),
                          est.bias, np.sqrt(np.abs(np.diag(est.cov)[N_INERTIAL:])), est.consistent,
                          est.condition_number)
        notes += est.notes
        if options.bias == "per-log":
            for pl, sub in zip(eq.prepared, eq.per_log_ne):
                pl.bias, pl.bias_std = sub.offsets(est.theta, est.cov, est.noise_std)
            chosen.bias, chosen.bias_std = np.full(6, np.nan), np.full(6, np.nan)
            notes.append(f"one sensor bias per log (--bias per-log, {len(eq.prepared)} logs): see each log's bias")
        return chosen
    derived = _nan_derived(fallback, np.zeros(10, dtype=bool))
    derived.mass_std, derived.com_std = float("nan"), np.full(3, np.nan)
    notes.append("no sweep logs: the payload is kept from the existing config")
    return _Payload(fallback, False, derived, np.full(6, np.nan), np.full(6, np.nan),
                    fallback.is_physically_consistent(), None)


def _covariance_and_verdicts(chosen: _Payload, sw: _SweepFit, static: StaticFit | None, options: FitOptions,
                             fallback: InertialParams, prior: InertialParams | None,
                             notes: list[str]) -> tuple[dict[str, Any], dict[str, str]]:
    """Which covariance the 1σ come from, and the verdict per parameter; an inertia the data do not determine is
    replaced by the prior's (else the existing config's) in ``chosen``."""
    covariance: dict[str, Any] = {"method": "none"}
    verdicts: dict[str, str] = {}
    robust, est = sw.robust, sw.est
    if robust is not None and options.method != "paper":
        assert est is not None
        covariance = {"method": "hac", "estimator": "overlapping batch means of the score (Bartlett kernel)",
                      "block_samples": robust.block, "dof": round(robust.dof, 1), "inflation": round(robust.inflation, 4),
                      "correlation_time_samples": [round(float(x), 2) for x in robust.correlation_time]}
        verdicts = parameter_verdicts(chosen.params, chosen.derived, not chosen.inertia_ok)
        if chosen.inertia_ok and verdicts["inertia"] == NOT_DETERMINED:
            # Not determined: keep the prior's (else the existing config's) inertia, never an arbitrary body.
            keep = prior if prior is not None else fallback
            chosen.params = InertialParams(chosen.params.mass, chosen.params.com, keep.inertia)
            chosen.inertia_ok = False
            ident_mask = est.identified.copy()
            ident_mask[4:N_INERTIAL] = False
            chosen.derived = propagate_uncertainty(chosen.params, est.cov, ident_mask)
            chosen.consistent = chosen.params.is_physically_consistent()
            notes.append("inertia not determined (1σ ≥ a third of the largest principal moment): kept from the "
                         + ("prior" if prior is not None else "existing config"))
    elif options.method == "paper":
        covariance = {"method": "paper-sandwich", "estimator": "batch means over 0.5 s (ident.paper_method)"}
    if static is not None:
        covariance = dict(covariance, static={"estimator": "per-pose means, their standard errors from each hold's "
                                              "autocorrelation, WLS scaled by the Birge ratio",
                                              "poses": static.poses, "birge_ratio": round(static.birge, 3)})
        if est is None:
            covariance["method"] = "static-wls"
            verdicts = parameter_verdicts(chosen.params, chosen.derived, True)
    return covariance, verdicts


def run_fit(options: FitOptions) -> FitResult:
    """The whole fit, in stages: sort the logs, the sweeps' equations and fits, the static poses, the answer, its
    covariance and verdicts, the held-out scores, the damping. Raises LogError/ConfigError (bad input) with the file
    named."""
    if options.method not in METHODS:
        raise ValueError(f"unknown method {options.method!r}")
    if not options.cutoff_hz > 0:
        raise LogError("--cutoff", f"must be > 0 Hz, got {options.cutoff_hz:g}")
    base = load_base(options)
    fallback = base.payload if base is not None else load_mockup(DEFAULT_MOCKUP).payload
    prior = load_mockup(options.prior).payload if options.prior is not None else None
    notes: list[str] = []
    logs = _sort_logs(options, notes)
    eq = _sweep_equations(logs.inertial, options, notes)
    sw = _fit_sweeps(eq, options, fallback, prior, notes)
    static, static_summ = _fit_static_logs(logs.static, options, sw.est, notes)
    chosen = _select_payload(sw, eq, static, options, fallback, prior, notes)
    covariance, verdicts = _covariance_and_verdicts(chosen, sw, static, options, fallback, prior, notes)
    validation: list[HeldOutScore] = []
    warnings = list(sw.warnings)
    if options.validate_logs:
        if sw.est is None:
            raise LogError("--validate", "held-out logs need a fit from sweep logs", "name sweep logs to fit")
        validation, held_warnings = validate_held_out(options.validate_logs, options, chosen.params,
                                                      sw.est.noise_std, sw.correction)
        warnings += held_warnings
    damping, coast_summ = None, []
    if logs.coast:
        ctrl = base.controller if base is not None else ControllerParams()
        damping, coast_summ = fit_damping_logs(logs.coast, ctrl, chosen.params.mass)
    return FitResult(
        method=options.method, params=chosen.params, inertia_identified=chosen.inertia_ok,
        uncertainty=chosen.derived, bias=chosen.bias, bias_std=chosen.bias_std, consistent=chosen.consistent,
        condition_number=chosen.cond, wls=sw.wls, estimate=sw.est, paper=sw.paper, logs=eq.prepared,
        coast_logs=coast_summ, damping=damping, base=base, fallback=fallback, notes=notes, options=options,
        covariance=covariance, verdicts=verdicts, residuals=sw.residuals, diagnostics=sw.diagnostics,
        warnings=warnings, validation=validation, static=static, static_logs=static_summ,
        sensor_correction=sw.correction, correction_rms=sw.correction_rms,
    )


def _concentrated(ne: NormalEquations, corrections: list[CorrectionEquations], fallback: InertialParams
                  ) -> tuple[Any, dict[float, float]]:
    """The payload's equations with the correction profiled out, for the ε of lowest joint χ² (at the paper's
    noise weights, the same for every candidate), and that χ² per candidate."""
    q0 = 1.0 / INITIAL_NOISE_STD**2
    best, chi2s = None, {}
    for c in corrections:
        conc = concentrate(ne, c)
        chi2s[c.velocity_tolerance] = chi2 = conc.ne.chi2(fit_wls(conc.ne, fallback).theta, q0)
        if best is None or chi2 < chi2s[best.eqs.velocity_tolerance]:
            best = conc
    assert best is not None
    return best, chi2s
