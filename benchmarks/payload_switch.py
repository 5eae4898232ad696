"""Cost of the payload switch (``AdmittanceController.change_payload``): median and p99 µs of the
controller's plain-float switch against a numpy reference formula, and how far the two agree.

    python benchmarks/payload_switch.py [--calls N] [--rate HZ]

The switch runs inside one control period (``control run`` with ``online_identification``: 2 ms at 500 Hz) when
the online identification hands the controller a new body. "numpy" is the reference formula
(:func:`numpy_change_payload`, kept here only: ``R·I·Rᵀ`` and ``np.linalg.solve`` on 3×3 arrays, a second
``InertialParams`` construction, ``np.linalg.inv``); "floats" is the controller's own. Both run on twin controllers
(the shipped mock-up, at ``--rate``), alternating between the configured body and the body with a 2 kg part
(grasp_x's) at a moving pose, in interleaved blocks so that the machine's load falls on both alike; the paper
pipeline and the improved push phase (``inertial_compensation``) each.

Printed per mode: wall-clock and thread-CPU median / p99 (µs) of both, the ratio numpy/floats of the medians, each
median over the median of :func:`controller_step.reference_work` (the fixed pure-Python workload of
``benchmarks/controller_step.py``, timed the same way: the figure to compare across machines and loads), and the
largest relative difference ``‖floats − numpy‖/‖numpy‖`` of the new ``v``, ``ω`` and gravity correction over
random physically consistent bodies (condition numbers to ~300) and orientations, one switch from one state each.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from controller_step import reference_work  # noqa: E402

from control.config import load_mockup  # noqa: E402
from control.law.body import quat_to_matrix  # noqa: E402
from control.law.controller import AdmittanceController  # noqa: E402
from control.payload import InertialParams, combined_body  # noqa: E402
from trajectories.ur10e import HOME_Q, UR10eModel  # noqa: E402

# grasp_x's part (configs/scenarios/grasp_x.yaml): 2 kg off-centre.
PART = InertialParams(2.0, [0.10, 0.08, -0.06], np.diag([0.0033, 0.0033, 0.0033]))
BLOCK = 500
AGREEMENT_CASES = 2000


def numpy_change_payload(ctrl: AdmittanceController, payload: InertialParams) -> None:
    """``AdmittanceController.change_payload(payload)`` written with numpy on 3×3 arrays,
    on the controller's private state; for the "numpy" figure and the agreement check only."""
    model = ctrl.model
    new = InertialParams(payload.mass, payload.com, payload.inertia)
    rot = np.array(quat_to_matrix(model._q)).reshape(3, 3)  # noqa: SLF001
    i_old = rot @ np.array(model._ib).reshape(3, 3) @ rot.T  # noqa: SLF001
    i_new = rot @ new.inertia @ rot.T
    w = np.linalg.solve(i_new, i_old @ np.array(model._w))  # noqa: SLF001
    k = model._m / float(new.mass)  # noqa: SLF001
    model._v = (model._v[0] * k, model._v[1] * k, model._v[2] * k)  # noqa: SLF001
    model._w = (float(w[0]), float(w[1]), float(w[2]))  # noqa: SLF001
    model.payload = new
    model._m = float(new.mass)  # noqa: SLF001
    model._c = tuple(float(x) for x in new.com)  # noqa: SLF001
    model._ib = tuple(float(x) for x in new.inertia.ravel())  # noqa: SLF001
    model._ibinv = tuple(float(x) for x in np.linalg.inv(new.inertia).ravel())  # noqa: SLF001
    ctrl.payload = payload
    pp = ctrl.push_phase
    if pp is not None:
        pp.physical = payload
        pp.compensator.physical = payload
        pp._c = tuple(float(x) for x in payload.com)  # noqa: SLF001
    p0 = ctrl.calibrated_payload
    dm = float(payload.mass - p0.mass)
    dh = payload.mass * np.asarray(payload.com, dtype=float) - p0.mass * np.asarray(p0.com, dtype=float)
    ctrl._gravity_delta = (dm, float(dh[0]), float(dh[1]), float(dh[2]))  # noqa: SLF001


def _state(ctrl: AdmittanceController) -> tuple[np.ndarray, ...]:
    return (np.array(ctrl.model.velocity), np.array(ctrl.model.angular_velocity),
            np.array(ctrl._gravity_delta))  # noqa: SLF001


def _random_body(rng: np.random.Generator) -> InertialParams:
    """A physically consistent body: principal moments ``(s_y + s_z, s_x + s_z, s_x + s_y)`` of positive second
    moments over 300× (rods and plates too), turned at random."""
    s = np.exp(rng.uniform(np.log(1e-3), np.log(0.3), size=3))
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    inertia = q @ np.diag([s[1] + s[2], s[0] + s[2], s[0] + s[1]]) @ q.T
    return InertialParams(rng.uniform(0.5, 20.0), rng.uniform(-0.15, 0.15, size=3), inertia)


def _run_mode(label: str, params: object, payload: InertialParams, pose0: list[float], calls: int) -> None:
    bodies = (combined_body(payload, PART), payload)
    twins = [AdmittanceController(payload, params, pose0) for _ in range(2)]  # type: ignore[arg-type]
    switches = (lambda body: numpy_change_payload(twins[0], body), twins[1].change_payload)
    rng = np.random.default_rng(0)
    wall = [np.empty(calls), np.empty(calls)]
    cpu = [np.empty(calls), np.empty(calls)]
    clock, cpu_clock = time.perf_counter_ns, time.thread_time_ns
    worst = 0.0
    gc.collect()
    gc.freeze()
    for start in range(0, calls, BLOCK):
        # A new pose and motion for both twins each block, so the switch is not timed on one rotation only.
        pose = [*pose0[:3], *(np.asarray(pose0[3:]) + rng.normal(scale=0.3, size=3)).tolist()]
        v, w = rng.uniform(-0.1, 0.1, size=3).tolist(), rng.uniform(-0.3, 0.3, size=3).tolist()
        for ctrl in twins:
            ctrl.model.reset(pose, v, w)
        for which in (0, 1):
            switch, tw, tc = switches[which], wall[which], cpu[which]
            for k in range(start, min(start + BLOCK, calls)):
                body = bodies[k % 2]
                c0 = cpu_clock()
                t0 = clock()
                switch(body)
                t1 = clock()
                tc[k] = cpu_clock() - c0
                tw[k] = t1 - t0
    gc.unfreeze()
    for _ in range(AGREEMENT_CASES):  # one switch from one state on both twins: nothing accumulated
        pose = [*pose0[:3], *rng.normal(scale=2.0, size=3).tolist()]
        v, w = rng.uniform(-0.1, 0.1, size=3).tolist(), rng.uniform(-0.3, 0.3, size=3).tolist()
        body = _random_body(rng)
        for ctrl in twins:
            ctrl.model.reset(pose, v, w)
        numpy_change_payload(twins[0], body)
        twins[1].change_payload(body)
        for a, b in zip(_state(twins[0]), _state(twins[1])):
            worst = max(worst, float(np.linalg.norm(a - b) / np.linalg.norm(a)))
    ref = np.empty(calls)
    for k in range(calls):
        c0 = cpu_clock()
        reference_work()
        ref[k] = cpu_clock() - c0
    ref_med = float(np.median(ref)) / 1e3
    print(f"{label}:")
    for name, arrs in (("wall clock", wall), ("thread CPU", cpu)):
        (b_med, b_p99), (a_med, a_p99) = ((float(np.median(x)) / 1e3, float(np.percentile(x, 99)) / 1e3)
                                          for x in arrs)
        print(f"  {name}: numpy median {b_med:7.2f} µs  p99 {b_p99:7.2f} µs   floats median {a_med:6.2f} µs  "
              f"p99 {a_p99:6.2f} µs   numpy/floats {b_med / a_med:5.1f}×")
    b_cpu, a_cpu = (float(np.median(x)) / 1e3 for x in cpu)
    print(f"  thread-CPU median over the reference work's ({ref_med:.2f} µs): numpy {b_cpu / ref_med:5.2f}, "
          f"floats {a_cpu / ref_med:5.2f}")
    print(f"  agreement over {AGREEMENT_CASES} random bodies and poses, one switch each: largest "
          f"‖floats − numpy‖/‖numpy‖ of v, ω, the gravity correction {worst:.1e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calls", type=int, default=20_000, help="switches timed per implementation and mode")
    ap.add_argument("--rate", type=float, default=500.0, help="controller rate (Hz) [500]")
    args = ap.parse_args()
    cfg = load_mockup()
    pose0 = UR10eModel().fk_pose(HOME_Q)
    print(f"change_payload, {args.calls} calls per implementation and mode, {args.rate:g} Hz "
          f"(a {1e6 / args.rate:.0f} µs period)")
    for improved in (False, True):
        params = dataclasses.replace(cfg.controller.for_rate(args.rate), inertial_compensation=improved)
        _run_mode("improved push phase" if improved else "paper pipeline", params, cfg.payload, list(pose0),
                  args.calls)
    print(f"  (load average now {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")


if __name__ == "__main__":
    main()
