"""The paper's hardware in the simulator against the paper's own measurements.

    python benchmarks/paper_hardware.py [--duration 15] [--keep DIR] [--skip-ident]

Runs, through the user's commands and nothing else (the code path a real robot's log takes; this script tunes
nothing):

1. ``control run --scenario paper_hardware_push_{x,y,z}.yaml`` with the default config (``configs/mockup.yaml``:
   the paper's Table 1, paper mode, 125 Hz) and ``control validate --json`` of each log;
2. ``ident sweep --protocol paper --scenario ur10e_paper_hardware.yaml`` and ``ident fit --method paper`` (the R²
   per translation sweep from the config it writes).

Prints the six figures below beside the paper's value and the band the preset must land in, with
"in band" / "OUT". Each figure is the mean over the three tests (the paper's Table 2 and Table 4 means; for the
rotation error the range of the three tests' total RMS, as the paper's "2–6°"). Does I/O: writes the logs into a
temporary folder (or ``--keep DIR``) and prints.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "configs" / "scenarios"
PUSHES = ("paper_hardware_push_x", "paper_hardware_push_y", "paper_hardware_push_z")

# (figure, paper's value as text, band low, band high): from the paper's Tables 2 and 4, Figs. 7–8,
# Sections 2.2 and 4.
TABLE = (
    ("coast speed correlation (Table 2, mean)", "0.9992", 0.998, 0.9998),
    ("coast speed RMS error, mm/s (Table 2, mean)", "2.6", 1.5, 4.0),
    ("rotation error after a push, ° total RMS (Figs. 7-8)", "2-6", 1.5, 8.0),
    ("residual force during coasts, N (Section 4)", "1.7 ± 0.8", 0.9, 2.5),
    ("servo tracking position RMS, mm (Table 4)", "1.61", 0.8, 3.0),
    ("servo tracking rotation RMS, ° (Table 4)", "0.089", 0.04, 0.2),
    ("mass regression R², paper method (Section 2.2)", "0.76", 0.6, 0.9),
)


def _cli(*args: str) -> str:
    """Run ``control``/``ident`` as a user would (this venv's interpreter); stdout, or exit with its stderr."""
    module = {"control": "control.cli", "ident": "ident.cli"}[args[0]]
    code = f"import sys; from {module} import main; sys.exit(main())"
    done = subprocess.run([sys.executable, "-c", code, *args[1:]], cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"paper_hardware: `{' '.join(args)}` failed (exit {done.returncode}):\n{done.stderr.strip()}")
    return done.stdout


def _mean(values: list[float]) -> float:
    finite = [v for v in values if v is not None]
    return sum(finite) / len(finite) if finite else float("nan")


def push_figures(out: Path, duration_s: float) -> dict[str, Any]:
    """``control run`` + ``control validate --json`` on each push scenario: per-test coast, rotation and tracking."""
    per_test = {}
    for name in PUSHES:
        log = out / f"{name}.csv"
        t0 = time.perf_counter()
        _cli("control", "run", "--scenario", str(SCENARIOS / f"{name}.yaml"), "--duration", f"{duration_s:g}",
             "--log", str(log), "--overwrite", "--quiet")
        m = json.loads(_cli("control", "validate", str(log), "--json"))
        coasts = m["coasts"]
        per_test[name] = {
            "coasts": len(coasts),
            "correlation": _mean([c["correlation"] for c in coasts]),
            "speed_rms_mm_s": _mean([c["speed_rms_mm_s"] for c in coasts]),
            "residual_force_n": _mean([c["residual_force_n"] for c in coasts]),
            "rotation_deg": None if m["rotation"] is None else m["rotation"]["total_rms_deg"],
            "pos_rms_mm": None if m["tracking"] is None else m["tracking"]["pos_rms_mm"],
            "rot_rms_deg": None if m["tracking"] is None else m["tracking"]["rot_rms_deg"],
            "wall_s": time.perf_counter() - t0,
        }
        t = per_test[name]
        print(f"  {name}: {t['coasts']} coast(s), corr {t['correlation']:.5f}, speed RMS {t['speed_rms_mm_s']:.2f} "
              f"mm/s, residual {t['residual_force_n']:.2f} N, rotation {t['rotation_deg']:.3f}°, tracking "
              f"{t['pos_rms_mm']:.2f} mm / {t['rot_rms_deg']:.3f}° ({t['wall_s']:.0f} s wall)", flush=True)
    return per_test


def mass_r2(out: Path) -> tuple[float, dict[str, float], float]:
    """``ident sweep --protocol paper`` + ``ident fit --method paper``: mean R² of the translation sweeps, all R², mass."""
    sweeps = out / "sweeps"
    _cli("ident", "sweep", "--protocol", "paper", "--scenario", str(SCENARIOS / "ur10e_paper_hardware.yaml"),
         "--out-dir", str(sweeps), "--quiet")
    fitted = out / "fitted_mockup.yaml"  # the config a user gets; its identification section carries the R²
    _cli("ident", "fit", *sorted(str(p) for p in sweeps.glob("*.csv")), "--method", "paper", "--out", str(fitted))
    paper = yaml.safe_load(fitted.read_text())["identification"]["paper"]
    r2 = {key.split(" ")[0]: value for key, value in paper["r2"].items()}  # "x (file.csv)" → "x"
    return _mean(list(r2.values())), r2, paper["mass"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=15.0, metavar="S",
                    help="control run time after the bias calibration, s (push at 6 s, coast to the end) [15]")
    ap.add_argument("--keep", type=Path, metavar="DIR", help="write the logs here instead of a temporary folder")
    ap.add_argument("--skip-ident", action="store_true", help="leave out the sweeps and the R² row")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        print("control run + control validate (paper mode, Table 1 config, 125 Hz):", flush=True)
        tests = push_figures(out, args.duration).values()
        rotations = [t["rotation_deg"] for t in tests]
        figures: list[float | str] = [
            _mean([t["correlation"] for t in tests]), _mean([t["speed_rms_mm_s"] for t in tests]),
            min(rotations), _mean([t["residual_force_n"] for t in tests]),
            _mean([t["pos_rms_mm"] for t in tests]), _mean([t["rot_rms_deg"] for t in tests]),
        ]
        shown = [f"{figures[0]:.5f}", f"{figures[1]:.2f}", f"{min(rotations):.3f}–{max(rotations):.3f}",
                 f"{figures[3]:.2f}", f"{figures[4]:.2f}", f"{figures[5]:.3f}"]
        checks = [figures[0], figures[1], None, figures[3], figures[4], figures[5]]
        if not args.skip_ident:
            print("ident sweep --protocol paper + ident fit --method paper:", flush=True)
            r2_mean, r2, mass = mass_r2(out)
            print("  R² " + ", ".join(f"{k} {v:.3f}" for k, v in r2.items()) + f"; mass {mass:.3f} kg (truth 7.148)")
            shown.append(f"{r2_mean:.3f}")
            checks.append(r2_mean)
        print("\n| figure | paper | band | simulator | |\n|---|---|---|---|---|")
        for (label, paper, lo, hi), value, check in zip(TABLE, shown, checks):
            if check is None:  # the rotation: every test's figure must be in the band
                ok = all(lo <= r <= hi for r in rotations)
            else:
                ok = lo <= check <= hi
            print(f"| {label} | {paper} | {lo:g} – {hi:g} | {value} | {'in band' if ok else 'OUT'} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
