"""Online identification on the simulator: what ``control run`` does with ``online_identification`` when
the payload changes, and when the config is wrong. Prints every figure, goals and misses alike.

    python benchmarks/online_ident.py [--rate 125] [--duration 16] [--seeds N] [--no-drag]

Runs (unpaced simulator, the runner's own loop through :func:`control.runner.run_session`; the config's
``controller.push_phase.residual_drag`` set to the scenario's ``velocity_drag``, as ``ident fit --coast`` would
write it, unless ``--no-drag``):

1. ``configs/scenarios/grasp_x.yaml`` (push, coast, a 2 kg part 10 cm off the CoM at 9 s, push), paper and
   improved mode, online identification off and on: how the run ended, the updates the controller took, and the
   online estimate's error against the true combined body (mass %, CoM mm) 3 s after the part arrived and at the
   end. Goals: mass within 2 %, CoM within 5 mm within 3 s of pushes; the second push's momentum and
   rotation error ≤ 1.5× the unchanged case (reported only for runs that reach the second push's end).
2. ``push_x.yaml`` and ``push_z.yaml`` with the config's mass 50 % light and heavy, online on, paper and improved
   mode: is the config found out, does the estimate converge, does the controller take it, does the run end on its
   duration (goal: converges, no stability trip).

``--seeds N``: instead, grasp_x with online identification on, paper and improved mode, for N scenario seeds (the
shipped seed and the next N − 1, on a copy: sensor noise, drift), and per mode the mean and max over seeds of the
mass error and the worst CoM component's error 3 s after the part, and of the second push's momentum and rotation
error over the first's (goal ≤ 1.5).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from control.config import CONFIG_DIR, load_mockup, load_robot_limits, load_scenario  # noqa: E402
from control.analysis.push_fidelity import push_phase_section  # noqa: E402
from control.logs import read_log  # noqa: E402
from control.robot.sim.backend import SimRobot  # noqa: E402
from control.runner import RunOptions, run_session  # noqa: E402
from ident.verdicts import verdict  # noqa: E402

SCENARIOS = CONFIG_DIR / "scenarios"


def _run(scenario_name: str, improved: bool, online: bool, rate: float, duration: float, folder: Path,
         mass_scale: float = 1.0, seed: int | None = None, drag: bool = True,
         config: Path | None = None) -> tuple[object, object, object]:
    sc = load_scenario(SCENARIOS / f"{scenario_name}.yaml")
    if seed is not None:
        sc = dataclasses.replace(sc, seed=seed)
    cfg = load_mockup(config) if config is not None else load_mockup()
    push_phase = dataclasses.replace(cfg.controller.push_phase,
                                     residual_drag=sc.sensor.velocity_drag if drag else 0.0)
    ctrl = dataclasses.replace(cfg.controller, inertial_compensation=improved, online_identification=online,
                               ema_reset_unconfirmed=not improved, push_phase=push_phase)
    payload = dataclasses.replace(cfg.payload, mass=cfg.payload.mass * mass_scale)
    cfg = dataclasses.replace(cfg, controller=ctrl, payload=payload)
    log_path = folder / (f"{scenario_name}_{'imp' if improved else 'pap'}_{'on' if online else 'off'}_{mass_scale:g}"
                         f"_{sc.seed}.csv")
    opts = RunOptions(cfg, load_robot_limits(), rate, duration, log_path, status=False)
    result = run_session(SimRobot(sc, rate_hz=rate), opts)
    return sc, result, read_log(log_path), cfg.controller.for_rate(rate)


def _push_errors(sc, log, params) -> list[tuple[float, float] | None]:  # type: ignore[no-untyped-def]
    """(momentum error %, rotation RMS °) of each push against the target dynamics of the body true at its start
    (the first push: the unchanged mock-up; the second: the combined body); None: not found in the log."""
    out: list[tuple[float, float] | None] = []
    for push in sorted(sc.pushes, key=lambda p: p.start_s):
        section = push_phase_section(log, sc.payload_at(push.start_s), params)
        found = [p for p in section["pushes"] if abs(p["start_s"] - push.start_s) < 0.1]
        out.append((found[0]["momentum_error_pct"], found[0]["rotation_rms_deg"]) if found else None)
    return out


def _fidelity(sc, log, params) -> str:  # type: ignore[no-untyped-def]
    out = []
    for i, e in enumerate(_push_errors(sc, log, params)):
        out.append(f"push {i + 1}: not found in the log" if e is None else
                   f"push {i + 1}: momentum error {e[0]:.1f} %, rotation RMS {e[1]:.3f}°")
    return "; ".join(out)


def _estimate_error(sc, log, t_sim: float) -> tuple[float, float] | None:  # type: ignore[no-untyped-def]
    """(mass error %, worst CoM component's error mm) of the online estimate at simulated time ``t_sim``."""
    cols = log.columns
    t = cols["timestamp"]
    k = int(np.searchsorted(t, t_sim, side="right")) - 1
    if "online_mass" not in cols or k < 0:
        return None
    truth = sc.payload_at(t[k])
    com = np.array([cols[f"online_com_{i}"][k] for i in range(3)])
    return (100.0 * (cols["online_mass"][k] - truth.mass) / truth.mass, 1e3 * float(np.max(np.abs(com - truth.com))))


def _z_scores(sc, log) -> list[float]:  # type: ignore[no-untyped-def]
    """|error|/1σ of the online mass and of each determined CoM component against the true body, every 0.5 s from
    the first update the controller took to the end (NaN σ, not determined, left out)."""
    cols = log.columns
    t = cols["timestamp"]
    updates = log.meta.get("payload_updates", [])
    if not updates:
        return []
    out = []
    for ts in np.arange(updates[0]["t_s"] + t[0], t[-1], 0.5):
        k = int(np.searchsorted(t, ts, side="right")) - 1
        truth = sc.payload_at(t[k])
        z = [(cols["online_mass"][k] - truth.mass) / cols["online_mass_std"][k]]
        z += [(cols[f"online_com_{i}"][k] - truth.com[i]) / cols[f"online_com_std_{i}"][k] for i in range(3)]
        out += [abs(x) for x in z if np.isfinite(x)]
    return out


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else (float("inf") if a > 0 else 1.0)


def _seeds(args) -> None:  # type: ignore[no-untyped-def]
    """The ``--seeds`` summary (module docstring)."""
    base = load_scenario(SCENARIOS / f"{args.scenario}.yaml").seed
    seeds = [base + i for i in range(args.seeds)]
    print(f"{args.scenario}.yaml at {args.rate:g} Hz, {args.duration:g} s, online on, seeds {seeds[0]}–{seeds[-1]}, "
          f"residual_drag {'= the scenario' if not args.no_drag else '0'}")
    with tempfile.TemporaryDirectory() as tmp:
        for improved in (False, True):
            mode = "improved" if improved else "paper"
            mass, com, p_ratio, r_ratio, ended, firsts, seconds, zs = [], [], [], [], [], [], [], []
            for seed in seeds:
                sc, result, log, params = _run(args.scenario, improved, True, args.rate, args.duration, Path(tmp),
                                               seed=seed, drag=not args.no_drag, config=args.config)
                ended.append(result.code)
                zs += _z_scores(sc, log)
                err = _estimate_error(sc, log, sc.payload_changes[0].at_s + 3.0)
                if err is not None:
                    mass.append(abs(err[0]))
                    com.append(err[1])
                pushes = _push_errors(sc, log, params) if log.columns["timestamp"][-1] > \
                    max(p.start_s + p.duration_s for p in sc.pushes) + 1.0 else [None, None]
                if pushes[0] is not None and pushes[1] is not None:
                    firsts.append(pushes[0])
                    seconds.append(pushes[1])
                    p_ratio.append(_ratio(pushes[1][0], pushes[0][0]))
                    r_ratio.append(_ratio(pushes[1][1], pushes[0][1]))
                print(f"  {mode:8s} seed {seed}: {result.code}; 3 s after the part "
                      + (f"m {err[0]:+.2f} %, worst CoM {err[1]:.1f} mm" if err else "–")
                      + (f"; push 2/push 1 momentum {p_ratio[-1]:.2f}, rotation {r_ratio[-1]:.2f}"
                         if pushes[1] is not None and pushes[0] is not None else "; second push not reached"))

            def mm(x: list[float], unit: str) -> str:
                return f"mean {np.mean(x):.2f}{unit}, max {np.max(x):.2f}{unit}" if x else "–"

            z = np.array(zs)
            print(f"  {mode}: the online 1σ against the truth, every 0.5 s from the first update, m and the determined "
                  f"CoM components: {len(z)} values, {100 * np.mean(z < 2):.0f} % within 2σ, {100 * np.mean(z < 3):.0f} %"
                  f" within 3σ, max {z.max():.1f}σ")
            print(f"  {mode}: {sum(c == 'duration' for c in ended)} of {len(seeds)} runs reach the duration; "
                  f"3 s after the part |m error| {mm(mass, ' %')} (goal 2 %), worst CoM {mm(com, ' mm')} (goal 5 mm)")
            if firsts:
                f, s = np.array(firsts), np.array(seconds)
                print(f"  {mode}: push 2/push 1 momentum error {mm(p_ratio, '')}, rotation {mm(r_ratio, '')} (goal ≤ "
                      f"1.5; {len(p_ratio)} seeds reach the second push); means push 1 → push 2: momentum "
                      f"{f[:, 0].mean():.1f} → {s[:, 0].mean():.1f} %, rotation RMS {f[:, 1].mean():.3f} → "
                      f"{s[:, 1].mean():.3f}°")


def _errors(sc, log, t_sim: float) -> str:  # type: ignore[no-untyped-def]
    """Online estimate vs the true body at simulated time ``t_sim`` (or the last sample before it)."""
    cols = log.columns
    if "online_mass" not in cols:
        return "–"
    t = cols["timestamp"]
    k = int(np.searchsorted(t, t_sim, side="right")) - 1
    if k < 0:
        return "–"
    truth = sc.payload_at(t[k])
    m, s = cols["online_mass"][k], cols["online_mass_std"][k]
    com = np.array([cols[f"online_com_{i}"][k] for i in range(3)])
    dm = 100.0 * (m - truth.mass) / truth.mass
    dc = 1e3 * np.abs(com - truth.com)
    sd = cols["online_mass_std_data"][k]
    return (f"t {t[k]:.1f} s: m {m:.3f} ± {s:.3f} kg ({dm:+.1f} %; from the data alone ± {sd:.3g} kg: "
            f"{verdict(sd, m)}), |Δc| [{dc[0]:.0f}, {dc[1]:.0f}, {dc[2]:.0f}] mm, controller runs "
            f"{cols['payload_mass'][k]:.3f} kg")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rate", type=float, default=125.0, help="loop rate (Hz)")
    ap.add_argument("--duration", type=float, default=16.0, help="run length after the bias calibration (s)")
    ap.add_argument("--seeds", type=int, default=0, help="grasp_x over this many scenario seeds (summary only)")
    ap.add_argument("--no-drag", action="store_true", help="leave the config's residual_drag at 0")
    ap.add_argument("--config", type=Path, default=None,
                    help="the base mock-up config (default configs/mockup.yaml); e.g. what ident fit "
                         "--sensor-correction wrote from the paper_hardware sweeps")
    ap.add_argument("--scenario", default="grasp_x",
                    help="the grasp scenario of part 1 and --seeds, in configs/scenarios (paper_hardware_grasp_x: "
                         "the dynamic arm and the paper's sensor artefacts)")
    args = ap.parse_args(argv)
    if args.seeds > 0:
        _seeds(args)
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        print(f"1. {args.scenario}.yaml at {args.rate:g} Hz, {args.duration:g} s (part attached at 9.0 s simulated time), "
              f"residual_drag {'= the scenario' if not args.no_drag else '0'}")
        for improved in (False, True):
            for online in (False, True):
                sc, result, log, params = _run(args.scenario, improved, online, args.rate, args.duration, folder,
                                               drag=not args.no_drag, config=args.config)
                change = sc.payload_changes[0].at_s
                mode = "improved" if improved else "paper"
                updates = log.meta.get("payload_updates", []) if online else []
                end_t = log.columns["timestamp"][-1]
                print(f"  {mode:8s} online {'on ' if online else 'off'}: {result.code} (exit {result.exit_code}) at "
                      f"{end_t:.1f} s; {len(updates)} updates taken"
                      + (f" (first at {updates[0]['t_s']:.2f} s loop time, {updates[0]['mass']:.3f} kg)" if updates else ""))
                if online:
                    print(f"      3 s after the part: {_errors(sc, log, change + 3.0)}")
                    print(f"      at the end:         {_errors(sc, log, end_t)}")
                second = max(p.start_s + p.duration_s for p in sc.pushes)
                if end_t < second + 1.0:
                    print(f"      second push (ends {second:.2f} s): not reached with the body in the workspace — "
                          "momentum/rotation error vs the unchanged case NOT MEASURED")
                else:
                    print(f"      {_fidelity(sc, log, params)} (goal: push 2 ≤ 1.5× push 1)")
        print("2. a wrong configured mass (the true body is Table 1), online on, residual_drag configured")
        for scenario in ("push_x", "push_z"):
            for improved in (False, True):
                for scale in (0.5, 1.5):
                    sc, result, log, _ = _run(scenario, improved, True, args.rate, args.duration, folder,
                                              mass_scale=scale, drag=not args.no_drag, config=args.config)
                    cols = log.columns
                    info = log.meta.get("online_identification", {})
                    found = info.get("configured_body_contradicted_at_s")
                    print(f"  {scenario} {'improved' if improved else 'paper   '} config ×{scale:g}: {result.code}"
                          f" (exit {result.exit_code}); {len(log.meta.get('payload_updates', []))} updates; config "
                          + (f"contradicted at {found:.1f} s" if found is not None else "never contradicted")
                          + f"; controller ends at {cols['payload_mass'][-1]:.3f} kg")
                    print(f"      at the end: {_errors(sc, log, cols['timestamp'][-1])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
