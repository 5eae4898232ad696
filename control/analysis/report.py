"""The validation report: load a controller log with its sidecar, run :mod:`control.analysis.validation`, write the folder.

The report folder holds ``report.md`` (Tables 2–4 style tables, notes, the figures), ``metrics.json`` (the
``--json`` object plus the notes and context) and the PNG figures of :mod:`control.analysis.figures`.
This module does the I/O; the analysis itself stays pure in :mod:`control.analysis.validation`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from control.config import DEFAULT_MOCKUP, ConfigError, ControllerParams, load_mockup
from control.logs import LogData, LogError, finite_plain, read_log
from control.payload import InertialParams
from control.analysis.validation import ValidationResult, metrics, summary_stats, validate
from control.analysis.wrench_estimate import EstimateInputs, PayloadStd


@dataclass
class LoadedLog:
    """A log and what the sidecar says produced it."""

    log: LogData
    payload: InertialParams
    params: ControllerParams
    initial_pose: NDArray[np.float64] | None
    rate_hz: float
    notes: list[str] = field(default_factory=list)
    bias: NDArray[np.float64] | None = None  # the run's static bias (N, N·m), sidecar bias.wrench
    estimate: EstimateInputs | None = None  # what push_phase's external-wrench estimate needs


REPORT_MD = "report.md"
METRICS_JSON = "metrics.json"
REPORT_FILES = (REPORT_MD, METRICS_JSON)
"""What :func:`write_report` writes besides the figures; a folder holding either holds a report."""


def _config_from_meta(meta: dict[str, Any], log_path: Path, notes: list[str]) -> tuple[InertialParams, ControllerParams]:
    """The payload and controller parameters recorded in the sidecar (``config``: a mapping or a file path).

    The mapping is checked by the project's one config loader (:func:`control.config.load_mockup`).
    """
    cfg = meta.get("config")
    if isinstance(cfg, str) and Path(cfg).is_file():
        mock = load_mockup(cfg)
        notes.append(f"controller config read from {cfg} (named in the sidecar)")
        return mock.payload, mock.controller
    if isinstance(cfg, dict) and "payload" in cfg:
        try:
            mock = load_mockup({k: cfg[k] for k in ("payload", "controller") if k in cfg}, where="sidecar config")
        except ConfigError as exc:
            raise LogError(log_path, f"the sidecar's config is not valid: {exc.key}: {exc.problem}",
                           "the log was not written by this version of `control run`") from None
        return mock.payload, mock.controller
    mock = load_mockup(DEFAULT_MOCKUP)
    notes.append(f"the sidecar records no controller config: using {DEFAULT_MOCKUP} (Table 1 defaults or the "
                 "last fit); replica and simulation may not match the run")
    return mock.payload, mock.controller


def _finite_vector(value: Any, size: int) -> NDArray[np.float64] | None:
    """``value`` as a finite ``(size,)`` array, or ``None`` when it is anything else (a string, ragged, NaN)."""
    if value is None or isinstance(value, (str, bytes, dict)):
        return None
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        return None
    return arr if arr.shape == (size,) and bool(np.all(np.isfinite(arr))) else None


def payload_std(extra: Any) -> PayloadStd | None:
    """The 1σ of mass and CoM from a config's ``uncertainty`` section (``ident fit``), ``None`` without one."""
    unc = extra.get("uncertainty") if isinstance(extra, dict) else None
    if not isinstance(unc, dict):
        return None
    try:
        mass = float(unc.get("mass_std") or 0.0)
        com = tuple(float(x or 0.0) for x in (unc.get("com_std") or (0.0, 0.0, 0.0)))
    except (TypeError, ValueError):
        return None
    if len(com) != 3 or not all(math.isfinite(x) for x in (mass, *com)):
        return None
    return PayloadStd(mass, com)  # type: ignore[arg-type]


def _estimate_inputs(meta: dict[str, Any], payload: InertialParams, bias: NDArray[np.float64] | None,
                     payload_file: str | Path | None, notes: list[str]) -> EstimateInputs:
    """The identified payload (``--payload`` or the sidecar's config), its σ, the UR's configured payload
    (sidecar ``controller_payload``) and the calibrated bias."""
    std = payload_std(meta.get("config"))
    if payload_file is not None:
        mock = load_mockup(payload_file)
        payload, std = mock.payload, payload_std(mock.extra)
        notes.append(f"external wrench estimated with the payload of {payload_file} (--payload)")
    ur = meta.get("controller_payload")
    m_cfg, c_cfg = None, None
    if isinstance(ur, dict):
        try:
            m_cfg = float(ur["mass"])
            c_cfg = np.asarray(ur["cog"], dtype=float).reshape(3)
        except (KeyError, TypeError, ValueError):
            m_cfg, c_cfg = None, None
    return EstimateInputs(payload, std, m_cfg, c_cfg, bias)


def load(log_path: str | Path, payload_file: str | Path | None = None) -> LoadedLog:
    """Read a log and its sidecar. Raises :class:`control.logs.LogError` when the log cannot be used at all, and
    :class:`control.config.ConfigError` for a bad ``payload_file`` (``--payload``: the identified mock-up for the
    external-wrench estimate; default the sidecar's config)."""
    log = read_log(log_path)
    notes = list(log.notes)
    if len(log) < 2:
        raise LogError(log.path, f"has {len(log)} sample(s); a validation needs a recorded run")
    meta = log.meta
    if meta is None:
        notes.append("no .meta.yaml sidecar beside the log")
        meta = {}
    payload, params = _config_from_meta(meta, log.path, notes)
    pose = meta.get("initial_pose")
    initial_pose = _finite_vector(pose, 6)
    if pose is not None and initial_pose is None:
        notes.append(f"the sidecar's initial_pose is not a 6-vector ({str(pose)[:60]!r}): no Simulation A")
    rate = meta.get("rate_hz")
    if not isinstance(rate, (int, float)) or not math.isfinite(float(rate)) or rate <= 0:
        rate = log.rate_hz()
        notes.append(f"log rate taken from the timestamps: {rate:.2f} Hz")
    bias = None
    recorded = (meta.get("bias") or {}).get("wrench") if isinstance(meta.get("bias"), dict) else None
    if recorded is not None:
        bias = _finite_vector(recorded, 6)
    estimate = _estimate_inputs(meta, payload, bias, payload_file, notes)
    return LoadedLog(log, payload, params, initial_pose, float(rate), notes, bias, estimate)


def run_validation(log_path: str | Path, min_coast_s: float = 1.0,
                   payload_file: str | Path | None = None) -> tuple[LoadedLog, ValidationResult]:
    """Load and validate one log; the loader's notes come first in ``result.notes``."""
    loaded = load(log_path, payload_file)
    result = validate(loaded.log, loaded.payload, loaded.params, loaded.initial_pose, loaded.rate_hz, min_coast_s,
                      bias=loaded.bias, estimate=loaded.estimate)
    result.notes[:0] = loaded.notes
    return loaded, result


# --------------------------------------------------------------------------------------------- text output


def _f(x: float | None, fmt: str) -> str:
    return "–" if x is None or not math.isfinite(float(x)) else format(float(x), fmt)


def _table2(cs: list[Any]) -> list[str]:
    """Table 2 (per coast: entry, speed error, correlation, residual wrench), its mean ± std, the torque about the
    CoM, and the residual with and without the sensor correction where the validation computed both."""
    out = ["| coast | start (s) | axis | v0 (mm/s) | coast (s) | speed RMS (mm/s) | correlation | ‖F‖res (N) | ‖τ‖res (N·m) |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for c in cs:
        out.append(f"| {c.index} | {c.start_s:.2f} | {c.axis} | {c.v0_mm_s:.1f} | {c.duration_s:.2f} | "
                   f"{_f(c.speed_rms_mm_s, '.3f')} | {_f(c.correlation, '.4f')} | {_f(c.residual_force_n, '.3f')} | "
                   f"{_f(c.residual_torque_nm, '.3f')} |")
    if len(cs) > 1:
        cols = [[c.speed_rms_mm_s for c in cs], [c.correlation for c in cs],
                [c.residual_force_n for c in cs], [c.residual_torque_nm for c in cs]]
        stats = [summary_stats(col) for col in cols]
        fm = (".3f", ".4f", ".3f", ".3f")
        out.append("| mean |  |  |  |  | " + " | ".join(_f(s[0] if s else None, f) for s, f in zip(stats, fm)) + " |")
        out.append("| ± std |  |  |  |  | " + " | ".join(_f(s[1] if s else None, f) for s, f in zip(stats, fm)) + " |")
    out.append("\n‖τ‖res is about the TCP; about the CoM (Eq. 13, configured CoM): "
               + ", ".join(f"coast {c.index} {_f(c.residual_torque_com_nm, '.3f')} N·m" for c in cs) + ".\n")
    corrected = [c for c in cs if c.correction is not None]
    if corrected:
        out.append("\nResidual during the coasts without → with the sensor correction ("
                   + ("applied in the run" if corrected[0].correction["applied"] else "not applied in the run")
                   + "): ‖F‖res is the paper's mean of the norm, ‖mean F‖ its systematic part.\n")
        out.append("| coast | ‖F‖res (N) | ‖mean F‖ (N) | ‖τ‖res (N·m) |")
        out.append("| --- | --- | --- | --- |")
        for c in corrected:
            w, wo = c.correction["with"], c.correction["without"]
            out.append(f"| {c.index} | {wo['residual_force_n']:.3f} → {w['residual_force_n']:.3f} | "
                       f"{wo['residual_force_mean_n']:.3f} → {w['residual_force_mean_n']:.3f} | "
                       f"{wo['residual_torque_nm']:.3f} → {w['residual_torque_nm']:.3f} |")
    return out


def _table3_and_checks(cs: list[Any]) -> list[str]:
    """Table 3 (coast-entry velocity in ``{T}``) and the Simulation A / B / Eq. 17 checks per coast."""
    out = ["\n## Coast-entry velocity in the TCP frame (Table 3)\n",
           "| coast | world axis | v0,xT (mm/s) | v0,yT (mm/s) | v0,zT (mm/s) | ‖v0‖ (mm/s) |",
           "| --- | --- | --- | --- | --- | --- |"]
    for c in cs:
        v = c.v0_tcp_mm_s
        out.append(f"| {c.index} | {c.axis} | {v[0]:+.1f} | {v[1]:+.1f} | {v[2]:+.1f} | {c.v0_mm_s:.1f} |")
    out.append("\n## Simulation checks\n")
    out.append("| coast | replica RMS, Sim. A (mm) | max \\|Sim. B − Eq. 17\\| (mm/s) | "
               "max \\|Sim. B − continuous Eq. 17\\| (mm/s) |")
    out.append("| --- | --- | --- | --- |")
    for c in cs:
        out.append(f"| {c.index} | {_f(c.replica_rms_mm, '.3g')} | {_f(c.analytic_vs_sim_b_max_mm_s, '.3g')} | "
                   f"{_f(c.continuous_vs_sim_b_max_mm_s, '.3g')} |")
    out.append("\nEq. 17 is taken with the discrete damping factor, s_k = s0·λ_t^k·(1 − b_t·dt/m)^k, the exact "
               "solution of Eqs. 10–11 with zero force; the printed continuous form exp(−b_t·t/m) differs from it "
               "by the Euler step only (last column).")
    return out


def _rotation_table(rot: Any) -> list[str]:
    if rot is None:
        return ["Not computed (see the notes)."]
    out = ["| | R_X | R_Y | R_Z | total |", "| --- | --- | --- | --- | --- |",
           "| rotation RMS error (°) | " + " | ".join(_f(x, ".3f") for x in rot.rms_deg) +
           f" | {_f(rot.total_rms_deg, '.3f')} |"]
    if rot.omega_rms_deg_s is not None:
        out.append("| angular velocity RMS error (°/s) | " + " | ".join(_f(x, ".3f") for x in rot.omega_rms_deg_s) + " | |")
    if rot.conventions is not None:
        v = rot.conventions
        out.append("| paper convention RMS error (°) | " + " | ".join(_f(x, ".3f") for x in v.paper_rms_deg) +
                   f" | {_f(v.paper_total_rms_deg, '.3f')} |")
        out.append(f"| geodesic robot-vs-model RMS error (°) | | | | {_f(v.geodesic_rms_deg, '.3f')} |")
    return out


def _tracking_rows(trk: Any) -> list[str]:
    return ["| pos. RMS (mm) | pos. peak (mm) | rot. RMS (°) | rot. peak (°) |", "| --- | --- | --- | --- |",
            f"| {_f(trk.pos_rms_mm, '.3f')} | {_f(trk.pos_peak_mm, '.3f')} | {_f(trk.rot_rms_deg, '.4f')} | "
            f"{_f(trk.rot_peak_deg, '.4f')} |"]


def _tracking_table(result: ValidationResult) -> list[str]:
    """Table 4: the commanded pose against the actual one; with a target pose, the model pose's whole lag too."""
    trk = result.tracking
    if trk is None:
        return ["Not computed (see the notes)."]
    out = [f"Commanded pose: `{trk.source}`.\n", *_tracking_rows(trk)]
    if result.command_tracking is not None:
        out.append("\nThe pose sent to servoL (`model_pose`) against the actual pose, i.e. the whole servo lag "
                   "(lookahead and gain included), for comparison:\n")
        out += _tracking_rows(result.command_tracking)
    return out


def tables_markdown(result: ValidationResult) -> str:
    """Tables 2, 3 and 4 of the paper (and the Sim. A/B checks, rotation, brake) as markdown."""
    out = ["## Coast-phase validation (Table 2)\n"]
    if result.coasts:
        out += _table2(result.coasts) + _table3_and_checks(result.coasts)
    else:
        out.append("No coast of at least 1 s was found in this log (see the notes).")
    if result.replica is not None:
        out.append(f"\nSimulation A over the whole log: position RMS {result.replica.rms_mm:.3g} mm, largest "
                   f"orientation difference {result.replica.max_rotation_deg:.3g}° (a faithful replay gives exactly 0).")
    out += ["\n## Rotation (Figs. 7–8)\n", *_rotation_table(result.rotation)]
    out += ["\n## Servo tracking (Table 4)\n", *_tracking_table(result)]
    out.append("\n## Singularity brake\n")
    out.append("Unknown (no brake_factor column)." if result.brake_activations is None
               else f"Brake activations (episodes with β < 1): {result.brake_activations}.")
    return "\n".join(out) + "\n"


def text_summary(result: ValidationResult) -> str:
    """Short plain-text summary for the terminal."""
    lines = []
    for c in result.coasts:
        lines.append(f"coast {c.index} at {c.start_s:.2f} s ({c.duration_s:.2f} s, axis {c.axis}): v0 {c.v0_mm_s:.1f} mm/s, "
                     f"speed RMS {_f(c.speed_rms_mm_s, '.3f')} mm/s, correlation {_f(c.correlation, '.4f')}, "
                     f"|F|res {_f(c.residual_force_n, '.3f')} N, |tau|res {_f(c.residual_torque_nm, '.3f')} N·m "
                     f"about the TCP, {_f(c.residual_torque_com_nm, '.3f')} N·m about the CoM, "
                     f"replica RMS {_f(c.replica_rms_mm, '.3g')} mm, |SimB-Eq17| {_f(c.analytic_vs_sim_b_max_mm_s, '.3g')} mm/s")
        if c.correction is not None:
            w, wo = c.correction["with"], c.correction["without"]
            lines.append(f"  sensor correction ({'applied in the run' if c.correction['applied'] else 'not applied in the run'}): "
                         f"|F|res {wo['residual_force_n']:.3f} → {w['residual_force_n']:.3f} N, ‖mean F‖ "
                         f"{wo['residual_force_mean_n']:.3f} → {w['residual_force_mean_n']:.3f} N, |tau|res "
                         f"{wo['residual_torque_nm']:.3f} → {w['residual_torque_nm']:.3f} N·m (without → with)")
    if not result.coasts:
        lines.append("no coast found")
    if result.rotation is not None:
        r = result.rotation
        lines.append(f"rotation RMS error (°): X {r.rms_deg[0]:.3f}, Y {r.rms_deg[1]:.3f}, Z {r.rms_deg[2]:.3f}, "
                     f"total {r.total_rms_deg:.3f}")
        if r.conventions is not None:
            v = r.conventions
            lines.append(f"rotation error, geodesic robot vs model: RMS {v.geodesic_rms_deg:.3f}°; paper convention "
                         f"(rotation-vector changes vs integrated model ω): X {v.paper_rms_deg[0]:.3f}, "
                         f"Y {v.paper_rms_deg[1]:.3f}, Z {v.paper_rms_deg[2]:.3f}, total {v.paper_total_rms_deg:.3f}")
    if result.tracking is not None:
        k = result.tracking
        lines.append(f"tracking ({k.source}): position RMS {k.pos_rms_mm:.3f} mm, peak {k.pos_peak_mm:.3f} mm; "
                     f"rotation RMS {k.rot_rms_deg:.4f}°, peak {k.rot_peak_deg:.4f}°")
    lines.append(f"brake activations: {'unknown' if result.brake_activations is None else result.brake_activations}")
    return "\n".join(lines)


def full_metrics(loaded: LoadedLog, result: ValidationResult, contacts: dict[str, Any] | None = None) -> dict[str, Any]:
    """``metrics.json``: the documented ``--json`` object (``contacts`` for a chaser's test) plus context (log, rate,
    notes, Sim. A over the log)."""
    out = metrics(result)
    if contacts is not None:
        out["contacts"] = contacts
    out["log"] = str(loaded.log.path)
    out["rate_hz"] = result.rate_hz
    out["notes"] = list(result.notes)
    out["short_coasts"] = [{"start_s": s.start_s, "duration_s": s.duration_s} for s in result.short_coasts]
    if result.replica is not None:
        out["replica"] = {"rms_mm": result.replica.rms_mm, "max_rotation_deg": result.replica.max_rotation_deg}
    cmd = result.command_tracking
    if cmd is not None:
        out["command_tracking"] = {"source": cmd.source, "pos_rms_mm": cmd.pos_rms_mm, "pos_peak_mm": cmd.pos_peak_mm,
                                   "rot_rms_deg": cmd.rot_rms_deg, "rot_peak_deg": cmd.rot_peak_deg}
    if result.rotation is not None and result.rotation.omega_rms_deg_s is not None:
        out["rotation"]["omega_rms_deg_s"] = [float(x) for x in result.rotation.omega_rms_deg_s]
    out["push_phase"] = result.push_phase  # always here, with the reason when it cannot be computed
    return out


def write_report(loaded: LoadedLog, result: ValidationResult, out_dir: str | Path,
                 contacts: dict[str, Any] | None = None) -> Path:
    """Write ``report.md``, ``metrics.json`` and the figures into ``out_dir``; returns the path of ``report.md``.
    ``contacts``: the section of :func:`control.analysis.contacts.chaser_contacts` for a chaser's test."""
    from control.analysis.figures import render_all  # matplotlib only when a report is asked for

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = render_all(loaded.log, result, out)
    (out / METRICS_JSON).write_text(json.dumps(finite_plain(full_metrics(loaded, result, contacts)), indent=2) + "\n",
                                      encoding="utf-8")
    meta = loaded.log.meta or {}
    backend = meta.get("robot", meta.get("backend", "unknown"))
    if isinstance(backend, dict):
        backend = " ".join(f"{k}={v}" for k, v in backend.items() if k in ("backend", "scenario", "host", "rate_hz"))
    md = [f"# Free-floating emulation: coast-phase validation of `{loaded.log.path.name}`\n",
          f"- Log: `{loaded.log.path}` ({len(loaded.log)} samples at {result.rate_hz:g} Hz, "
          f"{loaded.log.time[-1] - loaded.log.time[0]:.2f} s)",
          f"- Recorded by: `{meta.get('command', 'unknown')}` on {backend}, "
          f"started {meta.get('start_time', 'unknown')}",
          f"- Mock-up: m = {loaded.payload.mass:.3f} kg, CoM = {np.round(loaded.payload.com * 1e3, 1).tolist()} mm; "
          f"b_t = {result.params.translational_damping:g} N·s/m, λ_t = {result.params.translational_decay:.6g}, "
          f"λ_r = {result.params.rotational_decay:.6g} per step at {result.params.rate_hz:g} Hz",
          "- Method: paper Section 3 (see `docs/how-it-works/validation.md`). Sim. A replays the logged filtered wrench through the "
          "controller's model; Sim. B restarts the rigid body from the robot's measured velocity at coast entry with "
          "zero wrench; Eq. 17 is the closed-form decay.\n"]
    if result.notes:
        md.append("## Notes\n")
        md.extend(f"- {n}" for n in result.notes)
        md.append("")
    md.append(tables_markdown(result))
    md.append(_push_phase_markdown(loaded, result, out))  # docs/how-it-works/push-phase.md
    if contacts is not None:
        md.append(_contacts_markdown(loaded, contacts, out))  # docs/how-it-works/contact.md
    md.append("## Figures\n")
    for name, caption, path in figures:
        if path is None:
            md.append(f"- {caption}: not drawn, the log lacks what it needs (see the notes).\n")
        else:
            md.append(f"### {caption}\n\n![{caption}]({name})\n")
    (out / REPORT_MD).write_text("\n".join(md) + "\n", encoding="utf-8")
    return out / REPORT_MD


def _push_phase_markdown(loaded: LoadedLog, result: ValidationResult, out: Path) -> str:
    """The push-phase table, with ground truth its figure (``fig11_push_phase.png``), and the
    estimated external force against what the model received (``fig12_push_estimate.png``)."""
    from control.analysis.push_estimate import push_estimate_figure, push_phase_markdown
    from control.analysis.push_fidelity import push_phase_figure

    section = result.push_phase
    text = push_phase_markdown(section)
    if not (section and section.get("pushes")):
        return text
    text += _figure_markdown(lambda: push_phase_figure(loaded.log, loaded.payload, result.params), out,
                             "fig11_push_phase.png", "Push phase: emulated body vs target dynamics", "Push phase")
    if loaded.estimate is not None:
        estimate = loaded.estimate
        text += _figure_markdown(lambda: push_estimate_figure(loaded.log, section, estimate, result.params), out,
                                 "fig12_push_estimate.png",
                                 "Push phase: estimated external force vs what the model received", "Push estimate")
    return text


def _contacts_markdown(loaded: LoadedLog, contacts: dict[str, Any], out: Path) -> str:
    """The contacts table and, with events, its figure (``fig13_contacts.png``)."""
    from control.analysis.contact_report import contact_figure, contacts_markdown

    return contacts_markdown(contacts) + _figure_markdown(
        lambda: contact_figure(loaded.log, loaded.payload, contacts), out, "fig13_contacts.png",
        "Contacts: force, and emulated vs reference momentum over each contact", "Contacts")


def _figure_markdown(draw: Callable[[], Any], out: Path, name: str, heading: str, alt: str) -> str:
    """Draw a figure (``None`` or an arithmetic failure: not drawn), save it as ``out/name``, and the markdown that
    shows it."""
    try:
        fig = draw()
    except (ValueError, ArithmeticError):
        fig = None
    if fig is None:
        return ""
    fig.savefig(out / name, dpi=110)
    return f"\n### {heading}\n\n![{alt}]({name})\n"
