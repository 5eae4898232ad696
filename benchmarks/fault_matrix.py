"""The fault matrix: every robot-path command against each of ``control fake-ur``'s faults and against SIGINT, a
second SIGINT and SIGTERM in each phase; prints per case the exit code (expected, got), the time from the fault to
the exit, and our first stderr line.

    python benchmarks/fault_matrix.py                      # all 100 cases (about 15 min on 2 cores)
    python benchmarks/fault_matrix.py --only "control run" --only freeze   # cases whose name holds each text

The cases and their expectations are :mod:`control.robot.fake_ur.fault_cases`; ``tests/test_fault_matrix.py``
runs a subset. One stand-in on a loopback address of its own (UR's fixed ports), restarted only after a kill.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from control.robot.fake_ur.fault_cases import all_cases, run_case
from control.robot.fake_ur.harness import FakeURProcess


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", action="append", default=[], metavar="TEXT",
                        help="run the cases whose name contains TEXT (repeat: all must match)")
    parser.add_argument("--host", default=f"127.0.0.{3 + os.getpid() % 250}", help="loopback address of the stand-in")
    args = parser.parse_args()
    cases = [c for c in all_cases() if all(t in c.name for t in args.only)]
    print(f"{len(cases)} cases, stand-in on {args.host}; load average {os.getloadavg()[0]:.1f}", flush=True)
    print(f"{'case':58s} {'exit':>9s} {'fault→exit':>10s}  first stderr line ⟶ last line")
    failures = 0
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="fault-matrix-") as tmp, FakeURProcess(host=args.host) as ur:
        for i, case in enumerate(cases):
            out = run_case(case, ur, Path(tmp) / f"case{i}")
            ok = out.reached and out.exit_code == case.expected_exit
            if case.inject == "second client":
                ok = ok and out.first.get("exit_code") in (0, 130) and out.first.get("exit_before_signal") in (None, 0)
            failures += not ok
            took = f"{out.fault_to_exit_s:8.2f} s" if out.fault_to_exit_s is not None else "       —  "
            got = f"{case.expected_exit}/{out.exit_code}" + ("" if ok else " ✗")
            line = out.first_line[:70] + (f" ⟶ {out.last_line[:150]}" if out.last_line != out.first_line else "")
            if case.inject == "second client":
                line += f"  [first run: exit {out.first.get('exit_code')}]"
            print(f"{case.name:58s} {got:>9s} {took:>10s}  {line[:160]}", flush=True)
    print(f"{len(cases) - failures}/{len(cases)} as expected in {time.monotonic() - start:.0f} s; "
          f"load average {os.getloadavg()[0]:.1f}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
