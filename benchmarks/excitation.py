"""Benchmark: a 20 s optimised excitation against the paper's whole sweep protocol, on the simulator.

Paper protocol (Section 2.2): translations along x, y (100 mm) and z (40 mm), 0.5 Hz, 4 cycles each, then rotations
about x, y, z, 12°, 0.5 Hz, 12 s each: 60 s of motion. Excitation: ``ident excite`` (20 s, optimised here).

Prints, for the ten user-facing parameters (mass, CoM, inertia about the CoM):

* predicted 1σ of both designs from their information matrices (commanded motion, the scenario's sensor noise),
  and their ratio paper/excitation;
* achieved accuracy: the RMS error against the simulator's truth over ``--seeds`` noise seeds of
  ``ident sweep --protocol paper`` / ``ident excite`` followed by ``ident fit --method wls``, their ratio, and the
  fit's own mean reported 1σ;
* the optimisation time of the 20 s design (wall and CPU).

Usage: ``python benchmarks/excitation.py [--seeds 5] [--duration 20] [--trajectory FILE]``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from control.config import DEFAULT_SCENARIO, load_robot_limits, load_scenario
from control.yaml_io import load_yaml
from ident.cli import main as ident_main
from ident import design as ex
from ident.excitation_file import load_excitation, save_excitation
from trajectories.sweeps import RotationSweep, TranslationSweep
from trajectories.ur10e import UR10eModel

NAMES = ("m", "cx", "cy", "cz", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
UNITS = ("kg", "m", "m", "m") + ("kg·m²",) * 6
_IJ = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def user_vector(mass: float, com: Any, inertia: Any) -> np.ndarray:
    """``[m, cx, cy, cz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` (kg, m, kg·m² about the CoM)."""
    i = np.asarray(inertia, dtype=float)
    return np.concatenate([[mass], np.asarray(com, float), [i[a, b] for a, b in _IJ]])


def paper_protocol(start_pose: np.ndarray) -> list[Any]:
    return [TranslationSweep(start_pose, a) for a in "xyz"] + [RotationSweep(start_pose, a) for a in "xyz"]


def predicted(information: np.ndarray, truth: Any) -> np.ndarray:
    u = ex.user_std(information, truth)
    return user_vector(u.mass_std, u.com_std, u.inertia_std)


def run_cli(argv: list[str]) -> str:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = ident_main(argv)
    if code != 0:
        raise RuntimeError(f"ident {' '.join(argv)} failed ({code}): {err.getvalue().strip()}")
    return out.getvalue()


def fit(logs: list[Path], work: Path) -> tuple[np.ndarray, np.ndarray]:
    text = run_cli(["fit", *map(str, logs), "--method", "wls", "--json", "--dry-run", "--out", str(work / "m.yaml")])
    d = json.loads(text.strip().splitlines()[0])
    return (user_vector(d["mass"], d["com"], d["inertia"]),
            user_vector(d["mass_std"], d["com_std"], d["inertia_std"]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=5, help="noise seeds of the Monte Carlo (default 5)")
    ap.add_argument("--duration", type=float, default=20.0, help="excitation length, s (default 20)")
    ap.add_argument("--trajectory", type=Path, help="use a saved excitation instead of optimising")
    ap.add_argument("--rate", type=float, default=500.0)
    args = ap.parse_args()

    limits = load_robot_limits()
    scenario = load_scenario()
    truth = scenario.payload
    sf, st = scenario.sensor.force_noise_std, scenario.sensor.torque_noise_std
    model = UR10eModel()
    work = Path(tempfile.mkdtemp(prefix="bench-excitation-"))

    if args.trajectory:
        traj = load_excitation(args.trajectory)
        opt_wall = opt_cpu = math.nan
    else:
        w0, c0 = time.perf_counter(), time.process_time()
        design = ex.optimise_excitation(args.duration, ex.ExcitationLimits.from_robot(limits), sf, st,
                                        rate_hz=args.rate, start_q=limits.home_q, model=model)
        opt_wall, opt_cpu = time.perf_counter() - w0, time.process_time() - c0
        traj = design.trajectory
        print(f"optimisation of a {args.duration:g} s excitation: {opt_wall:.1f} s wall, {opt_cpu:.1f} s CPU "
              f"(goal ≤ 60 s); log det {design.log_det_initial:.2f} (initial guess) -> {design.log_det:.2f}; "
              + ", ".join(f"pass {it['pass']}: {it['iterations']} it" for it in design.iterations))
    traj_file = save_excitation(traj, work / "excitation.yaml")

    info_exc = ex.design_information(traj, sf, st, args.rate)
    info_pap = np.zeros((16, 16))
    sweeps = paper_protocol(model.fk_pose(limits.home_q))
    for sw in sweeps:
        info_pap += ex.trajectory_information(sw.sample_at_rate(args.rate), sf, st)
    paper_time = sum(sw.duration for sw in sweeps)
    pred_exc, pred_pap = predicted(info_exc, truth), predicted(info_pap, truth)

    truth_vec = user_vector(truth.mass, truth.com, truth.inertia)
    base = load_yaml(scenario.path or DEFAULT_SCENARIO, "scenario")
    err_exc, err_pap, rep_exc, rep_pap = [], [], [], []
    t_sim = time.perf_counter()
    for seed in range(args.seeds):
        scen = dict(base, seed=1000 + seed, name=f"bench-{seed}")
        scen_file = work / f"scenario-{seed}.yaml"
        scen_file.write_text(yaml.safe_dump(scen), encoding="utf-8")
        d_pap = work / f"paper-{seed}"
        run_cli(["sweep", "--protocol", "paper", "--scenario", str(scen_file), "--out-dir", str(d_pap), "--quiet"])
        est, rep = fit(sorted(d_pap.glob("*.csv")), work)
        err_pap.append(est - truth_vec)
        rep_pap.append(rep)
        log = work / f"excite-{seed}.csv"
        run_cli(["excite", "--trajectory", str(traj_file), "--scenario", str(scen_file), "--out", str(log), "--quiet"])
        est, rep = fit([log], work)
        err_exc.append(est - truth_vec)
        rep_exc.append(rep)
        print(f"  seed {seed}: done ({time.perf_counter() - t_sim:.0f} s)", flush=True)
    rms_exc = np.sqrt(np.mean(np.square(err_exc), axis=0))
    rms_pap = np.sqrt(np.mean(np.square(err_pap), axis=0))
    rep_exc_m, rep_pap_m = np.mean(rep_exc, axis=0), np.mean(rep_pap, axis=0)
    mean_exc, mean_pap = np.mean(err_exc, axis=0), np.mean(err_pap, axis=0)

    print(f"\nsimulator, scenario '{scenario.name}', noise 1σ {sf} N / {st} N·m, {args.rate:g} Hz, "
          f"{args.seeds} noise seeds; ident fit --method wls")
    print(f"designs: paper protocol {paper_time:g} s of motion (6 sweeps) vs excitation {traj.duration:g} s "
          f"({traj.harmonics} harmonics, {traj.periods} × {traj.period:g} s)\n")
    head = (f"{'param':<5} {'unit':<6} | {'pred σ paper':>12} {'pred σ exc':>11} {'ratio':>6} | "
            f"{'RMS err paper':>13} {'RMS err exc':>11} {'ratio':>6} | {'fit σ paper':>11} {'fit σ exc':>10}")
    print(head)
    print("-" * len(head))
    for k, name in enumerate(NAMES):
        print(f"{name:<5} {UNITS[k]:<6} | {pred_pap[k]:12.3e} {pred_exc[k]:11.3e} {pred_pap[k] / pred_exc[k]:6.2f} | "
              f"{rms_pap[k]:13.3e} {rms_exc[k]:11.3e} {rms_pap[k] / rms_exc[k]:6.2f} | "
              f"{rep_pap_m[k]:11.3e} {rep_exc_m[k]:10.3e}")
    print("\nmean error over the seeds (systematic part; its own 1σ is RMS/√seeds):")
    for k, name in enumerate(NAMES):
        print(f"  {name:<4} paper {mean_pap[k]: .2e}   excitation {mean_exc[k]: .2e} {UNITS[k]}")
    better = rms_exc <= rms_pap
    print(f"\nexcitation at least as accurate as the paper protocol (RMS error) on {int(better.sum())}/10 parameters"
          + ("" if better.all() else f"; not on {[n for n, b in zip(NAMES, better) if not b]}"))
    print(f"largest |error|/predicted σ: paper {np.max(np.abs(err_pap) / pred_pap):.2f}, "
          f"excitation {np.max(np.abs(err_exc) / pred_exc):.2f}")
    print(f"work files in {work}")


if __name__ == "__main__":
    main()
