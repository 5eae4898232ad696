"""Accuracy and honesty of the static-pose fit (`ident sweep --static` + `ident fit`), beside the dynamic sweeps'.

Static: the 12 planned poses (trajectories.static_poses on configs/robot.yaml), 2 s of averaging each at 500 Hz,
the forward model at rest (control.payload.sensor_wrench with zero motion) plus the sensor's bias and noise
(ident.synthetic.sensor_noise: white, AR(1) 0.95, the hardware preset with its drift), through
ident.static_fit. Dynamic: the paper protocol at the same noise through the `ident fit` pipeline (consistent),
as in benchmarks/ident_accuracy.py. Prints mass / CoM / bias errors and how often the truth is inside ±2σ / ±3σ.
The bias's truth is its constant part: under the hardware preset's drift the session's mean drift is a common
offset that no pose separates from the bias (the simulator tests add it to the truth), so the bias coverage there
says how far that drift moves it.

    python benchmarks/static_poses.py --trials 200
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from control.config import load_mockup, load_robot_limits, load_scenario  # noqa: E402
from control.payload import sensor_wrench  # noqa: E402
from ident.fit import accumulate, prepare_arrays, robust_covariance  # noqa: E402
from ident.inertial import fit_consistent, fit_wls, propagate_uncertainty  # noqa: E402
from trajectories.frames import rotvec_to_matrix_batch  # noqa: E402
from ident.regressor import NormalEquations  # noqa: E402
from ident.static_fit import fit_static, pose_means  # noqa: E402
from ident.synthetic import NOISE_KINDS, paper_protocol, sensor_noise, sweep_columns  # noqa: E402
from trajectories.static_poses import plan_static_poses  # noqa: E402
from trajectories.ur10e import UR10eModel  # noqa: E402

RATE = 500.0
HOLD_S = 2.0
BIAS = np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])


def static_trial(rotations: list[np.ndarray], truth, rng: np.random.Generator, kind: str):
    n = int(HOLD_S * RATE)
    # One noise record over the whole session (the drift of the hardware preset carries over between poses).
    noise = sensor_noise(n * len(rotations), RATE, kind, rng)
    holds = []
    zero3 = np.zeros(3)
    for k, r in enumerate(rotations):
        w_world = sensor_wrench(truth, r, zero3, zero3, zero3)
        w_t = np.concatenate([r.T @ w_world[:3], r.T @ w_world[3:]]) + BIAS
        holds.append((np.repeat(r[None], n, axis=0), w_t[None, :] + noise[k * n:(k + 1) * n]))
    fit = fit_static(pose_means(holds))
    est = np.concatenate([[fit.mass], fit.com, fit.bias])
    std = np.concatenate([[np.sqrt(fit.cov[0, 0])], np.sqrt(np.diag(fit.com_cov())), np.sqrt(np.diag(fit.cov)[4:])])
    return est, std


def dynamic_trial(clean, truth, fallback, rng: np.random.Generator, kind: str):
    prepared, ne = [], NormalEquations()
    for i, c in enumerate(clean):
        noise_t = sensor_noise(len(c["timestamp"]), RATE, kind, rng)
        rot = rotvec_to_matrix_batch(c["actual_TCP_pose"][:, 3:])
        w = c["ft_raw_wrench"] + np.hstack([np.einsum("nij,nj->ni", rot, noise_t[:, :3]),
                                            np.einsum("nij,nj->ni", rot, noise_t[:, 3:])])
        pl = prepare_arrays(Path(f"s{i}"), c["timestamp"], c["actual_TCP_pose"], w, c["actual_TCP_speed"], RATE)
        accumulate(pl, ne)
        prepared.append(pl)
    wls = fit_wls(ne, fallback)
    est = fit_consistent(ne, wls, fallback)
    cov, _, _ = robust_covariance(prepared, est, ne.information(1.0 / est.noise_std**2), None)
    u = propagate_uncertainty(est.params, cov, est.identified)
    bias_std = np.sqrt(np.abs(np.diag(cov)[10:]))
    return (np.concatenate([[est.params.mass], est.params.com, est.bias]),
            np.concatenate([[u.mass_std], u.com_std, bias_std]))


def summary(name: str, ests: list, stds: list, truth_vec: np.ndarray) -> None:
    if not ests:
        return
    e, s = np.array(ests), np.array(stds)
    err = e - truth_vec
    z = err / s
    print(f"{name:>8}  mass {100 * np.sqrt(np.mean(err[:, 0] ** 2)) / truth_vec[0]:.4f} % rms, CoM "
          f"{1000 * np.sqrt(np.mean(err[:, 1:4] ** 2)):.4f} mm rms, bias F {np.sqrt(np.mean(err[:, 4:7] ** 2)):.4f} N "
          f"τ {np.sqrt(np.mean(err[:, 7:] ** 2)):.5f} N·m rms;  1σ mass {np.mean(s[:, 0]) * 1000:.2f} g, CoM "
          f"{1000 * np.mean(s[:, 1:4]):.4f} mm")
    names = ["m", "cx", "cy", "cz", "bFx", "bFy", "bFz", "btx", "bty", "btz"]
    for k in (2.0, 3.0):
        per = (np.abs(z) <= k).mean(axis=0)
        print(f"{'':>8}  ±{k:g}σ: " + " ".join(f"{n} {100 * f:5.1f}%" for n, f in zip(names, per))
              + f"   worst {100 * per.min():5.1f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=200, help="noise seeds for the static fit (default 200)")
    ap.add_argument("--dynamic-trials", type=int, default=20, help="noise seeds for the dynamic fit (default 20)")
    ap.add_argument("--noise", nargs="+", choices=NOISE_KINDS, default=list(NOISE_KINDS))
    args = ap.parse_args()
    truth = load_scenario().payload
    fallback = load_mockup().payload
    kin = UR10eModel()
    rotations = [kin.fk(q)[0] for q in plan_static_poses(load_robot_limits(), 12)]
    clean = [sweep_columns(s, truth, RATE, noise_std=None, bias_tcp=BIAS) for s in paper_protocol()]
    truth_vec = np.concatenate([[truth.mass], truth.com, BIAS])
    print(f"static: 12 poses × {HOLD_S:g} s at {RATE:g} Hz (24 s of data); dynamic: the paper protocol (60 s); "
          f"noise 0.3 N / 0.02 N·m; truth m {truth.mass} kg, c {truth.com.tolist()} m")
    for kind in args.noise:
        t0 = time.perf_counter()
        rng = np.random.default_rng(7)
        st = [static_trial(rotations, truth, rng, kind) for _ in range(args.trials)]
        t1 = time.perf_counter()
        dy = [dynamic_trial(clean, truth, fallback, rng, kind) for _ in range(args.dynamic_trials)]
        t2 = time.perf_counter()
        print(f"\n-- noise {kind}: static {args.trials} seeds ({t1 - t0:.1f} s), dynamic {args.dynamic_trials} seeds "
              f"({t2 - t1:.1f} s)")
        summary("static", [a for a, _ in st], [b for _, b in st], truth_vec)
        summary("dynamic", [a for a, _ in dy], [b for _, b in dy], truth_vec)


if __name__ == "__main__":
    main()
