"""Speed and memory of `ident fit` on 500 Hz sweep logs of growing length (goal: 60 s ≤ 1 s, 1 h ≤ 30 s, ≤ 2 GB).

The logs are the paper's protocol (3 translations × 4 cycles + 3 rotations × 12 s = 60 s) from the forward model
(control.payload.sensor_wrench), repeated with fresh sensor noise to reach the length asked. Each fit runs in a fresh
subprocess, timed from the start of the fit (log reading included, interpreter start and imports excluded, reported
apart) and with its peak resident memory.

    python benchmarks/ident_speed.py                     # 60 s, 5 min, 15 min, 60 min, minimal ur_rtde columns
    python benchmarks/ident_speed.py --minutes 1 60 --columns full --method wls
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from control.config import load_scenario  # noqa: E402
from control.payload import PAPER_NOISE_STD  # noqa: E402
from ident.synthetic import paper_protocol, sweep_columns  # noqa: E402

RATE = 500.0
MINIMAL = ["timestamp", "actual_TCP_pose", "actual_TCP_speed", "ft_raw_wrench"]
FULL = MINIMAL + ["actual_TCP_force", "target_TCP_pose", "actual_q", "actual_qd"]
SWEEP = ["timestamp", "actual_TCP_pose", "actual_TCP_speed", "actual_TCP_force", "ft_raw_wrench", "target_TCP_pose",
         "actual_q", "actual_qd", "sweep_time", "commanded_pose", "commanded_twist", "commanded_accel",
         "true_external_wrench"]  # the layout `ident sweep` writes (68 columns)


def block_60s() -> dict[str, np.ndarray]:
    """One pass of the paper's protocol without noise (noise is added per repetition)."""
    truth = load_scenario().payload
    parts = []
    t0 = 0.0
    for spec in paper_protocol():
        cols = sweep_columns(spec, truth, RATE, noise_std=None, bias_tcp=np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03]),
                             t0=t0)
        parts.append(cols)
        t0 = cols["timestamp"][-1] + 1.0 / RATE
    out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    n = len(out["timestamp"])
    for name in ("actual_q", "actual_qd", "commanded_twist", "commanded_accel", "true_external_wrench"):
        out[name] = np.zeros((n, 6))
    out["commanded_pose"] = out["target_TCP_pose"]
    out["sweep_time"] = out["timestamp"].copy()
    return out


def write_log(path: Path, block: dict[str, np.ndarray], minutes: float, names: list[str], seed: int = 0) -> int:
    rng = np.random.default_rng(seed)
    n_block = len(block["timestamp"])
    period = n_block / RATE
    total = int(round(minutes * 60 * RATE))
    header = []
    for name in names:
        header += [name] if block[name].ndim == 1 else [f"{name}_{i}" for i in range(block[name].shape[1])]
    with path.open("w") as handle:
        handle.write(",".join(header) + "\n")
        done, rep = 0, 0
        while done < total:
            n = min(n_block, total - done)
            cols = []
            for name in names:
                a = block[name][:n].copy()
                if name == "timestamp":
                    a = a + rep * period
                if name in ("ft_raw_wrench", "actual_TCP_force"):
                    a = a + rng.normal(size=a.shape) * PAPER_NOISE_STD
                cols.append(a.reshape(n, -1))
            np.savetxt(handle, np.hstack(cols), delimiter=",", fmt="%.17g")
            done += n
            rep += 1
    return total


CHILD = """
import json, resource, sys, time
t_imp = time.perf_counter()
from pathlib import Path
from ident.fit import FitOptions, run_fit
t_imp = time.perf_counter() - t_imp
t0, c0 = time.perf_counter(), time.process_time()
r = run_fit(FitOptions([Path(sys.argv[1])], method=sys.argv[2], out=Path(sys.argv[3])))
dt, cpu = time.perf_counter() - t0, time.process_time() - c0
ch = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"fit_s": dt, "cpu_s": cpu + ch.ru_utime + ch.ru_stime, "import_s": t_imp,
                  "peak_rss_mb": max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, ch.ru_maxrss) / 1024,
                  "mass": r.params.mass, "samples": sum(l.used_samples for l in r.logs)}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, nargs="+", default=[1, 5, 15, 60])
    ap.add_argument("--columns", choices=("minimal", "full", "sweep"), default="minimal",
                    help="minimal: timestamp, pose, speed, ft_raw_wrench (19); full: + force, target, q, qd (43); "
                         "sweep: the 68 columns `ident sweep` writes")
    ap.add_argument("--method", default="consistent", choices=("wls", "consistent", "paper"))
    ap.add_argument("--dir", type=Path, default=None, help="where to write the logs (default: a temp folder)")
    args = ap.parse_args()
    names = {"minimal": MINIMAL, "full": FULL, "sweep": SWEEP}[args.columns]
    folder = args.dir or Path(tempfile.mkdtemp(prefix="ident_speed_"))
    folder.mkdir(parents=True, exist_ok=True)
    block = block_60s()
    print(f"method {args.method}, {len(sum(([n] if block[n].ndim == 1 else [n] * block[n].shape[1] for n in names), []))}"
          f" columns, 500 Hz, logs in {folder}")
    print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (wall time grows with other load; "
          "CPU s = this fit's own CPU time incl. parser workers)")
    print(f"{'length':>8} {'samples':>9} {'file MB':>8} {'wall s':>7} {'CPU s':>7} {'wall s/1e6':>10} {'peak MB':>8} "
          f"{'import s':>9}")
    for minutes in args.minutes:
        path = folder / f"sweep_{minutes:g}min.csv"
        if not path.exists():
            t = time.perf_counter()
            write_log(path, block, minutes, names)
            print(f"  (wrote {path.name} in {time.perf_counter() - t:.0f} s)", file=sys.stderr)
        out = subprocess.run([sys.executable, "-c", CHILD, str(path), args.method, str(folder / "out.yaml")],
                             capture_output=True, text=True, cwd=ROOT, check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        mb = path.stat().st_size / 1e6
        print(f"{minutes:>6g} m {r['samples']:>9d} {mb:>8.0f} {r['fit_s']:>7.2f} {r['cpu_s']:>7.2f} "
              f"{r['fit_s'] / r['samples'] * 1e6:>10.2f} {r['peak_rss_mb']:>8.0f} {r['import_s']:>9.2f}")


if __name__ == "__main__":
    main()
