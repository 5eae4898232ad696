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
import os
import pathlib
import subprocess
import sys
import tempfile


def _loop(rate_hz: float, seconds: float, engine: str) -> None:
    """The measured loop (inside valgrind): warm-up, then callgrind on for ``seconds`` of periods, then a dump."""
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
    from sim_step import make_robot, servo_periods

    robot = make_robot(rate_hz, engine)
    start = robot.state().tcp_pose.copy()
    warm = int(round(0.3 * rate_hz))
    servo_periods(robot, start, 0, warm)
    pid = str(os.getpid())
    for command in (["-i", "on"], ["-z"]):
        subprocess.run(["callgrind_control", *command, pid], check=True, capture_output=True)
    servo_periods(robot, start, warm, int(round(seconds * rate_hz)))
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
