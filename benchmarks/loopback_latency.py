"""Loopback latency and missed cycles: the real ur_rtde client against ``control fake-ur`` on 127.0.0.1.

Runs a 500 Hz servoL loop (``initPeriod``/``waitPeriod``, as ``control run`` does) for ``--duration`` seconds.
Every ``--probe-interval`` seconds the target steps by ``--step`` mm along z; the cycle then polls the receive
interface until the actual TCP pose moves, and records the wall-clock time from the ``servoL`` call to that
update (the latency of one command through the stand-in: RTDE in, the next 2 ms tick, RTDE out, the client's
receive thread). The other cycles hold the target, so the pose is at rest when a probe starts.

Prints latency p50/p99/max, the client loop's late cycles (period > 1.5 × nominal), the receive stream's
stale reads, and the stand-in's own late ticks. Usage::

    python benchmarks/loopback_latency.py              # 60 s at 500 Hz
    python benchmarks/loopback_latency.py --duration 10
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np


def _percentiles(values: list[float]) -> str:
    if not values:
        return "n/a"
    a = np.asarray(values) * 1e3
    return f"p50 {np.percentile(a, 50):.2f} ms, p99 {np.percentile(a, 99):.2f} ms, max {a.max():.2f} ms (n = {a.size})"


def run(duration: float, rate: float, probe_interval: float, step_mm: float, scenario: str | None) -> dict[str, Any]:
    import rtde_control
    import rtde_receive

    from control.robot.fake_ur.harness import FakeURProcess

    period = 1.0 / rate
    lookahead, gain = 0.03, 2000.0  # the stiffest servo the client allows: the pose moves on the next tick
    latencies: list[float] = []
    periods: list[float] = []
    stale = 0
    with FakeURProcess(scenario, rate_hz=rate) as ur:
        rx = rtde_receive.RTDEReceiveInterface("127.0.0.1", rate)
        ctrl = rtde_control.RTDEControlInterface("127.0.0.1", rate)
        try:
            base = rx.getActualTCPPose()
            target = list(base)
            sign = 1.0
            n = int(round(duration * rate))
            probe_every = max(1, int(round(probe_interval * rate)))
            before = ur.stats()
            last_ts = rx.getTimestamp()
            t_prev = time.perf_counter()
            for k in range(n):
                t_start = ctrl.initPeriod()
                now = time.perf_counter()
                if k:
                    periods.append(now - t_prev)
                t_prev = now
                ts = rx.getTimestamp()
                if ts == last_ts:
                    stale += 1
                last_ts = ts
                probe = k > 0 and k % probe_every == 0
                if probe:
                    z0 = rx.getActualTCPPose()[2]
                    target[2] = base[2] + (step_mm * 1e-3 if sign > 0 else 0.0)
                    sign = -sign
                t_call = time.perf_counter()
                if not ctrl.servoL(target, 0.0, 0.0, period, lookahead, gain):
                    raise RuntimeError("servoL refused: " + ur.state()["program_stop_reason"])
                if probe:
                    deadline = t_call + 0.5
                    while abs(rx.getActualTCPPose()[2] - z0) < 1e-7:
                        if time.perf_counter() > deadline:
                            break
                    else:
                        latencies.append(time.perf_counter() - t_call)
                ctrl.waitPeriod(t_start)
            after = ur.stats()
            ctrl.servoStop()
        finally:
            ctrl.stopScript()
            ctrl.disconnect()
            rx.disconnect()
    p = np.asarray(periods)
    return {
        "latency": latencies,
        "cycles": n,
        "late_cycles": int(np.count_nonzero(p > 1.5 * period)),
        "max_period_ms": float(p.max() * 1e3) if p.size else 0.0,
        "stale_reads": stale,
        "server_ticks": after["ticks"] - before["ticks"],
        "server_late_ticks": after["missed_cycles"] - before["missed_cycles"],
        "server_skipped_ticks": after["skipped_cycles"] - before["skipped_cycles"],
        "tick_compute_p50_ms": after["tick_compute_p50_s"] * 1e3,
        "tick_compute_p99_ms": after["tick_compute_p99_s"] * 1e3,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=60.0, metavar="S", help="loop length in s (default 60)")
    parser.add_argument("--rate", type=float, default=500.0, metavar="HZ", help="loop and stream rate (default 500)")
    parser.add_argument("--probe-interval", type=float, default=0.25, metavar="S",
                        help="time between latency probes in s (default 0.25)")
    parser.add_argument("--step", type=float, default=1.0, metavar="MM", help="probe step along z in mm (default 1)")
    parser.add_argument("--scenario", default=None, metavar="FILE", help="simulator scenario (default: default.yaml)")
    args = parser.parse_args(argv)
    try:
        import os

        load = os.getloadavg()
    except OSError:  # pragma: no cover
        load = (float("nan"),) * 3
    r = run(args.duration, args.rate, args.probe_interval, args.step, args.scenario)
    cores = __import__("os").cpu_count()
    print(f"loopback latency: ur_rtde 1.6.5 ↔ control fake-ur on 127.0.0.1, {args.duration:g} s at {args.rate:g} Hz "
          f"({cores} cores, load average {load[0]:.1f} at start)")
    print(f"  servoL call → pose update seen by RTDEReceiveInterface: {_percentiles(r['latency'])}")
    print(f"  client loop: {r['late_cycles']} late cycles of {r['cycles']} "
          f"({100.0 * r['late_cycles'] / max(r['cycles'], 1):.2f} %; period > 1.5× nominal), "
          f"longest period {r['max_period_ms']:.1f} ms; {r['stale_reads']} reads saw no new package")
    print(f"  stand-in: {r['server_late_ticks']} late ticks of {r['server_ticks']} "
          f"({100.0 * r['server_late_ticks'] / max(r['server_ticks'], 1):.2f} %), {r['server_skipped_ticks']} given up; "
          f"tick compute p50 {r['tick_compute_p50_ms']:.2f} ms, p99 {r['tick_compute_p99_ms']:.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
