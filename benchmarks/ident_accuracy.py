"""Accuracy of `ident fit` on the paper's sweep protocol at the paper's noise, and honesty of its 1σ.

Protocol (Section 2.2): X/Y translations 100 mm, Z 40 mm, 0.5 Hz, 4 cycles each; rotations 12° about X, Y, Z at
0.5 Hz for 12 s each; 500 Hz; sensor noise 0.3 N / 0.02 N·m (1σ; the paper's 0.9 N / 0.06 N·m at 3σ) and a
constant sensor bias. The wrench comes from the forward model control.payload.sensor_wrench; the truth is the
default simulator scenario (products of inertia, CoM off every axis).

Prints, per method (consistent, wls, paper on the same data): the errors against the goals (mass ≤ 0.3 %,
CoM ≤ 0.5 mm, every inertia entry ≤ 0.003 kg·m²), then a Monte Carlo over noise seeds: how often the truth is
inside ±2σ and ±3σ, per parameter, for white noise, AR(1) 0.95 per sample and the hardware preset's noise
(ident.synthetic.sensor_noise); the 1σ are the HAC ones `ident fit` reports (ident.covariance). With --sim, one run of the protocol on the simulator too.

    python benchmarks/ident_accuracy.py --trials 200
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from control.config import load_mockup, load_scenario  # noqa: E402
from control.payload import InertialParams  # noqa: E402
from ident.fit import accumulate, prepare_arrays, robust_covariance  # noqa: E402
from trajectories.frames import rotvec_to_matrix_batch  # noqa: E402
from ident.inertial import fit_consistent, fit_wls, propagate_uncertainty  # noqa: E402
from ident.paper_method import PaperSweep, fit_paper  # noqa: E402
from ident.regressor import NormalEquations  # noqa: E402
from control.payload import PAPER_NOISE_STD  # noqa: E402
from ident.synthetic import NOISE_KINDS, paper_protocol, sensor_noise, sweep_columns  # noqa: E402

RATE = 500.0
BIAS = np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])
NAMES = ["m", "cx", "cy", "cz", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"]
IJ = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]


def clean_sweeps(truth: InertialParams, bias: np.ndarray | None) -> list[dict[str, np.ndarray]]:
    return [sweep_columns(s, truth, RATE, noise_std=None, bias_tcp=bias) for s in paper_protocol()]


def vec(p: InertialParams) -> np.ndarray:
    return np.concatenate([[p.mass], p.com, [p.inertia[i, j] for i, j in IJ]])


def run_trial(clean: list[dict[str, np.ndarray]], rng: np.random.Generator, fallback: InertialParams,
              paper: bool, kind: str = "white") -> dict[str, tuple[np.ndarray, np.ndarray]]:
    prepared = []
    ne = NormalEquations()
    for i, c in enumerate(clean):
        noise_t = sensor_noise(len(c["timestamp"]), RATE, kind, rng, PAPER_NOISE_STD)
        rot = rotvec_to_matrix_batch(c["actual_TCP_pose"][:, 3:])  # sensor-frame noise into world axes
        wrench = c["ft_raw_wrench"] + np.hstack([np.einsum("nij,nj->ni", rot, noise_t[:, :3]),
                                                 np.einsum("nij,nj->ni", rot, noise_t[:, 3:])])
        pl = prepare_arrays(Path(f"sweep{i}"), c["timestamp"], c["actual_TCP_pose"], wrench, c["actual_TCP_speed"], RATE)
        accumulate(pl, ne)
        prepared.append(pl)
    out = {}
    wls = fit_wls(ne, fallback)
    cons = fit_consistent(ne, wls, fallback)
    for est in (wls, cons):
        cov, _, _ = robust_covariance(prepared, est, ne.information(1.0 / est.noise_std**2), None)
        u = propagate_uncertainty(est.params, cov, est.identified)
        std = np.concatenate([[u.mass_std], u.com_std, [u.inertia_std[i, j] for i, j in IJ]])
        out[est.method] = (vec(est.params), std)
    if paper:
        pr = fit_paper([PaperSweep(p.path.name, p.motion.time, p.motion.rotation, p.position, p.motion.accel,
                                   p.omega_raw, p.wrench_raw, p.valid, p.wrench_filtered) for p in prepared])
        p = pr.params(fallback.inertia)
        std = np.concatenate([[pr.mass_std], pr.com_std, pr.inertia_diag_std, [np.nan] * 3])
        out["paper"] = (vec(p), std)
    return out


def goals_line(name: str, est: np.ndarray, truth: np.ndarray) -> str:
    err = est - truth
    mass_pct = 100 * abs(err[0]) / truth[0]
    com_mm = 1000 * np.max(np.abs(err[1:4]))
    inertia = np.max(np.abs(err[4:]))
    ok = mass_pct <= 0.3 and com_mm <= 0.5 and inertia <= 0.003
    diag = np.max(np.abs(err[4:7]))
    return (f"{name:>11}  mass {mass_pct:6.3f} %   CoM {com_mm:6.3f} mm   max |ΔI| {inertia:.5f} kg·m² "
            f"(diagonal {diag:.5f})   {'meets the goals' if ok else 'MISSES a goal'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=200, help="Monte Carlo noise seeds (default 200)")
    ap.add_argument("--noise", nargs="+", choices=NOISE_KINDS, default=list(NOISE_KINDS),
                    help="sensor noise kinds of the Monte Carlo (ident.synthetic.NOISE_KINDS; default all)")
    ap.add_argument("--sim", action="store_true", help="also run the protocol once on the simulator (ident sweep)")
    args = ap.parse_args()
    truth = load_scenario().payload
    tv = vec(truth)
    fallback = load_mockup().payload
    clean = clean_sweeps(truth, BIAS)
    clean0 = clean_sweeps(truth, None)
    print("paper protocol: 3 translations × 4 cycles + 3 rotations × 12 s, 500 Hz, noise 0.3 N / 0.02 N·m (1σ)")
    print("truth: m", truth.mass, "kg, c", truth.com.tolist(), "m, I_c", truth.inertia.round(4).tolist())
    print("\n-- one run, sensor bias [1.2, -0.8, 2.0] N, [0.05, -0.04, 0.03] N·m (paper method: also with a zeroed sensor)")
    one = run_trial(clean, np.random.default_rng(0), fallback, paper=True)
    one0 = run_trial(clean0, np.random.default_rng(0), fallback, paper=True)
    for name in ("consistent", "wls", "paper"):
        print(goals_line(name, one[name][0], tv))
    print(goals_line("paper, zero", one0["paper"][0], tv) + "   (products of inertia not estimated: "
          f"{np.max(np.abs(tv[7:])):.4f} kg·m² at most)")
    print(f"{'':>11}  1σ (consistent): mass {one['consistent'][1][0]:.4f} kg, CoM ≤ "
          f"{1000 * np.max(one['consistent'][1][1:4]):.3f} mm, inertia ≤ {np.max(one['consistent'][1][4:]):.5f} kg·m²")

    for kind in args.noise:
        print(f"\n-- Monte Carlo: {args.trials} noise seeds, noise {kind}: truth inside ±2σ / ±3σ (goal ≥ 95 % / ≥ 99 %)")
        t0 = time.perf_counter()
        zs = {m: [] for m in ("consistent", "wls", "paper")}
        for seed in range(args.trials):
            res = run_trial(clean, np.random.default_rng(1000 + seed), fallback, paper=False, kind=kind)
            if kind == "white":
                # The paper's method on the same noise with a zeroed sensor (its assumption, Section 2.3).
                res["paper"] = run_trial(clean0, np.random.default_rng(1000 + seed), fallback, paper=True)["paper"]
            for m, (est, std) in res.items():
                zs[m].append((est - tv) / std)
        dt = time.perf_counter() - t0
        for m in ("consistent", "wls", "paper"):
            if not zs[m]:
                continue
            z = np.array(zs[m])
            valid = np.isfinite(z[0])
            for k in (2.0, 3.0):
                per = (np.abs(z[:, valid]) <= k).mean(axis=0)
                print(f"{m:>11}  ±{k:g}σ: " + " ".join(f"{n} {100 * f:5.1f}%" for n, f in
                                                    zip(np.array(NAMES)[valid], per))
                      + f"   worst {100 * per.min():5.1f} %")
            print(f"{'':>11}  all {int(valid.sum())} within ±3σ at once: "
                  f"{100 * (np.abs(z[:, valid]) <= 3).all(axis=1).mean():5.1f} % of trials; "
                  f"rms of the normalised errors {np.sqrt(np.nanmean(z[:, valid] ** 2)):.3f} (1 = honest)")
        print(f"({dt:.1f} s, {dt / args.trials:.2f} s per trial)")

    if args.sim:
        with tempfile.TemporaryDirectory() as d:
            subprocess.run([sys.executable, "-m", "ident.cli", "sweep", "--protocol", "paper", "--quiet",
                            "--out-dir", d], check=True, cwd=ROOT, capture_output=True)
            logs = sorted(str(p) for p in Path(d).glob("*.csv"))
            print("\n-- simulator (ident sweep --protocol paper, scenario default)")
            for m in ("consistent", "wls", "paper"):
                out = subprocess.run([sys.executable, "-m", "ident.cli", "fit", *logs, "--method", m, "--json",
                                      "--dry-run", "--out", str(Path(d) / "o.yaml")], check=True, cwd=ROOT,
                                     capture_output=True, text=True)
                import json

                r = json.loads(out.stdout)
                inertia = np.array(r["inertia"])
                est = np.concatenate([[r["mass"]], r["com"], [inertia[i, j] for i, j in IJ]])
                print(goals_line(m, est, tv))


if __name__ == "__main__":
    main()
