"""Closed-loop real-time factor of ``control run`` on the simulator (unpaced): simulated seconds per wall second.

The whole loop is measured: simulator ticks (2 ms each), state reads, controller step, workspace check, servo_l
(the simulator's IK), the CSV row and its flush. A factor above 1 means the loop could run in real time on this
machine with margin; the per-period wall time is the budget left for a real robot's network round trip.

    python benchmarks/closed_loop.py [--duration S] [--scenario FILE] [--no-log]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

from configs import SCENARIO_DIR
from control.robot.sim.backend import SimRobot
from control.config import load_mockup, load_robot_limits, load_scenario
from control.runner import RunOptions, run_session


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=10.0, help="loop time after the calibration, s [10]")
    ap.add_argument("--scenario", type=Path, default=SCENARIO_DIR / "push_x.yaml")
    ap.add_argument("--no-log", action="store_true", help="leave out the CSV log")
    ap.add_argument("--no-push", action="store_true", help="leave out the scenario's pushes (the arm holds still)")
    args = ap.parse_args()
    cfg, limits, sc = load_mockup(), load_robot_limits(), load_scenario(args.scenario)
    if args.no_push:
        sc = dataclasses.replace(sc, pushes=())
    print(f"closed loop on the simulator, scenario {sc.name}, {args.duration:g} s after the bias calibration:")
    for rate in (125.0, 500.0):
        with tempfile.TemporaryDirectory() as tmp:
            log = None if args.no_log else Path(tmp) / "bench.csv"
            robot = SimRobot(sc, rate_hz=rate)
            opts = RunOptions(cfg, limits, rate, args.duration, log, status=False)
            t0 = time.perf_counter()
            marks: dict[str, float] = {}

            def on_step(k: int, st, r) -> None:
                if k == 0:
                    marks["loop"] = time.perf_counter()
                    marks["sim0"] = st.timestamp

            result = run_session(robot, opts, on_step=on_step)
            t1 = time.perf_counter()
            sim_loop = robot.sim.time - marks.get("sim0", robot.sim.time)
            wall_loop = t1 - marks.get("loop", t1)
            rtf = sim_loop / wall_loop if wall_loop > 0 else float("nan")
            per = wall_loop / max(result.steps, 1) * 1e6
            print(f"  {rate:5.0f} Hz: {result.steps} steps, real-time factor {rtf:5.1f}× "
                  f"({per:6.0f} µs wall per {1e6 / rate:.0f} µs period; compute median "
                  f"{result.summary.get('compute_median_us', float('nan')):.0f} µs); whole run incl. calibration "
                  f"{t1 - t0:.2f} s wall; stop: {result.code}")


if __name__ == "__main__":
    main()
