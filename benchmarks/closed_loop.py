"""Closed-loop real-time factor of ``control run`` on the simulator (unpaced): simulated seconds per wall second.

The whole loop is measured: simulator ticks (2 ms each), state reads, controller step, workspace check, servo_l
(the simulator's IK), the CSV row and its flush. A factor above 1 means the loop could run in real time on this
machine with margin; the per-period wall time is the budget left for a real robot's network round trip.

    python benchmarks/closed_loop.py [--duration S] [--scenario FILE] [--no-log] [--view | --online]

``--view`` runs every rate twice, paced by the wall clock as ``control run --view`` is, without and with the live
3D view (the loop writes each period into the view's shared-memory ring; the view's own process draws into a viser
server), and prints the controller step's compute time and the loop's wall period (median, p99, p99.9) of both.
The page is drawn by a headless Chromium (Debian's ``/usr/bin/chromium``, driven by playwright), which renders
WebGL in software and so takes what CPU it can get, as a browser on the same 2-core machine does; without it, a
websocket client that never reads stands in (said in the output).

``--online`` does the same for ``controller.online_identification``, paced by the wall clock as on a
robot (the simulator with ``realtime``: the estimator runs in its own process, fed by a shared-memory ring), on
``grasp_x.yaml`` by default (a push, a 2 kg part at 9 s, the switch to the new body, a push): the loop's own cost
per period (state read to log row) off and on, back to back, and the on − off difference at p99.9 against the
issue's budget, 20 % of a 500 Hz period (0.4 ms).
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import dataclasses
import os
import socket
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

from configs import SCENARIO_DIR
from control.robot.sim.backend import SimRobot
from control.config import load_mockup, load_robot_limits, load_scenario
from control.runner import RunOptions, run_session

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from browser import CHROMIUM, browser_page  # noqa: E402  (the browser tests' Chromium: the page the test draws)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=None,
                    help="loop time after the calibration, s [10; 16 with --online]")
    ap.add_argument("--scenario", type=Path, default=None,
                    help="scenario file [push_x.yaml; grasp_x.yaml with --online]")
    ap.add_argument("--no-log", action="store_true", help="leave out the CSV log")
    ap.add_argument("--no-push", action="store_true", help="leave out the scenario's pushes (the arm holds still)")
    ap.add_argument("--view", action="store_true", help="compare the loop's timing with the live view off and on")
    ap.add_argument("--repeats", type=int, default=1, help="off/on pairs per rate, alternating, pooled [1]")
    ap.add_argument("--online", action="store_true",
                    help="compare the paced loop's timing with online identification off and on (grasp_x.yaml unless "
                         "--scenario; --duration default 16)")
    args = ap.parse_args()
    if args.scenario is None:
        args.scenario = SCENARIO_DIR / ("grasp_x.yaml" if args.online else "push_x.yaml")
    if args.duration is None:
        args.duration = 16.0 if args.online else 10.0
    cfg, limits, sc = load_mockup(), load_robot_limits(), load_scenario(args.scenario)
    if args.no_push:
        sc = dataclasses.replace(sc, pushes=())
    print(f"closed loop on the simulator, scenario {sc.name}, {args.duration:g} s after the bias calibration:")
    if args.view or args.online:
        compare(cfg, limits, sc, args, "online" if args.online else "view")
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


def _browser(url: str) -> contextlib.ExitStack:
    """A headless Chromium drawing ``url`` until the returned stack is closed."""
    stack = contextlib.ExitStack()
    stack.enter_context(browser_page(url, timeout_s=120.0))
    return stack


def _stalled_client(port: int) -> socket.socket:
    """A browser stand-in that completes the websocket handshake and never reads."""
    s = socket.create_connection(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
               "Sec-WebSocket-Protocol: viser-v1.1.1\r\n\r\n").encode())
    return s


def _timing(rate: float, cfg, limits, sc, duration: float, log: Path | None, view: bool | None = None,
            online: bool | None = None) -> tuple[np.ndarray, ...]:
    """(compute_s, wall period_s, the loop thread's CPU time per period_s; the online identification's own time
    per period_s) per step of one run, paced by the wall clock: the view on or off, or online identification on or
    off (both None: unpaced, neither)."""
    from control.view.live_process import open_live_view

    paced = online is not None or view is not None
    live = client = None
    if view:
        live = open_live_view(cfg.payload, limits.workspace_min, limits.workspace_max, "127.0.0.1", 0, False)
        client = _browser(live.url) if Path(CHROMIUM).exists() else _stalled_client(live.port)
        if not live.wait_for_browser(120.0) and isinstance(client, contextlib.ExitStack):
            raise SystemExit("closed_loop: the headless Chromium did not draw the view within 120 s")
    walls: list[float] = []
    computes: list[float] = []
    cpus: list[float] = []
    own: list[tuple[float, float]] = []  # the online identification's own wall and CPU time per period
    restore = _time_online(own) if online is not None else None

    def monitor(item) -> None:
        walls.append(time.perf_counter())
        cpus.append(time.thread_time())  # the loop thread's CPU time: what other processes' load does not add
        computes.append(item[4])
        if live is not None:
            live.feed.put(item)

    try:
        if online:
            cfg = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, online_identification=True))
        opts = RunOptions(cfg, limits, rate, duration, log, status=False, monitor=monitor)
        result = run_session(SimRobot(sc, rate_hz=rate, realtime=paced), opts)
    finally:
        if restore is not None:
            restore()
        if live is not None:
            live.close()
            client.close()
            live.stop()
    # grasp_x without online identification ends on the workspace floor (the part's weight reads as a push), and a
    # loaded machine can stop a paced run on its overrun budget: the periods until then are still the loop's cost.
    assert result.code in ("duration", "workspace", "overruns"), result.reason
    if result.code != "duration":
        print(f"    ({rate:g} Hz, {'on' if view or online else 'off'}: stopped after {len(walls)} periods: "
              f"{result.reason})")
    return np.array(computes), np.diff(np.array(walls)), np.diff(np.array(cpus)), np.array(own).reshape(-1, 2)


def _time_online(own: list[tuple[float, float]]) -> Callable[[], None]:
    """Time :meth:`OnlineIdentification.feed` + :meth:`~OnlineIdentification.take` (the loop calls them once each per
    period, in that order) into ``own`` (wall s, thread CPU s); returns what undoes it."""
    from control.online.identification import OnlineIdentification as Online

    feed, take = Online.feed, Online.take
    clock, cpu = time.perf_counter, time.thread_time
    start: list[float] = [0.0, 0.0]

    def timed_feed(self, *a, **k):  # type: ignore[no-untyped-def]
        start[0], start[1] = clock(), cpu()
        feed(self, *a, **k)

    def timed_take(self, *a, **k):  # type: ignore[no-untyped-def]
        out = take(self, *a, **k)
        own.append((clock() - start[0], cpu() - start[1]))
        return out

    Online.feed, Online.take = timed_feed, timed_take  # type: ignore[method-assign]

    def restore() -> None:
        Online.feed, Online.take = feed, take  # type: ignore[method-assign]
    return restore


def compare(cfg, limits, sc, args, what: str) -> None:
    """Step compute and loop period, ``what`` (view or online) off against on, at 125 and 500 Hz."""
    def q(x: np.ndarray) -> str:
        p = np.percentile(x, [50, 99, 99.9]) * 1e6
        return f"median {p[0]:6.0f}  p99 {p[1]:6.0f}  p99.9 {p[2]:6.0f} µs"

    paced = what == "online"
    drawn_by = ("; the view drawn by headless Chromium" if Path(CHROMIUM).exists() else
                "; no Chromium here: a websocket client that never reads stands in") if what == "view" else ""
    print(f"  {what} off and on back to back, {args.repeats}× alternating, pooled; paced by the wall clock"
          f"{drawn_by}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for rate in (125.0, 500.0):
        rows: dict[bool, list[tuple[np.ndarray, ...]]] = {False: [], True: []}
        for _ in range(args.repeats):
            for on in (False, True):
                with tempfile.TemporaryDirectory() as tmp:
                    log = None if args.no_log else Path(tmp) / "bench.csv"
                    rows[on].append(_timing(rate, cfg, limits, sc, args.duration, log,
                                            view=None if paced else on, online=on if paced else None))
        for name, k in (("loop compute  ", 0), ("loop period   ", 1), ("CPU per period", 2)):
            off = np.concatenate([r[k] for r in rows[False]])
            on = np.concatenate([r[k] for r in rows[True]])
            p_off, p_on = np.percentile(off, 99.9), np.percentile(on, 99.9)
            extra = ""
            if paced and k != 1:
                budget = 0.2 / 500.0
                extra = (f" | p99.9 on − off {1e6 * (p_on - p_off):+5.0f} µs (budget {1e6 * budget:.0f} µs: "
                         f"{'met' if p_on - p_off <= budget else 'NOT met'})")
            print(f"  {rate:5.0f} Hz {name}: {what} off {q(off)} | {what} on {q(on)} | p99.9 on/off "
                  f"{p_on / p_off:.2f}{extra}")
        if paced:
            own = np.concatenate([r[3] for r in rows[True]])
            for name, k in (("wall", 0), ("CPU ", 1)):
                p999 = np.percentile(own[:, k], 99.9)
                print(f"  {rate:5.0f} Hz the estimator's own time in the loop (feed + take; its process does the "
                      f"rest), {name}: {q(own[:, k])}, max {1e6 * own[:, k].max():.0f} µs (budget 400 µs at p99.9: "
                      f"{'met' if p999 <= 4e-4 else 'NOT met'})")
    if paced:  # for contrast: the same estimator in the loop (what an unpaced run does)
        own = []
        restore = _time_online(own)
        try:
            ctrl = dataclasses.replace(cfg.controller, online_identification=True)
            opts = RunOptions(dataclasses.replace(cfg, controller=ctrl), limits, 500.0, args.duration, None,
                              status=False)
            run_session(SimRobot(sc, rate_hz=500.0), opts)
        finally:
            restore()
        own_a = np.array(own)[:, 0]
        print(f"    500 Hz, for contrast, the estimator in the loop (unpaced path), wall: {q(own_a)}, "
              f"max {1e6 * own_a.max():.0f} µs")


if __name__ == "__main__":
    main()
