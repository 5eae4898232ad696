"""Wall time from start to exit of ``ident --help``, ``control --help`` and every subcommand's ``--help`` (s).

Goal: each ≤ 0.3 s, so a user asking for help is not kept waiting for the numerical stack (numpy, scipy, CasADi,
pinocchio, MuJoCo, matplotlib), which only a command that does the work loads. Each command runs ``--repeat``
times as its own process (the installed entry points, so Python's start-up is counted); the median, the minimum
and the maximum are printed, with the interpreter's bare start-up (``python -c pass``) for reference.

    python benchmarks/cli_help.py [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time

COMMANDS = (
    ("ident", "--help"), ("ident", "sweep", "--help"), ("ident", "fit", "--help"), ("ident", "excite", "--help"),
    ("control", "--help"), ("control", "run", "--help"), ("control", "validate", "--help"),
    ("control", "demo", "--help"), ("control", "view", "--help"), ("control", "characterize", "--help"),
    ("control", "fake-ur", "--help"),
)


def wall_times(argv: list[str], repeat: int) -> list[float]:
    """Wall seconds of ``repeat`` runs of ``argv``, each a fresh process, output discarded."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7, help="runs per command [7]")
    args = ap.parse_args()
    bindir = os.path.dirname(sys.executable)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; {args.repeat} runs each")
    bare = wall_times([sys.executable, "-c", "pass"], args.repeat)
    print(f"{'python -c pass':32s} median {statistics.median(bare):.3f} s")
    worst = 0.0
    for command in COMMANDS:
        exe = shutil.which(command[0], path=bindir) or shutil.which(command[0])
        times = wall_times([exe, *command[1:]], args.repeat)
        median = statistics.median(times)
        worst = max(worst, median)
        print(f"{' '.join(command):32s} median {median:.3f} s  (min {min(times):.3f}, max {max(times):.3f})")
    print(f"slowest median {worst:.3f} s (goal ≤ 0.3 s: {'met' if worst <= 0.3 else 'missed'})")


if __name__ == "__main__":
    main()
