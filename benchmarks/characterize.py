"""``control characterize`` and the skew alignment against the simulator's truths.

    python benchmarks/characterize.py [--seeds N] [--coverage N] [--skip-mujoco] [--only TABLE]

1. Recovery: ``control characterize`` (the user's command, in-process, 500 Hz, one period, axes x and rz) on
   scenarios with a wrench–motion skew of 4, 8 and 16 ms and a servo truth of +10 ms and a 6 Hz first-order lag,
   kinematic engine; the same at 8 ms on the MuJoCo engine (axis x; there the arm's own dynamics add to the truth, so
   its servo figures are also given as the ratio to a run without the truth). Prints injected vs recovered, σ, and
   the error in σ.
   The coverage of the skew's σ over ``--coverage`` seeds of the sensor noise (axis x, 8 ms).
2. Momentum error of a half-strength push_x shove (improved mode defaults, no drag artefact, 125 Hz; the issue's
   case) with the skew injected, unaligned (``wrench_skew_s`` 0) and aligned (the injected value): noise-free, and
   with the scenario's sensor noise over ``--seeds`` seeds (mean and worst). At 125 Hz a 4 ms skew is half a period:
   the 0.25 s rectangular shove starting on a sample instant is on 32 grid samples of the truth but 31 of the delayed
   reading, a 3.1 % artefact of the sampled metric; the extra row starts the push 2 ms later.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from configs import SCENARIO_DIR  # noqa: E402
from control.analysis.characterization import analyse_axis  # noqa: E402
from control.analysis.push_fidelity import push_phase_section  # noqa: E402
from control.analysis.servo_response import fit_extra_response  # noqa: E402
from control.cli import main as control_main  # noqa: E402
from control.config import (DEFAULT_ROBOT, MockupConfig, load_mockup, load_robot_limits,  # noqa: E402
                            load_scenario, load_servo_response)
from control.logs import read_log  # noqa: E402
from control.robot.sim.backend import SimRobot  # noqa: E402
from control.runner import RunOptions, run_session  # noqa: E402
from trajectories.multisine import characterization_sweep  # noqa: E402
from trajectories.ur10e import UR10eModel  # noqa: E402

DELAY_S, BANDWIDTH_HZ = 0.010, 6.0
TRUTH = load_scenario().payload
CFG = load_mockup()


def characterize(folder: Path, skew: float, engine: str, truth: bool, axes: str, seed: int = 0):
    payload = {"mass": TRUTH.mass, "com": TRUTH.com.tolist(), "inertia": TRUTH.inertia.tolist()}
    scenario = {"payload": payload, "engine": engine, "sensor": {"wrench_skew_s": skew}, "seed": seed}
    if truth:
        scenario["servo"] = {"extra_delay_s": DELAY_S, "bandwidth_hz": BANDWIDTH_HZ}
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scenario.yaml").write_text(yaml.safe_dump(scenario), encoding="utf-8")
    (folder / "mockup.yaml").write_text(yaml.safe_dump({"payload": payload}), encoding="utf-8")
    code = control_main(["characterize", "--scenario", str(folder / "scenario.yaml"), "--config",
                         str(folder / "mockup.yaml"), "--axes", axes, "--periods", "1", "--out",
                         str(folder / "robot.yaml"), "--log-dir", str(folder / "logs"), "--quiet"])
    assert code == 0, code
    return load_servo_response(folder / "robot.yaml")


def recovery_table(tmp: Path, mujoco: bool) -> None:
    print("## 1. Recovery (control characterize, 500 Hz, one 5 s period per axis; truth +10 ms, 6 Hz lag)\n")
    print("| engine | axes | skew injected (ms) | recovered (ms) | σ (ms) | error/σ | extra delay x (ms) | "
          "lag bandwidth x (Hz) | wall (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    cases = [("kinematic", s, "x,rz") for s in (0.004, 0.008, 0.016)] + ([("mujoco", 0.008, "x")] if mujoco else [])
    for engine, skew, axes in cases:
        t0 = time.perf_counter()
        r = characterize(tmp / f"{engine}-{skew}", skew, engine, True, axes)
        x = r.axes["x"]
        print(f"| {engine} | {axes} | {skew * 1e3:.0f} | {r.wrench_skew_s * 1e3:.3f} | {r.wrench_skew_std_s * 1e3:.3f} | "
              f"{(r.wrench_skew_s - skew) / r.wrench_skew_std_s:+.1f} | {x['extra_delay_s'] * 1e3:.2f} | "
              f"{x['lag_bandwidth_hz']} | {time.perf_counter() - t0:.0f} |", flush=True)
    if mujoco:
        nominal = characterize(tmp / "mujoco-nominal", 0.0, "mujoco", False, "x")
        start = UR10eModel().fk_pose(load_robot_limits(DEFAULT_ROBOT).home_q)
        sweep = characterization_sweep(start, "x", periods=1)
        a = analyse_axis(sweep, read_log(tmp / "mujoco-0.008" / "logs" / "characterize-x.csv"), 0.05, 500.0, 500.0)
        b = analyse_axis(sweep, read_log(tmp / "mujoco-nominal" / "logs" / "characterize-x.csv"), 0.05, 500.0, 500.0)
        fit = fit_extra_response(a.frequencies_hz, a.measured, b.measured)
        n = nominal.axes["x"]
        print(f"\nMuJoCo arm without a truth, against the controller's model: extra delay "
              f"{n['extra_delay_s'] * 1e3:.2f} ms, lag {n['lag_time_constant_s'] * 1e3:.2f} ms (the arm's own joint "
              f"dynamics). The truth from the ratio of the two runs: {fit.delay_s * 1e3:.2f} ± "
              f"{fit.delay_std_s * 1e3:.2f} ms, {fit.lag_bandwidth_hz:.3f} ± {fit.lag_bandwidth_std_hz:.3f} Hz "
              f"(truth {DELAY_S * 1e3:.0f} ms, {BANDWIDTH_HZ:g} Hz).\n")


def coverage_table(tmp: Path, seeds: int) -> None:
    print(f"## Coverage of the skew's σ over {seeds} seeds (kinematic, axis x, skew 8 ms, servo truth as above)\n")
    z = []
    for seed in range(seeds):
        r = characterize(tmp / f"cov-{seed}", 0.008, "kinematic", True, "x", seed)
        z.append((r.wrench_skew_s - 0.008) / r.wrench_skew_std_s)
        print(f"seed {seed}: {r.wrench_skew_s * 1e3:.3f} ± {r.wrench_skew_std_s * 1e3:.3f} ms "
              f"(error {z[-1]:+.2f}σ)", flush=True)
    za = np.abs(np.array(z))
    print(f"\nwithin 1σ: {np.sum(za <= 1)}/{seeds}, within 2σ: {np.sum(za <= 2)}/{seeds}, "
          f"within 3σ: {np.sum(za <= 3)}/{seeds}; mean error {np.mean(z):+.2f}σ\n")


def momentum_error(skew_sim: float, skew_cfg: float, seed: int | None, rate: float, folder: Path,
                   start_s: float = 1.0) -> float:
    sc = load_scenario(SCENARIO_DIR / "push_x.yaml")
    sensor = dataclasses.replace(sc.sensor, velocity_drag=0.0, wrench_skew_s=skew_sim)
    if seed is None:
        sensor = dataclasses.replace(sensor, force_noise_std=1e-4, torque_noise_std=1e-5, drift_std=(0.0, 0.0),
                                     spike_rate_hz=0.0)
    push = dataclasses.replace(sc.pushes[0], start_s=start_s, force=0.5 * sc.pushes[0].force)
    sc = dataclasses.replace(sc, sensor=sensor, pushes=(push,), seed=0 if seed is None else seed)
    params = dataclasses.replace(CFG.controller, inertial_compensation=True, ema_reset_unconfirmed=False,
                                 bias_samples=60,
                                 push_phase=dataclasses.replace(CFG.controller.push_phase, wrench_skew_s=skew_cfg))
    cfg = MockupConfig(CFG.payload, params, CFG.path, CFG.extra)
    path = folder / f"run-{skew_sim}-{skew_cfg}-{seed}-{start_s}.csv"
    result = run_session(SimRobot(sc, rate_hz=rate), RunOptions(config=cfg, limits=load_robot_limits(), rate_hz=rate,
                                                                duration_s=3.5, log_path=path, status=False))
    assert result.ok, result
    return float(push_phase_section(read_log(path), CFG.payload, params.for_rate(rate))["pushes"][0]["momentum_error_pct"])


def momentum_table(tmp: Path, seeds: int) -> None:
    for rate in (125.0, 500.0):
        print(f"## 2. Momentum error of the half-strength push_x shove, improved mode, {rate:g} Hz (%)\n")
        print("| skew (ms) | noise-free unaligned | noise-free aligned | "
              f"noisy unaligned (mean / worst of {seeds}) | noisy aligned (mean / worst) |")
        print("| --- | --- | --- | --- | --- |")
        for skew in (0.0, 0.004, 0.008, 0.016):
            row = [momentum_error(skew, 0.0, None, rate, tmp), momentum_error(skew, skew, None, rate, tmp)]
            noisy = [[momentum_error(skew, c, s, rate, tmp) for s in range(seeds)] for c in (0.0, skew)]
            cells = " | ".join(f"{np.mean(v):.2f} / {np.max(v):.2f}" for v in noisy) if seeds else "– | –"
            print(f"| {skew * 1e3:.0f} | {row[0]:.2f} | {row[1]:.2f} | {cells} |", flush=True)
        if rate == 125.0:
            # A skew of half a period samples the rectangular 0.25 s shove at the other phase: 31 of the truth's 32
            # samples on the grid when it starts on a sample instant (a 3.1 % metric artefact); starting 2 ms later
            # both see 31.
            row = [momentum_error(0.004, c, None, rate, tmp, start_s=1.002) for c in (0.0, 0.004)]
            print(f"| 4, push 2 ms after a sample | {row[0]:.2f} | {row[1]:.2f} | – | – |", flush=True)
        print()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=5, help="seeds of the noisy momentum rows [5]")
    ap.add_argument("--skip-mujoco", action="store_true", help="kinematic engine only")
    ap.add_argument("--only", choices=("recovery", "momentum", "coverage"), default=None, help="one table only")
    ap.add_argument("--coverage", type=int, default=6, metavar="N", help="seeds of the skew σ coverage [6]")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        if args.only in (None, "recovery"):
            recovery_table(Path(tmp), not args.skip_mujoco)
        if args.only in (None, "coverage"):
            coverage_table(Path(tmp), args.coverage)
        if args.only in (None, "momentum"):
            momentum_table(Path(tmp), args.seeds)
    print(f"(total {time.perf_counter() - t0:.0f} s wall)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
