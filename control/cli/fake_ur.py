"""``control fake-ur``: serve the simulated UR10e over RTDE on loopback, so the real ur_rtde client connects to it."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from typing import Any

from control.cli.common import positive_number
from control.exit_codes import EXIT_BAD_INPUT

_EPILOG = """\
ports (fixed by ur_rtde): 30004 RTDE, 29999 dashboard, 30003 script. One stand-in per address.

examples:
  control fake-ur                                  # default scenario on 127.0.0.1, 500 Hz
  control fake-ur --scenario configs/scenarios/push_x.yaml   # the push 6 s after the client connects
  ident sweep --robot 127.0.0.1 --axis x           # in another terminal: the real ur_rtde path

The dashboard also answers stand-in extensions, e.g. `echo "fakeur state" | nc 127.0.0.1 29999`
(state, truth, stats, freeze, thaw, drop [SECONDS], restore, protective_stop, unlock): see docs/how-it-works/fake-ur.md.
"""


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "fake-ur", help="serve the simulator as a UR controller over RTDE (loopback)",
        description=__doc__, epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", metavar="FILE", default=None,
                   help="simulator scenario YAML (default: configs/scenarios/default.yaml)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1); anything but loopback needs --allow-remote")
    p.add_argument("--rate", type=positive_number("--rate"), default=500.0, metavar="HZ",
                   help="controller rate in Hz (default 500, as a UR e-Series)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow binding a non-loopback address (anyone on that network could drive the robot)")
    p.add_argument("--duration", type=positive_number("--duration"), default=None, metavar="S",
                   help="stop after S seconds of wall-clock time (default: until Ctrl-C or SIGTERM)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--wait-for-client", dest="start_now", action="store_false", default=False,
                       help="hold the simulator at t = 0 until the first RTDE client starts its stream, so scenario "
                            "times (pushes, faults) count from the client's start as with the in-process simulator "
                            "(the default)")
    clock.add_argument("--start-now", dest="start_now", action="store_true",
                       help="start the simulator's clock at once: scenario times count from this command's start")
    p.add_argument("--no-realtime", action="store_true",
                   help="do not ask for SCHED_FIFO priority for the 500 Hz tick thread")
    p.add_argument("--verbose", action="store_true", help="log every connection and dashboard request")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from control.robot.fake_ur.harness import READY_LINE
    from control.config import load_scenario
    from control.robot.fake_ur.server import FakeUR, FakeURError

    scenario = load_scenario(args.scenario) if args.scenario else load_scenario()
    sys.setswitchinterval(0.0005)  # this process is the controller: hand the GIL to the tick thread quickly
    try:
        server = FakeUR(scenario, host=args.host, rate_hz=args.rate, allow_remote=args.allow_remote,
                        verbose=args.verbose, wait_for_client=not args.start_now,
                        realtime_priority=0 if args.no_realtime else 20)
        server.start()
    except FakeURError as exc:
        print(f"control fake-ur: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    done = threading.Event()

    def _stop(signum: int, _frame: Any) -> None:
        done.set()

    previous = {sig: signal.signal(sig, _stop) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        print(f"{READY_LINE} on {server.host} (scenario {scenario.name}, {server.rate_hz:g} Hz); Ctrl-C stops",
              flush=True)
        done.wait(args.duration)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        server.stop()
        st = server.stats
        print(f"fake-ur stopped: {st.ticks} ticks, {st.missed_cycles} late, {st.skipped_cycles} skipped, "
              f"{st.packets_sent} packets", flush=True)
    return 0
