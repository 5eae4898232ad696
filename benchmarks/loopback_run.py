"""``control run --robot`` on its defaults against ``control fake-ur``, several runs in a row: does it reach its
duration, and what does its loop cost over the wire?

Each run starts a fresh stand-in (``push_x`` scenario by default, its clock held until the client connects), runs
``control run --robot ADDR --duration S --rate HZ --quiet`` with no other flag, and reads the log: loop compute
(state read to servoL sent) median / p99 / max, the loop's wall-clock period p99, late periods, periods caught up
on the robot's clock. Prints one line per run and the count that reached their duration. Usage::

    python benchmarks/loopback_run.py                       # 3 runs of 10 s at 125 Hz
    python benchmarks/loopback_run.py --runs 5 --rate 500 --duration 15
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml


def one_run(index: int, host: str, scenario: Path, rate: float, duration: float, out: Path) -> bool:
    from control.robot.fake_ur.harness import FakeURProcess
    from control.logs import read_log

    log_path = out / f"run{index}.csv"
    with FakeURProcess(scenario, host=host):
        proc = subprocess.run([sys.executable, "-m", "control.cli", "run", "--robot", host, "--duration",
                               f"{duration:g}", "--rate", f"{rate:g}", "--quiet", "--log", str(log_path)],
                              capture_output=True, text=True, timeout=duration + 120)
    meta_file = log_path.with_name(log_path.stem + ".meta.yaml")
    if not meta_file.exists():
        print(f"run {index}: exit {proc.returncode}, no log: {proc.stderr.strip().splitlines()[-1:]}")
        return False
    meta = yaml.safe_load(meta_file.read_text())
    log = read_log(log_path)
    compute = log.scalar("loop_compute_s")[1:] * 1e6
    wall = log.scalar("loop_period_s")[1:] * 1e3
    s = meta.get("summary", {})
    print(f"run {index}: exit {proc.returncode} [{meta.get('stop_code')}] {len(log)} samples; compute median "
          f"{np.median(compute):.0f} µs, p99 {np.percentile(compute, 99):.0f} µs, max {compute.max():.0f} µs; "
          f"wall period p99 {np.percentile(wall, 99):.1f} ms; late {s.get('overruns')} "
          f"(budget {meta['safety']['overrun_budget_per_s']}/s); caught up {s.get('periods_caught_up')}; "
          f"priority loop {meta['safety'].get('loop_realtime_priority')}, receive "
          f"{meta['backend'].get('receive_thread_priority')}")
    return proc.returncode == 0


def main() -> int:
    from configs import SCENARIO_DIR

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="runs in a row [3]")
    ap.add_argument("--rate", type=float, default=125.0, help="control rate, Hz [125]")
    ap.add_argument("--duration", type=float, default=10.0, help="each run's duration after calibration, s [10]")
    ap.add_argument("--scenario", type=Path, default=SCENARIO_DIR / "push_x.yaml", help="stand-in scenario")
    args = ap.parse_args()
    host = f"127.0.0.{2 + (os.getpid() + 97) % 250}"
    with tempfile.TemporaryDirectory(prefix="loopback-run-") as tmp:
        ok = sum(one_run(i, host, args.scenario, args.rate, args.duration, Path(tmp)) for i in range(args.runs))
    print(f"{ok} of {args.runs} runs reached their duration at {args.rate:g} Hz (load average "
          f"{os.getloadavg()[0]:.1f})")
    return 0 if ok == args.runs else 1


if __name__ == "__main__":
    sys.exit(main())
