"""Cost of one admittance-controller step (``AdmittanceController.step``): median, p99, p99.9 in µs.

Goal: median ≤ 25 µs and p99.9 ≤ 100 µs on this machine, a small fraction of the 2 ms cycle at 500 Hz.
Inputs are realistic: sensor noise, a push every 2 s (contact, confirmation, coast) and a little joint motion, fed
as numpy arrays exactly as ``control run`` gets them from ``Robot.state()`` (the loop converts with ``tolist()``,
which is counted here too).

    python benchmarks/controller_step.py [--steps N] [--rate HZ] [--config FILE]

``--config``: another mock-up config, e.g. one ``ident fit --sensor-correction`` wrote (its correction then runs in
every step).
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import time

import numpy as np

from control.law.controller import AdmittanceController
from control.config import load_mockup
from trajectories.ur10e import HOME_Q, UR10eModel


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--rate", type=float, default=125.0)
    ap.add_argument("--config", default=None, help="mock-up config [configs/mockup.yaml]")
    args = ap.parse_args()
    cfg = load_mockup() if args.config is None else load_mockup(args.config)
    params = cfg.controller.for_rate(args.rate)
    pose0 = UR10eModel().fk_pose(HOME_Q)
    ctrl = AdmittanceController(cfg.payload, params, pose0, (0.1, -0.1, 0.2, 0.01, 0.0, 0.0))
    rng = np.random.default_rng(0)
    n = args.steps
    t = np.arange(n) / args.rate
    wrench = rng.normal(size=(n, 6)) * [0.3, 0.3, 0.3, 0.02, 0.02, 0.02]
    phase = t % 2.0
    push = np.where(phase < 0.3, np.sin(np.pi * phase / 0.3), 0.0)
    wrench[:, 0] += 12.0 * push
    wrench[:, 4] += 0.5 * push
    qd = rng.normal(size=(n, 6)) * 0.05
    q = np.tile(HOME_Q, (n, 1))
    durations = np.empty(n)
    cpu = np.empty(n)
    clock = time.perf_counter_ns
    cpu_clock = time.thread_time_ns  # CPU time of this thread: leaves out preemption by other processes
    gc.collect()
    gc.freeze()  # as control run does before its loop
    for k in range(n):
        w, qq, qqd = wrench[k], q[k], qd[k]
        c0 = cpu_clock()
        t0 = clock()
        ctrl.step(w.tolist(), qq.tolist(), qqd.tolist())
        t1 = clock()
        cpu[k] = cpu_clock() - c0
        durations[k] = t1 - t0
        if k % 20_000 == 0:  # keep the model in the box and exercise both EMA branches
            ctrl.model.reset(pose0)
    print(f"controller step at {args.rate:g} Hz, {n} steps (incl. tolist of the state arrays):")
    for name, arr in (("wall clock", durations / 1e3), ("thread CPU", cpu / 1e3)):
        med, p99, p999 = np.median(arr), np.percentile(arr, 99), np.percentile(arr, 99.9)
        print(f"  {name}: median {med:6.2f} µs   p99 {p99:6.2f} µs   p99.9 {p999:7.2f} µs   max {arr.max():8.1f} µs"
              f"   goal (median ≤ 25, p99.9 ≤ 100 µs) {'met' if med <= 25 and p999 <= 100 else 'NOT met'}")
    # The machine's own floor: a fixed pure-Python workload of about the same size, timed the same way. On a
    # shared, loaded machine its tail is as long as the controller's: the tail is the machine, not the step.
    ref = np.empty(n // 2)
    for k in range(len(ref)):
        c0 = cpu_clock()
        reference_work()
        ref[k] = cpu_clock() - c0
    ref /= 1e3
    print(f"  reference (fixed ~same-size pure-Python work, thread CPU): median {np.median(ref):6.2f} µs   "
          f"p99 {np.percentile(ref, 99):6.2f} µs   p99.9 {np.percentile(ref, 99.9):7.2f} µs")
    print("  (wall-clock tails include preemption by other processes on a shared machine; thread CPU time does not;"
          f" load average now {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")


def reference_work() -> float:
    """A fixed pure-Python workload (120 square roots in a loop) whose time is the machine's own floor; other
    benchmarks (``payload_switch.py``) report their figures against it too."""
    s = 0.0
    for i in range(120):
        s += math.sqrt(i * 1.1)
    return s


if __name__ == "__main__":
    main()
