"""``control view LOG``: replay a controller or sweep log in the browser, with a time slider."""

from __future__ import annotations

import argparse
import sys
from typing import Any

HELP = """\
Replay a log in the browser (3D view, viser; optional extra: pip install -e '.[view]'): the UR10e from the log's
joints, the mock-up at its CoM on the actual flange pose, the workspace box, the commanded path coloured by speed,
a time slider with play / pause and 0.25–4× speed. A `control run` log also shows the coasts and pushes found by
`control validate` and Simulation B's predicted path beside the robot's coast (yellow against black).
Any `control run`, `ident sweep` or `ident excite` log works (it needs actual_q and actual_TCP_pose).
Serves on http://127.0.0.1:PORT until Ctrl-C."""


def add_parser(subparsers: Any) -> None:
    from control.view.cli_args import add_view_arguments

    p = subparsers.add_parser("view", help="replay a log in the browser with a time slider (optional extra view)",
                              description=HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", metavar="LOG", help="a CSV log (its .meta.yaml beside it)")
    p.add_argument("--limits", default=None, metavar="FILE",
                   help="robot limits for the workspace box [the sidecar's, else configs/robot.yaml]")
    add_view_arguments(p, "the log", switch=False)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from control.view.cli_args import check_view_arguments

    check_view_arguments(args)
    from control.config import DEFAULT_ROBOT, load_robot_limits
    from control.analysis.report import load, run_validation
    from control.view.player import ReplayPlayer, serve_forever
    from control.view.replay import build_track
    from control.view.server import ViewServer

    loaded = load(args.log)
    result = run_validation(args.log)[1] if track_is_controller(loaded.log) else None
    track = build_track(loaded.log, result)
    meta = loaded.log.meta or {}
    limits = load_robot_limits(args.limits or DEFAULT_ROBOT)
    ws = meta.get("workspace") if args.limits is None else None
    lo, hi = (ws["min"], ws["max"]) if isinstance(ws, dict) else (limits.workspace_min, limits.workspace_max)
    view = ViewServer(loaded.payload, lo, hi, host=args.view_host, port=args.view_port,
                      allow_remote=args.view_allow_remote, title=f"control view {args.log}")
    player = ReplayPlayer(view, track, str(args.log))
    print(f"control view: {args.log} ({track.kind} log, {track.duration_s:.2f} s, {len(track.intervals)} coasts "
          f"and pushes marked) on {view.url}; Ctrl-C stops", file=sys.stderr, flush=True)
    try:
        serve_forever(args.view_linger)
    finally:
        player.close()
        view.stop()
    return 0


def track_is_controller(log: Any) -> bool:
    """A `control run` log (validation applies) rather than a sweep's."""
    return bool(log.has("force_counter") and log.has("model_pose"))
