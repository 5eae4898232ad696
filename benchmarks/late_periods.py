"""Late control periods during a push: the impulse the emulated body keeps, caught up or not.

    python benchmarks/late_periods.py [--rate 125]

A random share of the control periods comes one period late (the loop misses a sample, as on a loaded machine;
the push itself runs in the simulator's time, unchanged), around ``push_x``. Two policies for a sample that
arrives ``n`` periods after the last one:

* **caught up** (``control run``): the controller runs ``n`` times on that sample (``periods = n``), the body keeps
  the robot's clock;
* **nominal** (before): one nominal period per sample, whatever the clock says.

Printed per share: the body's speed at the end of the shove and its received impulse (``control.analysis.push_fidelity``)
against the on-time run, and the momentum error against the true impulse (each sample's true wrench held over
the periods that really passed). Figures are deterministic (seeded).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from control.law.conditioner import calibrate_bias  # noqa: E402
from control.law.controller import AdmittanceController
from control.robot.sim.backend import SimRobot  # noqa: E402
from control.config import load_mockup, load_robot_limits, load_scenario  # noqa: E402
from control.logs import LogData  # noqa: E402
from control.analysis.push_fidelity import push_phase_section  # noqa: E402


def run(rate: float, late_fraction: float, catch_up: bool, improved: bool, duration_s: float = 4.0,
        seed: int = 0) -> dict[str, Any]:
    """One run with a share ``late_fraction`` of the control periods one period late (a missed sample each)."""
    cfg = load_mockup()
    params = dataclasses.replace(cfg.controller.for_rate(rate), bias_samples=int(0.4 * rate),
                                 inertial_compensation=improved)
    base = load_scenario(ROOT / "configs" / "scenarios" / "push_x.yaml")
    # The paper's mode with the shipped 8 N shove; the improved mode with half of it and no residual drag, so that
    # its body stays under the 200 mm/s cap (docs/how-it-works/push-phase.md).
    scale = 0.5 if improved else 1.0
    push = dataclasses.replace(base.pushes[0], start_s=2.0, force=base.pushes[0].force * scale)
    sensor = dataclasses.replace(base.sensor, velocity_drag=0.0) if improved else base.sensor
    sc = dataclasses.replace(base, pushes=(push,), sensor=sensor, faults=())
    robot = SimRobot(sc, rate_hz=rate)
    robot.set_payload(cfg.payload.mass, cfg.payload.com.tolist())
    robot.move_j(load_robot_limits().home_q.tolist())
    samples = []
    for k in range(int(0.5 * rate) + params.bias_samples):
        t0 = robot.init_period()
        st = robot.state()
        if k >= int(0.5 * rate):
            samples.append(st.tcp_force.tolist())
        robot.wait_period(t0)
    period = 1.0 / rate
    rng = np.random.default_rng(seed)
    # From now on a period is late by one more period with probability late_fraction (the loop misses a sample).
    robot.sim.late_cycle_delay = lambda t=None: period if rng.random() < late_fraction else 0.0  # type: ignore
    st = robot.state()
    ctrl = AdmittanceController(cfg.payload, params, st.tcp_pose.tolist(), calibrate_bias(samples, params))
    rows: dict[str, list[Any]] = {k: [] for k in ("timestamp", "true_external_wrench", "model_velocity",
                                                  "model_angular_velocity", "model_pose", "model_periods")}
    elapsed: list[int] = []
    t_first = st.timestamp
    t_end = t_first + duration_s
    done = passed = 0  # periods the model ran, periods that passed
    while True:
        t0 = robot.init_period()
        st = robot.state()
        if st.timestamp > t_end:
            break
        due = round((st.timestamp - t_first) / period) + 1  # periods passed on the robot's clock, this one included
        n = max(1, due - done) if catch_up else 1
        elapsed.append(max(1, due - passed))
        passed += elapsed[-1]
        done += n
        r = ctrl.step(st.tcp_force.tolist(), st.q.tolist(), st.qd.tolist(), n)
        robot.servo_l(r.pose, 0.0, 0.0, period, params.servo_lookahead, params.servo_gain)
        for key, value in (("timestamp", st.timestamp), ("true_external_wrench", st.true_external_wrench),
                           ("model_velocity", r.velocity), ("model_angular_velocity", r.angular_velocity),
                           ("model_pose", r.pose), ("model_periods", n)):
            rows[key].append(value)
        robot.wait_period(t0)
    log = LogData.from_arrays(rows)
    section = push_phase_section(log, cfg.payload, params)["pushes"][0]
    t = log.time
    # The true impulse over the analysed window, every sample held over the periods that really passed.
    win = (t >= section["start_s"] - 1e-9) & (t < section["start_s"] + section["window_s"] - 1e-9)
    truth = log.vector("true_external_wrench")[:, 0]
    j_true = float(np.sum(truth[win] * np.asarray(elapsed)[win])) * period
    received = float(section["received_impulse_n_s"][0])
    v_release = float(np.interp(push.start_s + push.duration_s, t, log.vector("model_velocity")[:, 0]))
    late = int(np.sum(np.asarray(elapsed) > 1))
    return {"v_release": v_release, "received": received, "impulse": j_true,
            "error": 100.0 * abs(received - j_true) / abs(j_true), "late": late, "rows": len(t)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rate", type=float, default=125.0, help="control rate, Hz (125 or 500)")
    ap.add_argument("--seeds", type=int, default=5, help="random late-period patterns per row [5]")
    args = ap.parse_args(argv)
    rate = args.rate
    budget = 10.0 / rate  # control run's default: more than 10 late periods within 1 s stops the run
    print(f"# Late periods at {rate:g} Hz: a share of the periods one period late (a sample missed), "
          f"{args.seeds} random patterns each; control run stops above {100 * budget:.0f} % (10 per second)\n")
    print("| mode | late periods | policy | speed at release vs on time | received impulse vs on time "
          "| momentum error vs true impulse (%) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for improved in (False, True):
        mode = "improved, ½ push" if improved else "paper, 8 N push"
        ref = run(rate, 0.0, True, improved)
        print(f"| {mode} | 0 % | on time | 1 ({1e3 * ref['v_release']:.1f} mm/s) | 1 ({ref['received']:.4f} N·s) | "
              f"{ref['error']:.2f} |", flush=True)
        for fraction in (0.02, 0.05, 0.08, 0.25):
            for catch_up in (True, False):
                ms = [run(rate, fraction, catch_up, improved, seed=s) for s in range(args.seeds)]
                vr = np.array([m["v_release"] for m in ms]) / ref["v_release"]
                rr = np.array([m["received"] for m in ms]) / ref["received"]
                er = np.array([m["error"] for m in ms])
                print(f"| {mode} | {100 * fraction:g} % | {'caught up' if catch_up else 'nominal'} | "
                      f"{vr.mean():.3f} ({vr.min():.3f}–{vr.max():.3f}) | {rr.mean():.3f} ({rr.min():.3f}–{rr.max():.3f}) "
                      f"| {er.mean():.2f} (max {er.max():.2f}) |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
