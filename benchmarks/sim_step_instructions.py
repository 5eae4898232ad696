"""Simulator step cost in executed instructions: a figure a shared machine's load does not move.

Runs the servo loop of ``benchmarks/sim_step.py`` (the default scenario, a 0.5 Hz, 100 mm servoL sinusoid along X)
under valgrind's callgrind with instrumentation switched on only for the measured ticks (after a 0.3 s warm-up),
and prints the instructions per 2 ms engine tick. Needs ``valgrind`` on PATH; one run takes about a minute.
Compare two trees by running this script with each on ``PYTHONPATH``; the ratio of the counts is the speed-up
of the loop at a fixed instructions-per-second.

    python benchmarks/sim_step_instructions.py [--rate 500] [--seconds 0.2] [--engine mujoco|kinematic]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import pathlib
import subprocess
import sys
import tempfile


def _loop(rate_hz: float, seconds: float, engine: str) -> None:
    """The measured loop (inside valgrind): warm-up, then callgrind on for ``seconds`` of ticks, then a dump."""
    from control.config import load_scenario
    from control.robot.sim.backend import SimRobot

    robot = SimRobot(dataclasses.replace(load_scenario(), engine=engine), rate_hz=rate_hz)
    robot.set_payload(0.0, [0.0, 0.0, 0.0])
    start = robot.state().tcp_pose.copy()
    target = start.copy()
    dt = 1.0 / rate_hz

    def run(k0: int, n: int) -> None:
        for k in range(k0, k0 + n):
            t0 = robot.init_period()
            robot.state()
            t = k * dt
            target[0] = start[0] + 0.1 * math.sin(2.0 * math.pi * 0.5 * t) * min(1.0, t / 1.0)
            if not robot.servo_l(target, 0.0, 0.0, dt, 0.05, 500.0):
                raise SystemExit(f"servoL refused at t = {t:.3f} s")
            robot.wait_period(t0)

    warm = int(round(0.3 * rate_hz))
    run(0, warm)
    pid = str(os.getpid())
    for command in (["-i", "on"], ["-z"]):
        subprocess.run(["callgrind_control", *command, pid], check=True, capture_output=True)
    run(warm, int(round(seconds * rate_hz)))
    subprocess.run(["callgrind_control", "-d", "loop", pid], check=True, capture_output=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rate", type=float, default=500.0, help="control rate (Hz)")
    parser.add_argument("--seconds", type=float, default=0.2, help="simulated seconds measured (s)")
    parser.add_argument("--engine", choices=("kinematic", "mujoco"), default="mujoco")
    parser.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.inside:
        _loop(args.rate, args.seconds, args.engine)
        return
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "callgrind.out"
        subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}.%p",
                        sys.executable, __file__, "--inside", "--rate", str(args.rate), "--seconds",
                        str(args.seconds), "--engine", args.engine], check=True, capture_output=True)
        dump = next(pathlib.Path(tmp).glob("callgrind.out.*.1"))
        total = next(int(line.split()[1]) for line in dump.read_text().splitlines() if line.startswith("totals:"))
    ticks = args.seconds / 0.002
    print(f"{args.engine} {args.rate:.0f} Hz control: {total / ticks / 1e3:.0f} k instructions per 2 ms tick "
          f"({args.seconds:g} s simulated)")


if __name__ == "__main__":
    main()
