"""``control validate``'s ``push_phase`` on every log: pushes measured against the estimated external wrench,
and on simulator logs against the ground truth too, side by side. Pure: no I/O.

A push is found in the estimate (:func:`control.analysis.wrench_estimate.contact_rows`; contacts closer than 0.1 s
merged), widened on both sides while the smoothed force along it stays positive
(:func:`control.analysis.wrench_estimate.extend_contact`), and measured as the ground-truth pushes are
(:func:`control.analysis.push_fidelity.measure_push`) against the target driven by the sample-by-sample estimate over
that contact (zero elsewhere, the local baseline removed), whose impulse is the telescoped ``Ĵ``. Each push carries
``reference`` (``estimated`` or ``ground_truth``), ``impulse_std_n_s`` and ``momentum_error_std_pct`` (1σ,
:mod:`control.analysis.wrench_estimate`).

With ground truth, ``pushes`` are measured against it (``reference: ground_truth``); each holds ``estimated`` (the entry the
estimate gives for the estimated push that overlaps it, or ``None``) and ``difference``: ``impulse_pct``
``= 100‖Ĵ − J‖/‖J‖`` (the 3-vector: the impulse's direction counts, as in the momentum error),
``impulse_axis_pct`` ``= 100 (Ĵ − J)·J/‖J‖²`` (along the push, signed), ``impulse_sigmas`` ``= max_axis |Ĵ − J|/σ_J``,
``impulse_chi2`` ``= Σ_axes ((Ĵ − J)/σ_J)²`` (χ² with 3 degrees of freedom when σ_J is right: 7.81 at 95 %),
``momentum_error_pp`` and ``rotation_rms_deg`` (estimated minus true). Estimated pushes that overlap no true one are listed in ``estimated_only``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control.analysis.push_fidelity import (GROUND_TRUTH_COLUMN, DEFAULT_SETTLE_S, LogLike, PushColumns, PushWindow,
                                            detect_pushes, measure_push, push_columns, push_phase_section)
from control.logs import optional_vector
from control.analysis.wrench_estimate import (MARGIN_S, EstimateInputs, ImpulseEstimate, WrenchEstimate, contact_rows,
                                              estimate_external_wrench, extend_contact, momentum_error_std,
                                              push_impulse, smoothed_force)
from control.config import ControllerParams
from control.payload import InertialParams

NO_ESTIMATE = ("the log has neither true_external_wrench columns nor what an estimate needs (actual_TCP_pose and "
               "actual_TCP_force, or wrench_unbiased)")


def log_estimate(log: LogLike, inputs: EstimateInputs, params: ControllerParams, rate_hz: float | None = None,
                 periods: NDArray[np.float64] | None = None) -> WrenchEstimate | None:
    """The estimate from the log's columns: ``actual_TCP_force`` minus the calibrated bias, else ``wrench_unbiased``
    (the controller's own bias-corrected reading); ``None`` when neither, or no ``actual_TCP_pose``. ``periods``:
    the log's ``model_periods`` (:func:`control.analysis.push_fidelity.push_columns`)."""
    pose = optional_vector(log, "actual_TCP_pose", 6)
    speed = optional_vector(log, "actual_TCP_speed", 6)
    raw = optional_vector(log, "actual_TCP_force", 6)
    if pose is None or not np.all(np.isfinite(pose)):
        return None
    sc = params.sensor_correction
    if raw is not None and inputs.bias is not None:
        reading, corrected = raw, False
    else:
        reading = optional_vector(log, "wrench_unbiased", 6)
        if reading is None:
            return None
        corrected = sc is not None and sc.apply  # the run took the correction out of what it logged
        inputs = EstimateInputs(inputs.payload, inputs.payload_std, inputs.configured_mass, inputs.configured_com, None)
    if not np.all(np.isfinite(reading)):
        reading = np.where(np.isfinite(reading), reading, 0.0)
    qd = optional_vector(log, "actual_qd", 6) if sc is not None and not corrected else None
    return estimate_external_wrench(log.time, pose, speed, reading, inputs, params, rate_hz, periods, qd)


def estimated_windows(time_s: NDArray[np.float64], contact: NDArray[np.bool_], smooth: NDArray[np.float64], dt: float,
                      settle_s: float = DEFAULT_SETTLE_S) -> list[PushWindow]:
    """Pushes in the contact rows, each widened by :func:`extend_contact` (at most ``MARGIN_S``, not into its
    neighbour); ``smooth`` is :func:`control.analysis.wrench_estimate.smoothed_force`."""
    flag = np.zeros((len(time_s), 6))
    flag[contact, 0] = 1.0
    core = detect_pushes(time_s, flag, settle_s=settle_s)
    margin = int(round(MARGIN_S / dt))
    out: list[PushWindow] = []
    for i, w in enumerate(core):
        nxt = core[i + 1].start if i + 1 < len(core) else len(time_s)
        lo, hi = extend_contact(smooth, w.start, w.contact_stop, out[-1].contact_stop if out else 0, nxt, margin)
        stop = max(hi, min(w.stop, nxt))
        out.append(PushWindow(lo, hi, stop, float(time_s[lo]), float(time_s[hi - 1] - time_s[lo]) + dt,
                              float(time_s[stop - 1] - time_s[lo]) + dt))
    return out


def estimated_impulses(est: WrenchEstimate, params: ControllerParams, inputs: EstimateInputs,
                       settle_s: float = DEFAULT_SETTLE_S) -> list[tuple[PushWindow, ImpulseEstimate]]:
    """Every push found in the estimate with its impulse and σ (:func:`control.analysis.wrench_estimate.push_impulse`,
    the baseline from quiet rows outside every push)."""
    t = est.motion.time
    windows = estimated_windows(t, contact_rows(est, params.rate_hz), smoothed_force(est, params.rate_hz), params.dt,
                                settle_s)
    quiet = np.ones(len(t), dtype=bool)
    for w in windows:
        quiet[w.start:w.contact_stop] = False
    return [(w, push_impulse(est, w.start, w.contact_stop, quiet, params, inputs)) for w in windows]


def _estimated_pushes(cols: PushColumns, est: WrenchEstimate, payload: InertialParams, params: ControllerParams,
                      inputs: EstimateInputs, settle_s: float) -> list[tuple[PushWindow, dict[str, Any]]]:
    out = []
    for w, imp in estimated_impulses(est, params, inputs, settle_s):
        wrench = np.zeros((len(cols.time), 6))
        wrench[w.start:w.contact_stop] = est.sample_wrench[w.start:w.contact_stop] - imp.baseline
        entry = measure_push(cols, w, wrench, payload, params)
        entry["reference"] = "estimated"
        entry["impulse_std_n_s"] = [round(float(x), 6) for x in imp.impulse_std]
        err = momentum_error_std(entry["received_impulse_n_s"], imp.impulse, imp.impulse_std)
        entry["momentum_error_std_pct"] = round(err, 4) if math.isfinite(err) else None
        out.append((w, entry))
    return out


def _difference(true: dict[str, Any], est: dict[str, Any]) -> dict[str, Any]:
    jt, je = np.array(true["impulse_n_s"], dtype=float), np.array(est["impulse_n_s"], dtype=float)
    sj = np.array(est["impulse_std_n_s"], dtype=float)

    def sub(key: str) -> float | None:
        a, b = est.get(key), true.get(key)
        return None if a is None or b is None else round(float(a) - float(b), 5)

    z = (je - jt) / np.where(sj > 0, sj, np.inf)
    jn = float(np.linalg.norm(jt))
    return {"impulse_pct": round(100.0 * float(np.linalg.norm(je - jt)) / jn, 4),
            "impulse_axis_pct": round(100.0 * float((je - jt) @ jt) / jn**2, 4),
            "impulse_sigmas": round(float(np.max(np.abs(z))), 3),
            "impulse_chi2": round(float(np.sum(z**2)), 3),
            "momentum_error_pp": sub("momentum_error_pct"), "rotation_rms_deg": sub("rotation_rms_deg")}


def push_phase(log: LogLike, payload: InertialParams, params: ControllerParams, inputs: EstimateInputs | None,
               settle_s: float = DEFAULT_SETTLE_S) -> dict[str, Any]:
    """The ``push_phase`` section (module docstring); ``payload`` is the controller's configured body (the target),
    ``inputs`` what the estimate needs (``None``: ground truth only). ``params`` at the log's rate."""
    truth_section = push_phase_section(log, payload, params, settle_s) if log.has(GROUND_TRUTH_COLUMN) else None
    cols = push_columns(log)
    est = None if (inputs is None or isinstance(cols, str)) else log_estimate(log, inputs, params, params.rate_hz,
                                                                              cols.periods)
    if est is None or isinstance(cols, str):
        if truth_section is not None:
            return truth_section
        return {"available": False, "reason": cols if isinstance(cols, str) else NO_ESTIMATE, "pushes": []}
    assert inputs is not None
    estimated = _estimated_pushes(cols, est, payload, params, inputs, settle_s)
    noise = [round(float(x), 6) for x in est.noise_std]
    if truth_section is None:
        return {"available": True, "reason": None if estimated else "no push in the estimated external wrench",
                "reference": "estimated", "noise_std": noise, "pushes": [e for _, e in estimated]}
    used: set[int] = set()
    for entry in truth_section.get("pushes", []):
        t0 = entry["start_s"]
        t1 = t0 + entry["contact_s"]
        match = next((i for i, (w, _) in enumerate(estimated)
                      if i not in used and w.start_s < t1 and w.start_s + w.contact_s > t0), None)
        entry["estimated"] = None if match is None else estimated[match][1]
        entry["difference"] = None if match is None else _difference(entry, estimated[match][1])
        if match is not None:
            used.add(match)
    out = dict(truth_section)
    out["reference"] = "ground_truth"
    out["noise_std"] = noise
    out["estimated_only"] = [e for i, (_, e) in enumerate(estimated) if i not in used]
    return out


def _norm(v: Any) -> float:
    return math.sqrt(sum((x or 0.0) ** 2 for x in v))


def push_phase_markdown(section: dict[str, Any] | None) -> str:
    """The report's push-phase section: per push the reference, impulse ± 1σ, momentum and rotation errors; with
    ground truth the estimate beside it and their difference."""
    out = ["## Push-phase fidelity\n"]
    if section is None or not section.get("available"):
        out.append(f"Not available: {(section or {}).get('reason', 'not computed')}.\n")
        return "\n".join(out)
    if not section.get("pushes"):
        out.append(f"{section.get('reason') or 'No push found'}.\n")
        return "\n".join(out)
    out.append("The emulated body against the target dynamics (Eqs. 10–15, configured mass, full inertia, damping and "
               "decays) driven by the external wrench: the simulator's ground truth where the log has it, and the "
               "estimate from the reading, the identified payload and the logged motion (`docs/how-it-works/push-phase.md`, without ground truth). "
               "σ: 1σ from the sensor noise measured over the log "
               f"({', '.join(f'{x:.3g}' for x in section.get('noise_std', [])[:3])} N) and the payload's σ.\n")
    out.append("| push | t (s) | reference | impulse (N·s) | ± 1σ (N·s) | received (N·s) | momentum error (%) "
               "| ± 1σ (pp) | rotation RMS (°) |")
    out.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")

    def f(x: Any, fmt: str) -> str:
        return "–" if x is None else format(float(x), fmt)

    def row(i: int, p: dict[str, Any]) -> str:
        std = p.get("impulse_std_n_s")
        return (f"| {i} | {f(p['start_s'], '.2f')} | {p['reference']} | {_norm(p['impulse_n_s']):.3f} | "
                f"{'–' if std is None else format(_norm(std), '.3f')} | {_norm(p['received_impulse_n_s']):.3f} | "
                f"{f(p['momentum_error_pct'], '.2f')} | {f(p.get('momentum_error_std_pct'), '.2f')} | "
                f"{f(p['rotation_rms_deg'], '.3f')} |")

    diffs = []
    for i, p in enumerate(section["pushes"], 1):
        out.append(row(i, p))
        if p.get("estimated") is not None:
            out.append(row(i, p["estimated"]))
            d = p["difference"]
            diffs.append(f"- push {i}: estimated − true impulse {d['impulse_pct']:.2f} % ({d['impulse_sigmas']:.2f} σ), "
                         f"momentum error {f(d['momentum_error_pp'], '+.2f')} pp, rotation RMS "
                         f"{f(d['rotation_rms_deg'], '+.3f')}°")
    for p in section.get("estimated_only", []):
        out.append(row(0, p))
    if diffs:
        out.append("\nEstimate against ground truth:\n")
        out.extend(diffs)
    out.append("")
    return "\n".join(out)


def push_estimate_figure(log: LogLike, section: dict[str, Any], inputs: EstimateInputs,
                         params: ControllerParams) -> Any:
    """Per push: the estimated external force along the push (low-passed as the motion) against the filtered force
    the model received (``wrench_filtered``), the received impulse and the missing one shaded. ``None`` when the log
    has no estimate or no ``wrench_filtered``. The caller saves it."""
    pushes = [p.get("estimated") or p for p in section.get("pushes", [])] + list(section.get("estimated_only", []))
    pushes = [p for p in pushes if p.get("reference") == "estimated"]
    filtered = optional_vector(log, "wrench_filtered", 6)
    est = log_estimate(log, inputs, params, params.rate_hz)
    if not pushes or filtered is None or est is None:
        return None
    import matplotlib.figure

    from trajectories.numerics.filters import lowpass

    t = np.asarray(log.time, dtype=float)
    force = lowpass(est.sample_wrench[:, :3], params.rate_hz)
    truth = optional_vector(log, GROUND_TRUTH_COLUMN, 6)
    fig = matplotlib.figure.Figure(figsize=(10, 3.4 * len(pushes)), layout="constrained")
    axes = fig.subplots(len(pushes), 1, squeeze=False)[:, 0]
    for ax, p in zip(axes, pushes):
        j = np.asarray(p["impulse_n_s"], dtype=float)
        u = j / max(float(np.linalg.norm(j)), 1e-12)
        a = int(np.searchsorted(t, p["start_s"] - 1e-9))
        z = int(np.searchsorted(t, p["start_s"] + p["window_s"] - 1e-9))
        tt = t[a:z] - t[a]
        fe, ff = force[a:z] @ u, filtered[a:z, :3] @ u
        ax.plot(tt, fe, color="C3", label="estimated external force (low-passed)")
        ax.plot(tt, ff, color="C0", label="filtered force the model received")
        if truth is not None:
            ax.plot(tt, truth[a:z, :3] @ u, "k--", lw=0.8, label="true external force (simulator)")
        ax.fill_between(tt, 0.0, ff, color="C0", alpha=0.25, label="received impulse")
        ax.fill_between(tt, ff, fe, where=np.abs(fe) > np.abs(ff), color="C3", alpha=0.2, label="missing impulse")
        ax.set_xlabel("time since push start (s)")
        ax.set_ylabel("force along the push (N)")
        ax.set_title(f"Push at t = {p['start_s']:.2f} s: impulse {np.linalg.norm(j):.3f} ± "
                     f"{_norm(p['impulse_std_n_s']):.3f} N·s, momentum error {p['momentum_error_pct']:.1f} %")
        ax.legend(fontsize=8)
    return fig
