"""Closed-loop real-time factor of ``control run`` on the simulator (unpaced): simulated seconds per wall second.

The whole loop is measured: simulator ticks (2 ms each), state reads, controller step, workspace check, servo_l
(the simulator's IK), the CSV row and its flush. A factor above 1 means the loop could run in real time on this
machine with margin; the per-period wall time is the budget left for a real robot's network round trip.

    python benchmarks/closed_loop.py [--duration S] [--scenario FILE] [--no-log] [--view]

``--view`` runs every rate twice, without and with the live 3D view (``control run --view``: the loop appends to
the view's drop-oldest feed, a 30 Hz forwarder sends the newest samples to the view's own process, which draws
into a viser server with a client that never reads), and prints
the controller step's compute time and the loop's wall period (median, p99, p99.9) of both.
"""

from __future__ import annotations

import argparse
import base64
import dataclasses
import os
import socket
import tempfile
import time
from pathlib import Path

import numpy as np

from configs import SCENARIO_DIR
from control.robot.sim.backend import SimRobot
from control.config import load_mockup, load_robot_limits, load_scenario
from control.runner import RunOptions, run_session


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=10.0, help="loop time after the calibration, s [10]")
    ap.add_argument("--scenario", type=Path, default=SCENARIO_DIR / "push_x.yaml")
    ap.add_argument("--no-log", action="store_true", help="leave out the CSV log")
    ap.add_argument("--no-push", action="store_true", help="leave out the scenario's pushes (the arm holds still)")
    ap.add_argument("--view", action="store_true", help="compare the loop's timing with the live view off and on")
    args = ap.parse_args()
    cfg, limits, sc = load_mockup(), load_robot_limits(), load_scenario(args.scenario)
    if args.no_push:
        sc = dataclasses.replace(sc, pushes=())
    print(f"closed loop on the simulator, scenario {sc.name}, {args.duration:g} s after the bias calibration:")
    if args.view:
        compare_view(cfg, limits, sc, args)
        return
    for rate in (125.0, 500.0):
        with tempfile.TemporaryDirectory() as tmp:
            log = None if args.no_log else Path(tmp) / "bench.csv"
            robot = SimRobot(sc, rate_hz=rate)
            opts = RunOptions(cfg, limits, rate, args.duration, log, status=False)
            t0 = time.perf_counter()
            marks: dict[str, float] = {}

            def on_step(k: int, st, r) -> None:
                if k == 0:
                    marks["loop"] = time.perf_counter()
                    marks["sim0"] = st.timestamp

            result = run_session(robot, opts, on_step=on_step)
            t1 = time.perf_counter()
            sim_loop = robot.sim.time - marks.get("sim0", robot.sim.time)
            wall_loop = t1 - marks.get("loop", t1)
            rtf = sim_loop / wall_loop if wall_loop > 0 else float("nan")
            per = wall_loop / max(result.steps, 1) * 1e6
            print(f"  {rate:5.0f} Hz: {result.steps} steps, real-time factor {rtf:5.1f}× "
                  f"({per:6.0f} µs wall per {1e6 / rate:.0f} µs period; compute median "
                  f"{result.summary.get('compute_median_us', float('nan')):.0f} µs); whole run incl. calibration "
                  f"{t1 - t0:.2f} s wall; stop: {result.code}")


def _stalled_client(port: int) -> socket.socket:
    """A browser stand-in that completes the websocket handshake and never reads."""
    s = socket.create_connection(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
               "Sec-WebSocket-Protocol: viser-v1.1.1\r\n\r\n").encode())
    return s


def _timing(rate: float, cfg, limits, sc, duration: float, log: Path | None, view: bool) -> tuple[np.ndarray, ...]:
    """(compute_s, wall period_s) per step of one unpaced run, the view on or off."""
    from control.view.live_process import open_live_view

    live = stalled = None
    if view:
        live = open_live_view(cfg.payload, limits.workspace_min, limits.workspace_max, "127.0.0.1", 0, False)
        stalled = _stalled_client(live.port)
    walls: list[float] = []
    computes: list[float] = []

    def monitor(item) -> None:
        walls.append(time.perf_counter())
        computes.append(item[4])
        if live is not None:
            live.feed.put(item)

    try:
        opts = RunOptions(cfg, limits, rate, duration, log, status=False, monitor=monitor)
        result = run_session(SimRobot(sc, rate_hz=rate), opts)
    finally:
        if live is not None:
            live.close()
            stalled.close()
            live.stop()
    assert result.exit_code == 0, result.reason
    return np.array(computes), np.diff(np.array(walls))


def compare_view(cfg, limits, sc, args) -> None:
    """Step compute and loop period, view off against view on, at 125 and 500 Hz."""
    def q(x: np.ndarray) -> str:
        p = np.percentile(x, [50, 99, 99.9]) * 1e6
        return f"median {p[0]:6.0f}  p99 {p[1]:6.0f}  p99.9 {p[2]:6.0f} µs"

    for rate in (125.0, 500.0):
        rows = {}
        for view in (False, True):
            with tempfile.TemporaryDirectory() as tmp:
                log = None if args.no_log else Path(tmp) / "bench.csv"
                rows[view] = _timing(rate, cfg, limits, sc, args.duration, log, view)
        for name, k in (("step compute", 0), ("loop period ", 1)):
            off, on = rows[False][k], rows[True][k]
            ratio = np.percentile(on, 99.9) / np.percentile(off, 99.9)
            print(f"  {rate:5.0f} Hz {name}: view off {q(off)} | view on {q(on)} | p99.9 on/off {ratio:.2f}")


if __name__ == "__main__":
    main()
