"""The sensor correction on the paper's hardware: what it removes, and what that buys.

    python benchmarks/sensor_correction.py [--keep DIR] [--seed 0] [--skip-improved]

Runs the user's commands only (this script tunes nothing), on the ``paper_hardware`` presets (MuJoCo arm, the
realistic sensor with its joint-motion crosstalk, drag and gravity offsets):

1. ``ident sweep --protocol paper --scenario ur10e_paper_hardware.yaml`` (its ``seed:`` set), then ``ident fit``
   of the six logs with ``configs/mockup.yaml`` as the base config, once as shipped and once with
   ``--sensor-correction``: mass and CoM against the scenario's truth, in %, mm and σ.
2. For each ``paper_hardware_push_{x,y,z}.yaml``, with each of the two configs: ``control run`` (125 Hz, 15 s, paper
   mode) and ``control validate --json``: the coast residual (the paper's mean ‖F‖ and its systematic part
   ‖mean F‖, N), the coast speed RMS (mm/s) and correlation (Table 2), and the push impulse estimated without ground
   truth against the true one (%).
3. Unless ``--skip-improved``: the improved push phase (``inertial_compensation: true``) with each config, 5 s, on
   the push shortened to a faithful response of 0.1 m/s (``hardware_world.scaled_push_copy``: peak, profile and
   point kept; the hand push as shipped is over the 0.2 m/s speed cap): momentum error % and rotation RMS ° (the
   push is off the CoM); and with the correction, on the same push with the config's mass 25 % low and 25 % high
   (a mis-identified mock-up: the run must end on its duration, not on a fault, and the body's momentum stay
   bounded).

Prints progress and one markdown table (per scenario, then the mean), "without → with" the correction. Does I/O:
runs subprocesses, writes into a temporary folder (or ``--keep DIR``), prints.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hardware_world import (MOCKUP, SCENARIOS, _cli, _last_line, _mean, _write_yaml, scaled_push_copy,  # noqa: E402
                            scenario_copy)

PUSHES = ("paper_hardware_push_x", "paper_hardware_push_y", "paper_hardware_push_z")
IDENT = "ur10e_paper_hardware"
CONFIGS = ("without", "with")
SHORT_PUSH_SPEED = 0.1  # m/s: the shortened push's faithful response, half the controller's max_speed


def identify(out: Path, seed: int) -> dict[str, Any]:
    """Sweeps, then the two fits; the configs they wrote and their errors against the truth."""
    scenario = scenario_copy(IDENT, out, seed=seed)
    truth = yaml.safe_load(scenario.read_text())["payload"]
    logs = out / "sweeps"
    rc, _, err = _cli("ident", "sweep", "--protocol", "paper", "--scenario", str(scenario), "--out-dir", str(logs),
                      "--quiet")
    if rc != 0:
        sys.exit(f"sensor_correction: ident sweep failed (exit {rc}): {_last_line(err)}")
    csvs = sorted(str(p) for p in logs.glob("*.csv"))
    result: dict[str, Any] = {}
    for name, extra in (("without", []), ("with", ["--sensor-correction"])):
        cfg = out / f"fitted_{name}.yaml"
        rc, stdout, err = _cli("ident", "fit", *csvs, "--config", str(MOCKUP), "--out", str(cfg), "--json", *extra)
        if rc != 0:
            sys.exit(f"sensor_correction: ident fit {' '.join(extra)} failed (exit {rc}): {_last_line(err)}")
        fit = json.loads(stdout.strip().splitlines()[0])
        com, com_std = np.array(fit["com"]), np.array(fit["com_std"])
        dc = com - np.array(truth["com"])
        result[name] = {"config": cfg, "mass_err_pct": 100 * (fit["mass"] - truth["mass"]) / truth["mass"],
                        "mass_z": (fit["mass"] - truth["mass"]) / fit["mass_std"],
                        "com_err_mm": float(np.max(np.abs(dc))) * 1e3, "com_z": float(np.max(np.abs(dc / com_std))),
                        "mass_std_pct": 100 * fit["mass_std"] / truth["mass"],
                        "terms": len((fit.get("sensor_correction") or {}).get("terms") or [])}
        print(f"  ident fit {name} the correction: mass {result[name]['mass_err_pct']:+.3f} % "
              f"({result[name]['mass_z']:+.1f}σ), CoM {result[name]['com_err_mm']:.2f} mm "
              f"(max {result[name]['com_z']:.1f}σ)", flush=True)
    return result


def improved(config: Path, out: Path, mass_scale: float = 1.0) -> Path:
    data = yaml.safe_load(config.read_text())
    data["controller"]["inertial_compensation"] = True
    data["controller"]["ema_reset_unconfirmed"] = False  # the improved mode refuses the paper's reset
    data["payload"]["mass"] = float(data["payload"]["mass"]) * mass_scale
    return _write_yaml(data, out / f"{config.stem}_improved_m{mass_scale:g}.yaml")


def run_case(scenario: Path, config: Path, duration_s: float, log: Path) -> dict[str, Any]:
    """``control run`` + ``control validate --json``: the coast and push figures of this benchmark, or why not."""
    rc, _, err = _cli("control", "run", "--scenario", str(scenario), "--config", str(config),
                      "--duration", f"{duration_s:g}", "--log", str(log), "--overwrite", "--quiet")
    out: dict[str, Any] = {"run_exit": rc}
    if rc == 2 or not log.is_file():
        return {**out, "failure": f"refused (exit {rc}): {_last_line(err)}"}
    if rc != 0:
        out["failure"] = f"stopped (exit {rc}): {_last_line(err)}"
    rc_v, stdout, err_v = _cli("control", "validate", str(log), "--json")
    if rc_v != 0:
        return {**out, "failure": f"validate failed (exit {rc_v}): {_last_line(err_v)}"}
    m = json.loads(stdout)
    coasts = m.get("coasts") or []
    for key in ("residual_force_n", "residual_force_mean_n", "speed_rms_mm_s", "correlation"):
        out[key] = _mean([c.get(key) for c in coasts])
    pushes = (m.get("push_phase") or {}).get("pushes") or []
    if pushes:
        p = pushes[0]
        out["momentum_error_pct"] = p.get("momentum_error_pct")
        out["rotation_rms_deg"] = p.get("rotation_rms_deg")
        diff = p.get("difference")
        out["estimate_diff_pct"] = None if not diff else diff.get("impulse_pct")
    return out


ROWS = (  # (label, case, key, format)
    ("coast residual ‖F‖ mean, N (paper 1.7 ± 0.8; noise floor ≈ 0.48)", "paper", "residual_force_n", ".3f"),
    ("coast residual ‖mean F‖, N (its systematic part)", "paper", "residual_force_mean_n", ".3f"),
    ("coast speed RMS, mm/s (Table 2)", "paper", "speed_rms_mm_s", ".2f"),
    ("coast correlation (Table 2)", "paper", "correlation", ".5f"),
    ("push impulse estimated without ground truth, % off the true one", "paper", "estimate_diff_pct", ".1f"),
    ("improved mode, push shortened to 0.1 m/s: momentum error %", "improved short", "momentum_error_pct", ".2f"),
    ("improved mode, push shortened to 0.1 m/s (off the CoM): rotation RMS °", "improved short", "rotation_rms_deg",
     ".3f"),
)


def cell(results: dict[str, Any], case: str, key: str, spec: str) -> str:
    parts = []
    for cfg in CONFIGS:
        vals = [results[cfg][case][n].get(key) for n in PUSHES if case in results[cfg]]
        bad = [results[cfg][case][n].get("failure") for n in PUSHES if case in results[cfg]]
        shown = ", ".join("–" if v is None else format(v, spec) for v in vals)
        mean = _mean(vals)
        parts.append(f"{'–' if mean is None else format(mean, spec)} ({shown})" + (" [" + "; ".join(b for b in bad if b) + "]"
                                                                            if any(bad) else ""))
    return " → ".join(parts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--keep", type=Path, metavar="DIR", help="keep logs and configs in DIR")
    ap.add_argument("--seed", type=int, default=0, help="the identification scenario's seed [0]")
    ap.add_argument("--skip-improved", action="store_true", help="paper mode only")
    args = ap.parse_args()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        print("identification on ur10e_paper_hardware.yaml", flush=True)
        fits = identify(out, args.seed)
        results: dict[str, Any] = {}
        for cfg in CONFIGS:
            config = fits[cfg]["config"]
            cases: list[tuple[str, Path, float | None, float]] = [("paper", config, None, 15.0)]
            if not args.skip_improved:
                imp = improved(config, out)
                cases += [("improved short", imp, SHORT_PUSH_SPEED, 5.0)]
                if cfg == "with":
                    cases += [(f"improved short, mass ×{k:g}", improved(config, out, k), SHORT_PUSH_SPEED, 5.0)
                              for k in (0.75, 1.25)]
            results[cfg] = {case: {} for case, *_ in cases}
            for name in PUSHES:
                for case, conf, speed, duration in cases:
                    deadband = float(yaml.safe_load(conf.read_text())["controller"]["force_deadband"])
                    scenario = (SCENARIOS / f"{name}.yaml" if speed is None
                                else scaled_push_copy(name, out, speed, deadband)[0])
                    tag = case.replace(" short", "_short").replace(", mass ×", "_m")
                    t1 = time.perf_counter()
                    r = run_case(scenario, conf, duration, out / f"{name}_{tag}_{cfg}.csv")
                    results[cfg][case][name] = r
                    shown = ", ".join(f"{k} {v:.4g}" for k, v in r.items() if isinstance(v, float))
                    print(f"  {name} {case} {cfg} the correction: {r.get('failure', '')} {shown} "
                          f"({time.perf_counter() - t1:.0f} s wall)", flush=True)
        print(f"\n{time.perf_counter() - t0:.0f} s wall\n")
        print("| figure (paper_hardware presets, seed %d) | without → with the sensor correction: mean (x, y, z) |" % args.seed)
        print("| --- | --- |")
        for label in ("without", "with"):
            f = fits[label]
            print(f"| ident fit {label}: mass error, CoM worst axis | {f['mass_err_pct']:+.3f} % ({f['mass_z']:+.1f}σ, "
                  f"σ {f['mass_std_pct']:.2f} %), {f['com_err_mm']:.2f} mm ({f['com_z']:.1f}σ) |")
        for row, case, key, spec in ROWS:
            if case in results["without"]:
                print(f"| {row} | {cell(results, case, key, spec)} |")
        for k in (0.75, 1.25):
            case = f"improved short, mass ×{k:g}"
            if case in results["with"]:
                rs = [results["with"][case][n] for n in PUSHES]
                print(f"| improved, shortened push, with the correction, config mass ×{k:g}: run exits, momentum error % | "
                      + ", ".join(f"exit {r['run_exit']}, {r.get('momentum_error_pct', float('nan')):.1f}" for r in rs)
                      + " |")
        ratio = [(_mean([results["without"]["paper"][n].get("speed_rms_mm_s") for n in PUSHES]) or float("nan"))
                 / (_mean([results["with"]["paper"][n].get("speed_rms_mm_s") for n in PUSHES]) or float("nan"))]
        print(f"\ncoast speed RMS, without / with: {ratio[0]:.2f}× (goal ≥ 2×)")
        if args.keep:
            (out / "sensor_correction.json").write_text(json.dumps(
                {"fits": {k: {kk: vv for kk, vv in v.items() if kk != "config"} for k, v in fits.items()},
                 "runs": results}, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
