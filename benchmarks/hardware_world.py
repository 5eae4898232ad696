"""The README's "What it measures" figures in both simulated worlds: ideal and paper_hardware.

    python benchmarks/hardware_world.py [--seeds 3] [--hardware-seeds 2] [--keep DIR] [--skip-ident] [--skip-push]
                                        [--worlds ideal paper_hardware]

Runs the user's commands and nothing else (this script tunes nothing), once on the ideal world (the kinematic arm:
``push_{x,y,z}.yaml``, ``default.yaml``) and once on the paper's hardware (the MuJoCo arm and the realistic sensor:
``paper_hardware_push_{x,y,z}.yaml``, ``ur10e_paper_hardware.yaml``):

1. Identification: ``ident sweep --protocol paper`` on the world's identification scenario with its ``seed:`` key
   set to 0, 1, … (a copy of the scenario in the output folder; the shipped file is not touched), then
   ``ident fit --json --dry-run`` with ``--method consistent`` (the default) and ``--method wls`` on the six logs.
   Errors against the scenario's true payload: mass (%), CoM (largest axis, mm), the worst of the six inertia
   entries (kg·m²); the σ's honesty as ``z = (estimate − truth)/σ`` of the ten parameters, pooled over the seeds:
   the share within ±2σ and ±3σ and the largest ``|z|``.
2. Push runs, ``control run`` (125 Hz, the config as shipped, ``configs/mockup.yaml``: Table 1) then
   ``control validate --json`` on each log, per push scenario:

   * paper mode, the push as shipped, 15 s: the coast figures (Table 2: correlation and speed RMS, mean over the
     log's coasts) and the push phase;
   * improved mode (a copy of the config with ``inertial_compensation: true`` and, as that mode requires,
     ``ema_reset_unconfirmed: false``; every ``push_phase`` key as shipped), the push as shipped, 5 s;
   * paper and improved mode on the push at half its force (a copy of the scenario), 5 s: the README's momentum
     row is measured on ½ pushes (the full push's improved body reaches the 0.2 m/s speed cap, which removes
     momentum by design); on the paper_hardware presets instead the push shortened to a faithful response of
     0.1 m/s (``small_push_speed``, :func:`scaled_push_copy`: their hand pushes are over the cap even halved); and
     improved mode with ``push_phase.residual_drag`` set to the scenarios' velocity drag
     (8 N·s/m, what ``ident fit --coast`` identifies from coasts: README), the one residual force it can add back.

   Push phase: the ground-truth entry of ``control validate``'s ``push_phase`` section
   (``control.analysis.push_fidelity`` against the simulator's ``true_external_wrench`` columns): the momentum
   error (%) and the rotation RMS of the emulated body against the target dynamics (°).

A run that is refused (exit 2) or stops on a fault (exit 3) is reported in its cell with the tool's reason. Prints
progress, then one markdown table, ideal | paper_hardware; with ``--keep DIR`` also every log and
``DIR/hardware_world.json``. Does I/O: runs subprocesses, writes into a temporary folder (or ``DIR``), prints.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from control.robot.sim.pushes import push_shape  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "configs" / "scenarios"
MOCKUP = ROOT / "configs" / "mockup.yaml"
WORLDS: dict[str, dict[str, Any]] = {
    "ideal": {"pushes": ("push_x", "push_y", "push_z"), "ident": "default"},
    "paper_hardware": {"pushes": ("paper_hardware_push_x", "paper_hardware_push_y", "paper_hardware_push_z"),
                       "ident": "ur10e_paper_hardware", "small_push_speed": 0.1},
}
# A world with ``small_push_speed`` (m/s) runs its "½" cases on :func:`scaled_push_copy` instead of the half force:
# the paper_hardware presets' hand pushes are calibrated on the paper's entry speeds in paper mode, so even half of
# one gives a faithful response of 0.22–0.55 m/s, over the 0.2 m/s cap, and half of Test 3's 3.7 N peak never
# passes the 2.5 N deadband; the duration-scaled push keeps the peak, profile and point and carries m·0.1 m/s.
# (case, mode, push force scale, control run duration after the bias calibration, s). The push starts 1.5 s after
# the calibration and push_fidelity's window ends 2 s after it, so 5 s holds the whole push phase.
CASES = (("paper", "paper", 1.0, 15.0), ("improved", "improved", 1.0, 5.0),
         ("paper ½", "paper", 0.5, 5.0), ("improved ½", "improved", 0.5, 5.0),
         ("improved + drag ½", "improved + drag", 0.5, 5.0))
PARAMETERS = ("m", "cx", "cy", "cz", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
INERTIA_ENTRIES = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
METHODS = ("consistent", "wls")


def _cli(*args: str) -> tuple[int, str, str]:
    """Run ``control``/``ident`` as a user would (this venv's interpreter): exit code, stdout, stderr."""
    module = {"control": "control.cli", "ident": "ident.cli"}[args[0]]
    code = f"import sys; from {module} import main; sys.exit(main())"
    done = subprocess.run([sys.executable, "-c", code, *args[1:]], cwd=ROOT, capture_output=True, text=True)
    return done.returncode, done.stdout, done.stderr


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else "(no message)"


def _write_yaml(data: dict[str, Any], path: Path) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def scenario_copy(name: str, out: Path, seed: int | None = None, push_scale: float = 1.0) -> Path:
    """A copy of a shipped scenario with its ``seed`` replaced and/or its pushes' force scaled (the file as the user
    would edit it; the shipped one is left alone)."""
    data = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())
    if "robot_limits" in data:  # relative to the shipped scenario's folder: keep it naming the same file
        data["robot_limits"] = str((SCENARIOS / data["robot_limits"]).resolve())
    tag = name
    if seed is not None:
        data["seed"] = seed
        tag += f"_seed{seed}"
    if push_scale != 1.0:
        for push in data.get("pushes") or []:
            push["force"] = [push_scale * f for f in push["force"]]
        tag += f"_x{push_scale:g}"
    return _write_yaml(data, out / f"{tag}.yaml")


def shape_integrals(profile: str, below: float = 0.0, n: int = 20000) -> tuple[float, float]:
    """``(∫₀¹ s du, ∫₀¹ s·[s < below] du)`` of a push profile (midpoint rule on the simulator's own shape): the
    impulse is the first times ``T·F``; the second over the first is the share of it carried while the force is
    under ``below·F`` (for ``below`` = deadband/F: the part no deadband passes on)."""
    s = [push_shape(profile, (i + 0.5) / n) for i in range(n)]
    return sum(s) / n, sum(x for x in s if x < below) / n


def scaled_push_copy(name: str, out: Path, speed: float, deadband_n: float,
                     min_peak_n: float = 0.0) -> tuple[Path, list[dict[str, float]]]:
    """A copy of the preset whose pushes carry ``m·speed`` (duration scaled; with ``min_peak_n`` the peak force raised
    to at least that and the duration shortened to keep the impulse); what was scaled, per push."""
    data = yaml.safe_load(scenario_copy(name, out).read_text())
    mass = float(data["payload"]["mass"])
    scaled = []
    for push in data["pushes"]:
        force = math.sqrt(sum(f * f for f in push["force"]))
        profile = push.get("profile", "constant")
        mean, _ = shape_integrals(profile)
        impulse = mean * push["duration_s"] * force
        gain = max(1.0, min_peak_n / force)
        duration = mass * speed / (mean * gain * force)
        mean, under = shape_integrals(profile, deadband_n / (gain * force))
        scaled.append({"duration_s": push["duration_s"], "scaled_duration_s": duration, "impulse_n_s": impulse,
                       "scaled_impulse_n_s": mean * duration * gain * force, "peak_force_n": force,
                       "scaled_peak_force_n": gain * force, "faithful_speed_m_s": impulse / mass,
                       "under_deadband_pct": 100 * under / mean})
        push["duration_s"] = duration
        push["force"] = [gain * f for f in push["force"]]
    tag = f"_v{speed:g}" + (f"_peak{min_peak_n:g}" if min_peak_n else "")
    return _write_yaml(data, out / f"{name}{tag}.yaml"), scaled


def scenario_drag() -> float:
    """The push scenarios' velocity-proportional residual force, N·s/m (one value in both worlds, checked)."""
    drags = {yaml.safe_load((SCENARIOS / f"{n}.yaml").read_text())["sensor"]["velocity_drag"]
             for world in WORLDS.values() for n in world["pushes"]}
    if len(drags) != 1:
        sys.exit(f"hardware_world: the push scenarios' sensor.velocity_drag differ ({sorted(drags)}): one "
                 "improved + drag config cannot serve them all")
    return float(drags.pop())


def improved_config(out: Path, residual_drag: float | None = None) -> Path:
    """``configs/mockup.yaml`` with the improved push phase switched on (docs/how-it-works/push-phase.md), everything else kept;
    with ``residual_drag`` (N·s/m) also that key of ``push_phase`` (the drag ``ident fit --coast`` identifies)."""
    data = yaml.safe_load(MOCKUP.read_text())
    data["controller"]["inertial_compensation"] = True
    data["controller"]["ema_reset_unconfirmed"] = False  # the mode refuses the paper's reset (config.py)
    name = "mockup_improved.yaml"
    if residual_drag is not None:
        data["controller"]["push_phase"]["residual_drag"] = residual_drag
        name = "mockup_improved_drag.yaml"
    return _write_yaml(data, out / name)


def _mean(values: list[float | None]) -> float | None:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return sum(finite) / len(finite) if finite else None


# ----------------------------------------------------------------------------------------------- push runs


def push_case(scenario: Path, config: Path, duration_s: float, log: Path) -> dict[str, Any]:
    """``control run`` + ``control validate --json``: coast and ground-truth push-phase figures, or why not."""
    rc, _, err = _cli("control", "run", "--scenario", str(scenario), "--config", str(config),
                      "--duration", f"{duration_s:g}", "--log", str(log), "--overwrite", "--quiet")
    out: dict[str, Any] = {"run_exit": rc}
    if rc == 2 or not log.is_file():
        out["failure"] = f"refused (exit {rc}): {_last_line(err)}"
        return out
    if rc != 0:
        out["failure"] = f"stopped (exit {rc}): {_last_line(err)}"
    rc_v, stdout, err_v = _cli("control", "validate", str(log), "--json")
    if rc_v != 0:
        out["failure"] = f"validate failed (exit {rc_v}): {_last_line(err_v)}"
        return out
    m = json.loads(stdout)
    coasts = m.get("coasts") or []
    out["coasts"] = len(coasts)
    out["correlation"] = _mean([c.get("correlation") for c in coasts])
    out["speed_rms_mm_s"] = _mean([c.get("speed_rms_mm_s") for c in coasts])
    section = m.get("push_phase") or {}
    pushes = section.get("pushes") or []
    if not section.get("available") or not pushes:
        out["push_failure"] = section.get("reason") or "no push found"
    else:
        push = pushes[0]
        out["momentum_error_pct"] = push.get("momentum_error_pct")
        out["rotation_rms_deg"] = push.get("rotation_rms_deg")
    return out


def push_world(world: str, out: Path, configs: dict[str, Path]) -> dict[str, dict[str, Any]]:
    """Every case of :data:`CASES` on each push scenario of ``world``: ``{case: {scenario: figures}}``."""
    results: dict[str, dict[str, Any]] = {case: {} for case, *_ in CASES}
    for name in WORLDS[world]["pushes"]:
        for case, mode, scale, duration_s in CASES:
            speed = WORLDS[world].get("small_push_speed")
            if scale == 1.0:
                scenario = SCENARIOS / f"{name}.yaml"
            elif speed is not None:
                deadband = float(yaml.safe_load(MOCKUP.read_text())["controller"]["force_deadband"])
                scenario = scaled_push_copy(name, out, speed, deadband)[0]
            else:
                scenario = scenario_copy(name, out, push_scale=scale)
            config = configs[mode]
            tag = case.replace(" ½", "_half").replace(" + ", "_")
            t0 = time.perf_counter()
            r = push_case(scenario, config, duration_s, out / f"{name}_{tag}.csv")
            r["wall_s"] = time.perf_counter() - t0
            results[case][name] = r
            figs = ", ".join(f"{k} {v:.5g}" for k, v in r.items()
                             if k in ("correlation", "speed_rms_mm_s", "momentum_error_pct", "rotation_rms_deg")
                             and v is not None)
            print(f"  {world} {name} {case}: {r.get('failure', '')} {figs} ({r['wall_s']:.0f} s wall)", flush=True)
    return results


# ----------------------------------------------------------------------------------------------- identification


def _parameter_vector(mass: float, com: Any, inertia: Any) -> np.ndarray:
    i = np.asarray(inertia, dtype=float)
    return np.concatenate([[mass], np.asarray(com, dtype=float), [i[a, b] for a, b in INERTIA_ENTRIES]])


def ident_seed(world: str, seed: int, out: Path) -> dict[str, Any]:
    """One seed: the paper's six sweeps and both fits; errors against the truth and ``z`` per parameter."""
    name = WORLDS[world]["ident"]
    scenario = scenario_copy(name, out, seed=seed)
    truth_data = yaml.safe_load(scenario.read_text())["payload"]
    truth = _parameter_vector(truth_data["mass"], truth_data["com"], truth_data["inertia"])
    sweeps = out / f"sweeps_{world}_seed{seed}"
    rc, _, err = _cli("ident", "sweep", "--protocol", "paper", "--scenario", str(scenario), "--out-dir", str(sweeps),
                      "--quiet")
    if rc != 0:
        return {"failure": f"ident sweep exit {rc}: {_last_line(err)}"}
    logs = sorted(str(p) for p in sweeps.glob("*.csv"))
    result: dict[str, Any] = {}
    for method in METHODS:
        rc, stdout, err = _cli("ident", "fit", *logs, "--method", method, "--json", "--dry-run",
                               "--out", str(out / "unused.yaml"))
        if rc != 0:
            result[method] = {"failure": f"ident fit exit {rc}: {_last_line(err)}"}
            continue
        r = json.loads(stdout)
        est = _parameter_vector(r["mass"], r["com"], r["inertia"])
        std = _parameter_vector(r["mass_std"], r["com_std"], r["inertia_std"])
        err_v = est - truth
        result[method] = {
            "mass_pct": float(100 * abs(err_v[0]) / truth[0]),
            "com_mm": float(1e3 * np.max(np.abs(err_v[1:4]))),
            "inertia_kgm2": float(np.max(np.abs(err_v[4:]))),
            "z": (err_v / std).tolist(),
        }
    return result


def ident_world(world: str, seeds: int, out: Path) -> list[dict[str, Any]]:
    runs = []
    for seed in range(seeds):
        t0 = time.perf_counter()
        r = ident_seed(world, seed, out)
        r["seed"] = seed
        runs.append(r)
        lines = [r["failure"]] if "failure" in r else [
            f"{m} " + (r[m]["failure"] if "failure" in r[m] else
                       f"mass {r[m]['mass_pct']:.3f} %, CoM {r[m]['com_mm']:.3f} mm, I {r[m]['inertia_kgm2']:.5f} "
                       f"kg·m², max |z| {max(abs(z) for z in r[m]['z']):.1f}") for m in METHODS]
        print(f"  {world} seed {seed}: " + "; ".join(lines) + f" ({time.perf_counter() - t0:.0f} s wall)",
              flush=True)
    return runs


# ----------------------------------------------------------------------------------------------- the table


def _span(values: list[float | None], spec: str) -> str:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    if not finite:
        return "–"
    lo, hi = min(finite), max(finite)
    return f"{lo:{spec}}" if format(lo, spec) == format(hi, spec) else f"{lo:{spec}}–{hi:{spec}}"


def push_cell(results: dict[str, dict[str, Any]] | None, case: str, key: str, spec: str) -> str:
    """Range over the three tests, each test's figure in brackets; a failed run shows its reason."""
    if results is None:
        return "not run"
    per = results[case]
    parts, values = [], []
    for name, r in per.items():
        axis = name[-1]
        if "failure" in r and r.get(key) is None:
            parts.append(f"{axis}: {r['failure']}")
            continue
        v = r.get(key)
        values.append(v)
        note = f" [{r['failure']}]" if "failure" in r else ""
        parts.append(f"{axis} {'–' if v is None else format(v, spec)}{note}")
    return f"{_span(values, spec)} ({', '.join(parts)})"


def ident_cells(runs: list[dict[str, Any]] | None, method: str) -> tuple[str, str]:
    """(errors: mean and max over seeds; coverage of the 10 parameters pooled over seeds)."""
    if runs is None:
        return "not run", "not run"
    good = [r[method] for r in runs if method in r and "failure" not in r[method]]
    failed = [r.get("failure") or r[method]["failure"] for r in runs if method not in r or "failure" in r[method]]
    if not good:
        return f"failed: {failed[0]}", "–"

    def mm(key: str, spec: str) -> str:
        v = [g[key] for g in good]
        return f"{np.mean(v):{spec}} (max {np.max(v):{spec}})"

    errors = (f"mass {mm('mass_pct', '.3f')} % / CoM {mm('com_mm', '.3f')} mm / I {mm('inertia_kgm2', '.5f')} kg·m²"
              f", {len(good)} seeds")
    z = np.abs(np.array([g["z"] for g in good]))
    worst = np.unravel_index(int(np.argmax(z)), z.shape)
    coverage = (f"±2σ {100 * np.mean(z <= 2):.0f} %, ±3σ {100 * np.mean(z <= 3):.0f} % of {z.size}; max \\|z\\| "
                f"{z.max():.1f} ({PARAMETERS[worst[1]]})")
    if failed:
        errors += f"; {len(failed)} failed: {failed[0]}"
    return errors, coverage


def table(push: dict[str, Any], ident: dict[str, Any]) -> list[str]:
    rows: list[tuple[str, str, str]] = []
    for method in METHODS:
        e = {w: ident_cells(ident.get(w), method) for w in WORLDS}
        rows.append((f"identification error (`{method}`), mean (max) over seeds", e["ideal"][0],
                     e["paper_hardware"][0]))
        rows.append((f"σ-coverage (`{method}`): parameters within ±2σ / ±3σ, largest \\|z\\|", e["ideal"][1],
                     e["paper_hardware"][1]))
    specs = (("coast correlation (Table 2), paper mode", "paper", "correlation", ".5f"),
             ("coast speed RMS, mm/s, paper mode", "paper", "speed_rms_mm_s", ".2f"),
             ("momentum error %, ½ push (paper_hardware: push shortened to 0.1 m/s), paper mode", "paper ½",
              "momentum_error_pct", ".2f"),
             ("momentum error %, ½ push (paper_hardware: shortened), improved mode", "improved ½", "momentum_error_pct",
              ".2f"),
             ("momentum error %, ½ push (paper_hardware: shortened), improved mode + residual_drag", "improved + drag ½",
              "momentum_error_pct", ".2f"),
             ("momentum error %, full push, paper mode", "paper", "momentum_error_pct", ".2f"),
             ("momentum error %, full push, improved mode", "improved", "momentum_error_pct", ".2f"),
             ("rotation RMS °, full push (ideal: through the CoM; paper_hardware: off it), paper mode", "paper",
              "rotation_rms_deg", ".3f"),
             ("rotation RMS °, full push, improved mode", "improved", "rotation_rms_deg", ".3f"),
             ("rotation RMS °, ½ push (paper_hardware: shortened), improved mode", "improved ½", "rotation_rms_deg",
              ".3f"))
    for label, case, key, spec in specs:
        rows.append((label, push_cell(push.get("ideal"), case, key, spec),
                     push_cell(push.get("paper_hardware"), case, key, spec)))
    lines = ["| figure | ideal | paper_hardware |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return lines


def _dump(out: Path, push: dict[str, Any], ident: dict[str, Any]) -> None:
    (out / "hardware_world.json").write_text(json.dumps({"push": push, "ident": ident}, indent=1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3, metavar="N", help="identification seeds, ideal world [3]")
    ap.add_argument("--hardware-seeds", type=int, default=2, metavar="N",
                    help="identification seeds, paper_hardware world (MuJoCo: ≈ 4× slower) [2]")
    ap.add_argument("--keep", type=Path, metavar="DIR", help="write the logs and the JSON here, not in a temporary folder")
    ap.add_argument("--skip-ident", action="store_true", help="leave out the identification rows")
    ap.add_argument("--skip-push", action="store_true", help="leave out the push-run rows")
    ap.add_argument("--worlds", nargs="+", choices=tuple(WORLDS), default=list(WORLDS), help="worlds to run [both]")
    args = ap.parse_args()
    if args.seeds < 0 or args.hardware_seeds < 0:
        ap.error("--seeds and --hardware-seeds must be ≥ 0")
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        push: dict[str, Any] = {}
        ident: dict[str, Any] = {}
        configs = {"paper": MOCKUP, "improved": improved_config(out),
                   "improved + drag": improved_config(out, scenario_drag())}
        seeds = {"ideal": args.seeds, "paper_hardware": args.hardware_seeds}
        # The fast ideal world first (a failure shows in minutes), the results written after every part.
        for world in args.worlds:
            if not args.skip_ident and seeds[world]:
                print(f"{world}: ident sweep --protocol paper + ident fit --json (consistent, wls):", flush=True)
                ident[world] = ident_world(world, seeds[world], out)
                _dump(out, push, ident)
            if not args.skip_push:
                print(f"{world}: control run + control validate --json (125 Hz; paper and improved mode):", flush=True)
                push[world] = push_world(world, out, configs)
                _dump(out, push, ident)
        print()
        print("\n".join(table(push, ident)))
        print(f"\n({time.perf_counter() - t_start:.0f} s wall)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
