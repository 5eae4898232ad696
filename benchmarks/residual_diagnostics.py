"""How often `ident fit`'s residual diagnostics warn: on clean data (false alarms) and on misfits (detection).

Data: the paper protocol shortened (1 cycle per translation, 4 s per rotation, 500 Hz), the forward model
(ident.synthetic) with the paper's noise level in each kind of ident.synthetic.NOISE_KINDS; misfits from
ident.synthetic.with_misfit (a bias constant in base axes, a 10 ms delay, joint-velocity crosstalk, a 3 % gain
error of Fz, cable drag). Prints the share of fits that warn and the channels flagged most often.

    python benchmarks/residual_diagnostics.py --clean 100 --misfit 20
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from control.config import load_mockup, load_scenario  # noqa: E402
from ident.fit import accumulate, prepare_arrays, residual_diagnostics, robust_covariance  # noqa: E402
from ident.inertial import fit_wls  # noqa: E402
from trajectories.frames import rotvec_to_matrix_batch  # noqa: E402
from ident.regressor import NormalEquations  # noqa: E402
from ident.synthetic import (MISFITS, NOISE_KINDS, joint_velocities, paper_protocol, sensor_noise,  # noqa: E402
                             sweep_columns, with_misfit)

RATE = 500.0
BIAS = np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03])


def flagged(cols, qds, fallback, noise: str, misfit: str | None, rng: np.random.Generator) -> set[str]:
    prepared, ne = [], NormalEquations()
    for i, c in enumerate(cols):
        w = c["ft_raw_wrench"] if misfit is None else with_misfit(c, misfit, qds[i])
        n = sensor_noise(len(w), RATE, noise, rng)
        rot = rotvec_to_matrix_batch(c["actual_TCP_pose"][:, 3:])
        w = w + np.hstack([np.einsum("nij,nj->ni", rot, n[:, :3]), np.einsum("nij,nj->ni", rot, n[:, 3:])])
        pl = prepare_arrays(Path(f"s{i}"), c["timestamp"], c["actual_TCP_pose"], w, c["actual_TCP_speed"], RATE)
        accumulate(pl, ne)
        prepared.append(pl)
    est = fit_wls(ne, fallback)
    _, _, resid = robust_covariance(prepared, est, ne.information(1.0 / est.noise_std**2), None)
    diags, _ = residual_diagnostics(prepared, resid, est, None)
    return {d.channel for d in diags if d.misfit}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clean", type=int, default=100, help="seeds per noise kind on clean data (default 100)")
    ap.add_argument("--misfit", type=int, default=20, help="seeds per misfit and noise kind (default 20)")
    args = ap.parse_args()
    truth = load_scenario().payload
    fallback = load_mockup().payload
    cols = [sweep_columns(s, truth, RATE, noise_std=None, bias_tcp=BIAS) for s in paper_protocol(1, 4.0)]
    qds = [joint_velocities(c) for c in cols]
    rng = np.random.default_rng(11)
    print("clean data (goal: at most 5 % of fits warn)")
    for noise in NOISE_KINDS:
        t0 = time.perf_counter()
        hits = [flagged(cols, qds, fallback, noise, None, rng) for _ in range(args.clean)]
        print(f"  {noise:>9}: {sum(bool(h) for h in hits)} of {args.clean} fits warn "
              f"({time.perf_counter() - t0:.0f} s)")
    print("misfits (goal: every fit warns, on the misfit's channels)")
    for misfit in MISFITS:
        for noise in ("white", "hardware", "ar1"):
            hits = [flagged(cols, qds, fallback, noise, misfit, rng) for _ in range(args.misfit)]
            counts = Counter(ch for h in hits for ch in h)
            print(f"  {misfit:>9}, {noise:>8}: {sum(bool(h) for h in hits)} of {args.misfit} warn; channels "
                  + ", ".join(f"{ch} {n}" for ch, n in counts.most_common()))


if __name__ == "__main__":
    main()
