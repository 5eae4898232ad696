"""What ``ident fit`` writes: the mock-up config (validated before it replaces anything), the ``--json`` object,
and the values for the UR controller's payload setting."""

from __future__ import annotations

import datetime as _dt
import os
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from control import __version__
from control.config import ConfigError, ControllerParams, MockupConfig, load_mockup, mockup_to_dict, write_yaml_atomic
from control.payload import INERTIAL_PARAMETER_NAMES
from control.logs import finite_plain
from ident.fit import FitResult
from ident.regressor import CHANNELS

HEADER = ("# Written by `ident fit`. payload: SI units (kg, m in {T}, kg·m² about the CoM in {T} axes).\n"
          "# controller: per-step values at controller.rate_hz. Informational sections follow.\n")


def _floats(x: Any) -> Any:
    return finite_plain(np.asarray(x, dtype=float).tolist())


def ur_payload(result: FitResult) -> dict[str, Any]:
    """``set_target_payload(m, cog, inertia)`` (URScript) / ur_rtde ``setTargetPayload(mass, cog, inertia)``:
    cog in m ({T}), inertia ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` in kg·m² about the CoG, flange axes."""
    p = result.params
    i = p.inertia
    inertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    cog = [float(v) for v in p.com]
    vals = ", ".join(f"{v:.6g}" for v in inertia)
    return {
        "mass": float(p.mass),
        "cog": cog,
        "inertia": [float(v) for v in inertia],
        "urscript": f"set_target_payload({p.mass:.6g}, [{', '.join(f'{v:.6g}' for v in cog)}], [{vals}])",
        "ur_rtde": f"rtde_c.setTargetPayload({p.mass:.6g}, [{', '.join(f'{v:.6g}' for v in cog)}], [{vals}])",
        "inertia_identified": result.inertia_identified,
    }


def build_config(result: FitResult, command: str = "") -> MockupConfig:
    """The output config: the fitted payload, the kept controller (damping updated), informational sections."""
    base_ctrl = result.base.controller if result.base is not None else ControllerParams()
    ctrl = base_ctrl
    if result.damping is not None:
        d = result.damping
        ctrl = replace(base_ctrl, translational_damping=float(d.translational_damping),
                       translational_decay=float(min(d.translational_decay, 1.0)),
                       rotational_decay=float(min(d.rotational_decay, 1.0)))
        if d.residual_drag is not None:
            k = d.residual_drag.coefficient if d.residual_drag.significant else 0.0
            ctrl = replace(ctrl, push_phase=replace(ctrl.push_phase, residual_drag=float(k)))
    if result.sensor_correction is not None:
        ctrl = replace(ctrl, sensor_correction=replace(result.sensor_correction.model,
                                                       provenance=correction_provenance(result)))
    u = result.uncertainty
    extra: dict[str, Any] = {
        "uncertainty": {
            "mass_std": finite_plain(u.mass_std),
            "com_std": _floats(u.com_std),
            "inertia_std": _floats(u.inertia_std),
            "principal_moments_std": _floats(u.principal_moments_std),
            "principal_axes_std_deg": _floats(np.degrees(u.principal_axes_std_rad)),
            "bias": _floats(result.bias),
            "bias_std": _floats(result.bias_std),
            "noise_std": _floats(result.wls.noise_std) if result.wls is not None else None,
            "note": "1σ; bias [N, N·m] in the sensor frame {T}; null = not determined by the data"
                    + ("; one bias per log (--bias per-log): in provenance.inputs" if result.options.bias == "per-log"
                       else ""),
        },
        "principal": {"moments": _floats(u.principal_moments), "axes": _floats(u.principal_axes),
                      "note": "moments ascending (kg·m²); axes are the columns, {T}"},
        "ur_payload": ur_payload(result),
        "provenance": {
            "inputs": [p.summary() for p in result.logs] + result.static_logs + result.coast_logs,
            "method": result.method,
            "software_version": __version__,
            "time": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "command": command,
            "base_config": str(result.base.path) if result.base is not None and result.base.path else None,
        },
        "identification": identification_section(result),
    }
    if result.damping is not None:
        extra["damping_fit"] = finite_plain(result.damping.to_dict())
    return MockupConfig(result.params, ctrl, None, extra)


def correction_provenance(result: FitResult) -> dict[str, Any]:
    """What ``controller.sensor_correction`` was fitted from, and what it did to the residual."""
    fc = result.sensor_correction
    assert fc is not None
    return finite_plain({
        "fitted_by": "ident fit --sensor-correction (jointly with the payload; ident/sensor_correction_fit.py)",
        "logs": [p.path.name for p in result.logs],
        "directions_determined_per_channel": dict(zip(CHANNELS, fc.ranks)),
        "chi2_by_velocity_tolerance": {f"{k:g}": float(v) for k, v in fc.chi2_by_tolerance.items()},
        "residual_rms_without": result.correction_rms.get("without"),
        "residual_rms_with": result.correction_rms.get("with"),
        "note": "std: 1σ per entry (HAC-inflated), null where the sweeps do not determine it; residual RMS per "
                "channel Fx..τz of the unfiltered reading in {T} (N, N·m)",
    })


def correction_summary(result: FitResult) -> dict[str, Any] | None:
    """``--json``'s ``sensor_correction``: ε, the terms more than 3σ from zero, the residual RMS without/with."""
    fc = result.sensor_correction
    if fc is None:
        return None
    return finite_plain({
        "velocity_tolerance": fc.model.velocity_tolerance,
        "terms": [{"channel": c, "feature": f, "value": v, "std": sd} for c, f, v, sd in fc.significant_terms()],
        "directions_determined": dict(zip(CHANNELS, fc.ranks)),
        "residual_rms_without": result.correction_rms.get("without"),
        "residual_rms_with": result.correction_rms.get("with"),
        "coefficients": fc.model.coefficients.tolist(),
        "std": fc.model.std.tolist() if fc.model.std is not None else None,
    })


def identification_section(result: FitResult) -> dict[str, Any]:
    out: dict[str, Any] = {"method": result.method, "consistent": bool(result.consistent),
                           "condition_number": finite_plain(result.condition_number),
                           "inertia_identified": result.inertia_identified,
                           "motion": result.options.motion, "cutoff_hz": result.options.cutoff_hz,
                           "notes": list(result.notes), "warnings": list(result.warnings),
                           "validation": [v.to_dict() for v in result.validation]}
    w = result.wls
    if w is not None:
        out["parameters_identified"] = {n: bool(v) for n, v in zip(INERTIAL_PARAMETER_NAMES, w.identified)}
        out["chi2"] = float(w.chi2)
        out["dof"] = int(w.dof)
        out["wls_consistent"] = bool(w.consistent)
    if result.paper is not None:
        p = result.paper
        out["paper"] = {"mass": p.mass, "mass_std": p.mass_std, "r2": p.r2, "com": _floats(p.com),
                        "com_std": _floats(p.com_std),
                        "inertia_diag": _floats(p.inertia_diag) if p.inertia_diag is not None else None,
                        "inertia_diag_std": _floats(p.inertia_diag_std) if p.inertia_diag_std is not None else None,
                        "sweeps": p.classification}
    if result.options.prior is not None:
        out["prior"] = {"file": str(result.options.prior), "weight": result.options.prior_weight}
    return finite_plain(out)


def write_config(path: str | Path, cfg: MockupConfig) -> Path | None:
    """Validate (write to a temporary file, load it back with :func:`load_mockup`) and then write atomically,
    keeping a backup of the previous file. A result that fails validation raises and writes nothing."""
    data = finite_plain(mockup_to_dict(cfg))
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.check.", suffix=".yaml", dir=target.parent)
    os.close(fd)
    try:
        write_yaml_atomic(tmp, data, header=HEADER, backup=False)
        load_mockup(tmp)
    except ConfigError as exc:
        raise ConfigError(target, exc.key, f"the fitted config would not be valid, nothing written: {exc.problem}",
                          exc.fix) from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return write_yaml_atomic(target, data, header=HEADER, backup=True)


def json_summary(result: FitResult) -> dict[str, Any]:
    """The ``--json`` object: exactly ``mass, com, inertia, mass_std, com_std, inertia_std, bias, consistent,
    condition_number, method, covariance, covariance_info, verdicts, warnings, residual_diagnostics, validation,
    static, sensor_correction``
    (+ ``damping`` with coast data); null where the data do not determine a value."""
    p, u = result.params, result.uncertainty
    out: dict[str, Any] = {
        "mass": float(p.mass),
        "com": _floats(p.com),
        "inertia": _floats(p.inertia) if result.inertia_identified else None,
        "mass_std": finite_plain(float(u.mass_std)),
        "com_std": _floats(u.com_std),
        "inertia_std": _floats(u.inertia_std) if result.inertia_identified else None,
        "bias": ([_floats(p.bias) for p in result.logs] if result.options.bias == "per-log"
                 else _floats(result.bias)),
        "consistent": bool(result.consistent),
        "condition_number": finite_plain(result.condition_number),
        "method": result.method,
        "covariance": result.covariance.get("method", "none"),
        "covariance_info": finite_plain(result.covariance),
        "verdicts": dict(result.verdicts),
        "warnings": list(result.warnings),
        "residual_diagnostics": [finite_plain(d.to_dict()) for d in result.diagnostics],
        "validation": [finite_plain(v.to_dict()) for v in result.validation],
        "static": None if result.static is None else finite_plain(static_summary(result)),
        "sensor_correction": correction_summary(result),
    }
    v = result.verdicts
    if v.get("m") == "not determined":
        out["mass"] = out["mass_std"] = None
    if out["com"] is not None:
        for i, name in enumerate(("cx", "cy", "cz")):
            if v.get(name) == "not determined":
                out["com"][i] = out["com_std"][i] = None
    if result.damping is not None:
        out["damping"] = finite_plain(result.damping.to_dict())
    return out


def static_summary(result: FitResult) -> dict[str, Any]:
    """The static poses' own fit (before any fusion with sweeps): mass, CoM, bias with 1σ, poses, Birge ratio."""
    st = result.static
    assert st is not None
    sd = np.sqrt(np.diag(st.cov))
    return {"poses": st.poses, "birge_ratio": st.birge, "mass": st.mass, "mass_std": float(sd[0]),
            "com": st.com.tolist(), "com_std": np.sqrt(np.diag(st.com_cov())).tolist(), "bias": st.bias.tolist(),
            "bias_std": sd[4:].tolist(), "logs": list(result.static_logs)}


def _pm(std: float) -> str:
    """A 1σ for text: 'n/a' where the method does not estimate it (e.g. the paper's products of inertia)."""
    return f"{std:.5f}" if np.isfinite(std) else "n/a"


def text_summary(result: FitResult) -> str:
    """Human-readable summary (mm and g·m² where they read better; the config stays SI)."""
    p, u = result.params, result.uncertainty
    lines = [f"method: {result.method}   samples: {sum(l.used_samples for l in result.logs)} "
             f"from {len(result.logs)} log(s)"]
    for log in result.logs:
        for n in log.notes:
            lines.append(f"  {log.path.name}: {n}")
    v = result.verdicts
    if result.static is not None:
        st = result.static
        lines.append(f"static poses: {st.poses} (Birge ratio {st.birge:.2f}): mass {st.mass:.4f} ± "
                     f"{np.sqrt(st.cov[0, 0]):.4f} kg, CoM [" + ", ".join(
                         f"{1000 * c:.2f} ± {1000 * s:.2f}" for c, s in zip(st.com, np.sqrt(np.diag(st.com_cov()))))
                     + "] mm" + (" (fused with the sweeps below)" if result.logs else ""))
    if result.logs or result.static is not None:
        if result.covariance.get("method") == "hac":
            cv = result.covariance
            lines.append(f"1σ: HAC (coloured noise and misfit), batches of {cv['block_samples']} samples, "
                         f"ν {cv['dof']:.0f}, residual correlation time up to "
                         f"{max(cv['correlation_time_samples']):.1f} samples")
        tag = (lambda name: f"  [{v[name]}]" if name in v else "")
        nd = (lambda name: v.get(name) == "not determined")
        lines.append("mass  not determined by these logs" if nd("m") else
                     f"mass  {p.mass:.4f} ± {u.mass_std:.4f} kg{tag('m')}")
        lines.append("CoM   [" + ", ".join("not determined" if nd(n) else f"{1000 * c:.2f} ± {1000 * s:.2f}"
                                           for c, s, n in zip(p.com, u.com_std, ("cx", "cy", "cz")))
                     + f"] mm  ({{T}}){tag('com')}")
        if result.inertia_identified:
            lines.append(f"inertia about the CoM ({{T}} axes), kg·m²:{tag('inertia')}")
            for i in range(3):
                lines.append("  [" + ", ".join(f"{p.inertia[i, j]: .5f} ± {_pm(u.inertia_std[i, j])}" for j in range(3)) + "]")
            lines.append("principal moments  " + ", ".join(f"{m:.5f} ± {_pm(s)}" for m, s in
                                                          zip(u.principal_moments, u.principal_moments_std)) + " kg·m²")
        else:
            lines.append("inertia: not determined by these logs (too little rotation for the noise); kept from the "
                         "prior or the existing config")
        if result.options.bias == "per-log":
            for log in result.logs:
                b = log.bias if log.bias is not None else np.full(6, np.nan)
                lines.append(f"bias ({{T}}) {log.path.name}: F [{', '.join(f'{x:.3f}' for x in b[:3])}] N, "
                             f"τ [{', '.join(f'{x:.4f}' for x in b[3:])}] N·m")
        else:
            lines.append(f"bias ({{T}})  F [{', '.join(f'{b:.3f}' for b in result.bias[:3])}] N, "
                         f"τ [{', '.join(f'{b:.4f}' for b in result.bias[3:])}] N·m")
        lines.append(f"physically consistent: {'yes' if result.consistent else 'NO'}   condition number: "
                     + (f"{result.condition_number:.1f}" if result.condition_number else "n/a"))
        lines.append(f"UR controller: {ur_payload(result)['urscript']}")
        if result.diagnostics:
            lines.append("residuals (unfiltered, {T}): RMS vs the fit's σ and the white floor σ_Δ, lag-1 ρ, "
                         "Ljung–Box p, structure test p (AR-prewhitened)")
            for d in result.diagnostics:
                lines.append(f"  {d.channel}: {d.rms:.3g} (σ {d.noise_std:.3g}, σ_Δ {d.white_floor:.3g})  ρ₁ "
                             f"{d.lag1:+.2f}  LB p {d.ljung_box_p:.1e}  AR({d.ar_order})  structure p "
                             f"{d.structure_p:.1e}" + ("  MISFIT" if d.misfit else ""))
    fc = result.sensor_correction
    if fc is not None:
        terms = fc.significant_terms()
        rms = result.correction_rms
        lines.append(f"sensor correction (ε {fc.model.velocity_tolerance:g} rad/s; written as controller."
                     f"sensor_correction, apply: true): {len(terms)} terms beyond 3σ")
        for c, f, val, sd in terms:
            lines.append(f"  {c} ← {f}: {val:+.4g} ± {sd:.2g}")
        if rms:
            lines.append("  residual RMS without → with: " + ", ".join(
                f"{c} {a:.3g} → {b:.3g}" for c, a, b in zip(CHANNELS, rms["without"], rms["with"])))
    for v in result.validation:
        lines.append(f"held out {v.name}: NRMSE / R² per channel (a constant has 1 / 0)"
                     + ("  WORSE THAN A CONSTANT: " + ", ".join(v.worse_than_constant) if v.flagged else ""))
        lines.append("  " + "  ".join(f"{c} {n:.3f}/{r:.3f}" + ("" if s else " (no signal)")
                                      for c, n, r, s in zip(CHANNELS, v.nrmse, v.r2, v.signal)))
    if result.paper is not None:
        pr = result.paper
        lines.append("paper method: R² of F = −m·a per sweep: " + ", ".join(f"{k} {v:.3f}" for k, v in pr.r2.items()))
        lines.append("  sweeps: " + ", ".join(f"{k}: {v}" for k, v in pr.classification.items()))
    if result.damping is not None:
        d = result.damping
        def pm(std: float | None, fmt: str) -> str:
            return "" if std is None else f" ± {std:{fmt}}"
        lines.append(f"damping: b_t {d.translational_damping:.4f}{pm(d.translational_damping_std, '.2g')} N·s/m, "
                     f"λ_t {d.translational_decay:.6f}{pm(d.translational_decay_std, '.2g')}, "
                     f"λ_r {d.rotational_decay:.5f}{pm(d.rotational_decay_std, '.2g')} per step at {d.rate_hz:g} Hz"
                     f"  ({d.identifiable})")
        names = {"translational_damping": "b_t", "translational_decay": "λ_t", "rotational_decay": "λ_r"}
        lines.append("  from: " + "; ".join(f"{names[k]} {v}" for k, v in d.sources.items() if k in names))
        for n in d.notes:
            lines.append(f"  {n}")
    for n in result.notes:
        lines.append(f"note: {n}")
    return "\n".join(lines)


def warn(msg: str) -> None:
    print(msg, file=sys.stderr)
