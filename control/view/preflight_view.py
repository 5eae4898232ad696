"""``ident sweep --view`` / ``ident excite --view``: the trajectories about to run, in the browser, before anything
moves (network I/O: serves the page; terminal I/O: waits for Enter when asked to confirm).

Each trajectory's whole flange path (coloured by speed), the arm scrubbable along the first one (time slider),
the preflight verdict and the closest approach to each limit (:mod:`control.view.preview`).
"""

from __future__ import annotations

import sys
import time
from typing import Sequence

from control.config import DEFAULT_MOCKUP, load_mockup
from control.view.player import ReplayPlayer
from control.view.preview import approach_table, closest_approaches, preview_track
from control.view.server import ViewServer
from trajectories.limits import RobotLimits
from trajectories.preflight import PreflightReport


def show_preflight(labelled: Sequence[tuple[str, PreflightReport]], limits: RobotLimits, host: str, port: int,
                   allow_remote: bool) -> tuple[ViewServer, ReplayPlayer]:
    """Serve the preview of ``labelled`` (name, passed preflight) trajectories; the caller stops the server."""
    payload = load_mockup(DEFAULT_MOCKUP).payload  # the mock-up the sweeps identify, as last fitted
    view = ViewServer(payload, limits.workspace_min, limits.workspace_max, host=host, port=port,
                      allow_remote=allow_remote, title="preflight")
    first_label, first = labelled[0]
    player = ReplayPlayer(view, preview_track(first), f"{first_label} (slider) — preflight passed")
    for i, (label, report) in enumerate(labelled):
        if i:
            track = preview_track(report)
            view.show_path(track.tcp_pose[:, :3], track.speed, name=f"/path{i + 1}")
        view.gui.add_markdown(f"**{label}: preflight passed** — {len(report.time)} samples at "
                              f"{report.rate_hz:g} Hz, {report.time[-1] - report.time[0]:.2f} s\n\n"
                              + approach_table(closest_approaches(report, limits)))
    return view, player


def confirm_start(url: str, linger_s: float | None, what: str) -> None:
    """Before moving: on a terminal wait for Enter (Ctrl-C raises KeyboardInterrupt: nothing moves); otherwise
    wait ``linger_s`` seconds (0 by default)."""
    if linger_s is None and sys.stdin.isatty():
        print(f"view: {url}; press Enter to {what}, Ctrl-C to cancel", file=sys.stderr, flush=True)
        try:
            input()
        except EOFError:
            pass
        return
    time.sleep(linger_s or 0.0)
