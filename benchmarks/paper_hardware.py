"""The paper's three tests on the paper's hardware in the simulator, test by test, beside the paper's figures.

    python benchmarks/paper_hardware.py [--keep DIR] [--skip-ident] [--seeds N]

Runs, through the user's commands and nothing else (the code path a real robot's log takes; this script tunes
nothing):

1. per test, ``control run --scenario paper_hardware_push_{z,x,y}.yaml --duration D`` with the default config
   (``configs/mockup.yaml``: the paper's Table 1, paper mode, 125 Hz; the scenario names the paper's start pose,
   configs/robot_paper_pose.yaml), ``D`` the run that gives the paper's coast length, and
   ``control validate --json`` of its log;
2. unless ``--skip-ident``: ``ident sweep --protocol paper --scenario ur10e_paper_hardware.yaml`` and
   ``ident fit --method paper`` (the R² of the translation sweeps).

Prints, for each of the paper's Tests 1–3, the paper's figure beside ours and the band (in band / OUT):
correlation, coast speed RMS, coast-entry speed, residual force, residual torque about the CoM (and about the TCP,
no band), rotation error in the paper's convention and the geodesic one (no band: the paper's is a convention,
docs/how-it-works/paper-experiment.md), servo tracking, and the measurements a missed band is explained by: the
model's speed minus the robot's at coast entry (the arm still trailing the model makes the speed RMS; an arm that
has caught up leaves only the servo's noise floor), the robot's rotation excursion, and the raw force's swing at
rest and in the coast (half the peak-to-peak of ``ft_raw_wrench`` about its 0.5 s moving average, largest axis).
With ``--seeds N`` every test is run with seeds ``seed, seed + 1, …`` (a copy of the preset with only ``seed``
changed) and each figure is the mean with its min–max. Does I/O: writes the logs into a temporary folder (or
``--keep DIR``) and prints.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "configs" / "scenarios"

# The paper's Tables 2-4 and Section 4.3 per test. Table 4's Test 3 row is not in the text: its figures are the
# printed means (1.61 mm, 0.089°) times 3 less Tests 1 and 2.
PAPER = {
    "Test 1 (Z)": dict(preset="paper_hardware_push_z", duration_s=13.15, coast_s=9.73, correlation=0.9995,
                       speed_rms_mm_s=2.973, v0_mm_s=118.7, residual_force_n=1.840, residual_torque_nm=0.602,
                       rotation_paper_deg=5.60, pos_rms_mm=2.11, rot_rms_deg=0.192, excursion_deg=8.7),
    "Test 2 (X)": dict(preset="paper_hardware_push_x", duration_s=15.0, coast_s=12.47, correlation=0.9988,
                       speed_rms_mm_s=3.205, v0_mm_s=83.3, residual_force_n=0.814, residual_torque_nm=0.145,
                       rotation_paper_deg=2.02, pos_rms_mm=1.08, rot_rms_deg=0.038, excursion_deg=None),
    "Test 3 (Y)": dict(preset="paper_hardware_push_y", duration_s=12.55, coast_s=9.62, correlation=0.9994,
                       speed_rms_mm_s=1.628, v0_mm_s=63.6, residual_force_n=2.502, residual_torque_nm=0.277,
                       rotation_paper_deg=5.75, pos_rms_mm=1.64, rot_rms_deg=0.037, excursion_deg=None),
}
RAW_SWING_N = 5.0  # the paper's Fig. 4: "noise amplitudes of approximately ± 5 N"


def bands(paper: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """The calibration bands of one test: fixed ones, ±20 % on the entry speed, a factor 2 on the residuals."""
    return {"correlation": (0.998, 1.0), "speed_rms_mm_s": (1.0, 5.0),
            "v0_mm_s": (0.8 * paper["v0_mm_s"], 1.2 * paper["v0_mm_s"]),
            "residual_force_n": (paper["residual_force_n"] / 2, paper["residual_force_n"] * 2),
            "residual_torque_com_nm": (paper["residual_torque_nm"] / 2, paper["residual_torque_nm"] * 2),
            "pos_rms_mm": (0.8, 3.0), "rot_rms_deg": (0.03, 0.25)}


def _cli(*args: str) -> str:
    """Run ``control``/``ident`` as a user would (this venv's interpreter); stdout, or exit with its stderr."""
    module = {"control": "control.cli", "ident": "ident.cli"}[args[0]]
    code = f"import sys; from {module} import main; sys.exit(main())"
    done = subprocess.run([sys.executable, "-c", code, *args[1:]], cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"paper_hardware: `{' '.join(args)}` failed (exit {done.returncode}):\n{done.stderr.strip()}")
    return done.stdout


def _swing(force: np.ndarray, rate_hz: float) -> float:
    """Half the peak-to-peak of each axis about its 0.5 s centred moving average, largest axis (N)."""
    w = max(1, int(0.5 * rate_hz))
    if len(force) < 2 * w:
        return float("nan")
    kernel = np.ones(w) / w
    detrended = np.stack([force[:, j] - np.convolve(force[:, j], kernel, mode="same") for j in range(3)], axis=1)
    detrended = detrended[w // 2: len(force) - w // 2]
    return float(np.max((detrended.max(axis=0) - detrended.min(axis=0)) / 2.0))


def log_figures(log_path: Path, coast: dict[str, Any]) -> dict[str, float]:
    """What the log shows beside ``control validate``: entry lag, rotation excursion, raw swing at rest / in coast."""
    from control.logs import read_log
    from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix

    log = read_log(log_path)
    t = np.asarray(log.time, dtype=float)
    rate = 1.0 / float(np.median(np.diff(t)))
    start = int(np.searchsorted(t, coast["start_s"] - 1e-9)) if coast else len(t)
    model_v = np.asarray(log.vector("model_velocity", 3), dtype=float)
    robot_v = np.asarray(log.vector("actual_TCP_speed", 6), dtype=float)[:, :3]
    pose = np.asarray(log.vector("actual_TCP_pose", 6), dtype=float)
    r0t = rotvec_to_matrix(pose[0, 3:]).T
    excursion = max(math.degrees(float(np.linalg.norm(matrix_to_rotvec(rotvec_to_matrix(p[3:]) @ r0t))))
                    for p in pose[::5])
    raw = np.asarray(log.vector("ft_raw_wrench", 6), dtype=float)[:, :3]
    counter = np.asarray(log.scalar("force_counter"), dtype=float)
    saturated = counter >= np.max(counter) if np.any(counter > 0) else np.zeros(len(t), dtype=bool)
    first_contact = max(0, int(np.argmax(saturated)) - int(0.3 * rate)) if saturated.any() else len(t)
    return {"entry_lag_mm_s": float(np.linalg.norm(model_v[start]) - np.linalg.norm(robot_v[start])) * 1e3
            if start < len(t) else float("nan"),
            "excursion_deg": excursion,
            "swing_rest_n": _swing(raw[:first_contact], rate),
            "swing_coast_n": _swing(raw[start:], rate)}


def run_test(name: str, paper: dict[str, Any], out: Path, seed: int | None) -> dict[str, Any]:
    """``control run`` + ``control validate --json`` of one test (one seed): its figures."""
    scenario = SCENARIOS / f"{paper['preset']}.yaml"
    tag = paper["preset"] if seed is None else f"{paper['preset']}_seed{seed}"
    if seed is not None:  # the preset with only its seed changed, beside it so its relative paths hold
        data = yaml.safe_load(scenario.read_text(encoding="utf-8"))
        data["seed"] = seed
        data["robot_limits"] = str((SCENARIOS / data["robot_limits"]).resolve())
        scenario = out / f"{tag}.yaml"
        scenario.write_text(yaml.safe_dump(data), encoding="utf-8")
    log = out / f"{tag}.csv"
    _cli("control", "run", "--scenario", str(scenario), "--duration", f"{paper['duration_s']:g}",
         "--log", str(log), "--overwrite", "--quiet")
    m = json.loads(_cli("control", "validate", str(log), "--json"))
    c = m["coasts"][0] if m["coasts"] else {}
    rot, trk = m["rotation"] or {}, m["tracking"] or {}
    return {"coasts": len(m["coasts"]), "coast_s": c.get("duration_s"), "correlation": c.get("correlation"),
            "speed_rms_mm_s": c.get("speed_rms_mm_s"), "v0_mm_s": c.get("v0_mm_s"),
            "residual_force_n": c.get("residual_force_n"), "residual_torque_com_nm": c.get("residual_torque_com_nm"),
            "residual_torque_tcp_nm": c.get("residual_torque_nm"),
            "rotation_paper_deg": rot.get("paper_convention_total_rms_deg"),
            "rotation_paper_axes_deg": rot.get("paper_convention_rms_deg"),
            "rotation_geodesic_deg": rot.get("geodesic_rms_deg"),
            "pos_rms_mm": trk.get("pos_rms_mm"), "rot_rms_deg": trk.get("rot_rms_deg"),
            **log_figures(log, c)}


def _fmt(values: list[float | None], digits: int) -> str:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return "–"
    mean = sum(vals) / len(vals)
    if len(vals) == 1:
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ({min(vals):.{digits}f}–{max(vals):.{digits}f})"


ROWS = (  # (label, key, digits, paper key or None)
    ("coast correlation", "correlation", 5, "correlation"),
    ("coast speed RMS, mm/s", "speed_rms_mm_s", 2, "speed_rms_mm_s"),
    ("coast-entry speed, mm/s", "v0_mm_s", 1, "v0_mm_s"),
    ("coast length, s", "coast_s", 2, "coast_s"),
    ("residual force, N", "residual_force_n", 3, "residual_force_n"),
    ("residual torque about the CoM, N·m", "residual_torque_com_nm", 3, "residual_torque_nm"),
    ("residual torque about the TCP, N·m", "residual_torque_tcp_nm", 3, None),
    ("rotation error, paper convention, total RMS °", "rotation_paper_deg", 3, "rotation_paper_deg"),
    ("rotation error, geodesic RMS °", "rotation_geodesic_deg", 3, None),
    ("servo tracking position RMS, mm", "pos_rms_mm", 2, "pos_rms_mm"),
    ("servo tracking rotation RMS, °", "rot_rms_deg", 3, "rot_rms_deg"),
    ("rotation excursion of the robot, °", "excursion_deg", 2, "excursion_deg"),
    ("model − robot speed at coast entry, mm/s", "entry_lag_mm_s", 1, None),
    ("raw force swing at rest, ± N", "swing_rest_n", 2, None),
    ("raw force swing in the coast, ± N", "swing_coast_n", 2, None),
)


def print_test(name: str, paper: dict[str, Any], runs: list[dict[str, Any]]) -> None:
    band = bands(paper)
    print(f"\n### {name}: {paper['preset']}, --duration {paper['duration_s']:g}\n")
    print("| figure | paper | band | ours | |\n|---|---|---|---|---|")
    for label, key, digits, paper_key in ROWS:
        values = [r[key] for r in runs]
        ref = paper.get(paper_key) if paper_key else None
        if key.startswith("swing"):
            ref = RAW_SWING_N
        lo_hi = band.get(key)
        verdict = ""
        if lo_hi is not None:
            finite = [v for v in values if v is not None and math.isfinite(v)]
            verdict = "in band" if finite and all(lo_hi[0] <= v <= lo_hi[1] for v in finite) else "OUT"
        shown_band = "" if lo_hi is None else f"{lo_hi[0]:.{digits}f} – {lo_hi[1]:.{digits}f}"
        print(f"| {label} | {'' if ref is None else ref} | {shown_band} | {_fmt(values, digits)} | {verdict} |")
    axes = [r["rotation_paper_axes_deg"] for r in runs if r["rotation_paper_axes_deg"]]
    if axes:
        mean_axes = np.mean(np.array(axes, dtype=float), axis=0)
        print(f"\npaper-convention RMS per axis (X, Y, Z): {', '.join(f'{x:.2f}' for x in mean_axes)}°")


def mass_r2(out: Path) -> tuple[float, dict[str, float], float]:
    """``ident sweep --protocol paper`` + ``ident fit --method paper``: mean R² of the translation sweeps, all R², mass."""
    sweeps = out / "sweeps"
    _cli("ident", "sweep", "--protocol", "paper", "--scenario", str(SCENARIOS / "ur10e_paper_hardware.yaml"),
         "--out-dir", str(sweeps), "--quiet")
    fitted = out / "fitted_mockup.yaml"  # the config a user gets; its identification section carries the R²
    _cli("ident", "fit", *sorted(str(p) for p in sweeps.glob("*.csv")), "--method", "paper", "--out", str(fitted))
    paper = yaml.safe_load(fitted.read_text())["identification"]["paper"]
    r2 = {key.split(" ")[0]: value for key, value in paper["r2"].items()}  # "x (file.csv)" → "x"
    values = list(r2.values())
    return sum(values) / len(values), r2, paper["mass"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--keep", type=Path, metavar="DIR", help="write the logs here instead of a temporary folder")
    ap.add_argument("--skip-ident", action="store_true", help="leave out the sweeps and the R² row")
    ap.add_argument("--seeds", type=int, default=1, metavar="N", help="seeds per test (the preset's first) [1]")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        print("control run + control validate per test (paper mode, Table 1 config, 125 Hz, the paper's pose):",
              flush=True)
        for name, paper in PAPER.items():
            t0 = time.perf_counter()
            base_seed = yaml.safe_load((SCENARIOS / f"{paper['preset']}.yaml").read_text(encoding="utf-8"))["seed"]
            seeds = [None] if args.seeds <= 1 else [base_seed + k for k in range(args.seeds)]
            runs = [run_test(name, paper, out, s) for s in seeds]
            print_test(name, paper, runs)
            print(f"({len(runs)} run(s), {time.perf_counter() - t0:.0f} s wall)", flush=True)
        if not args.skip_ident:
            print("\nident sweep --protocol paper + ident fit --method paper:", flush=True)
            r2_mean, r2, mass = mass_r2(out)
            print("  R² " + ", ".join(f"{k} {v:.3f}" for k, v in r2.items())
                  + f"; mean {r2_mean:.3f} (paper 0.76, band 0.6 – 0.9); mass {mass:.3f} kg (truth 7.148)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
