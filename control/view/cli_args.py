"""The ``--view`` flags the CLIs share (``control run``, ``ident sweep``, ``ident excite``), and holding the page open
after the work is done (terminal I/O: waits for Enter)."""

from __future__ import annotations

import argparse
import sys
import time

from control import interrupts
from control.view import DEFAULT_PORT


def add_view_arguments(parser: argparse.ArgumentParser, what: str, switch: bool = True) -> None:
    """``--view`` (unless ``switch`` is false: the command is the view), ``--view-port``, ``--view-host``,
    ``--view-allow-remote``, ``--view-linger``."""
    g = parser.add_argument_group("3D view in the browser (optional extra: pip install -e '.[view]')")
    if switch:
        g.add_argument("--view", action="store_true", help=f"serve a 3D view of {what} on http://127.0.0.1:PORT")
    g.add_argument("--view-port", type=int, default=DEFAULT_PORT, metavar="PORT",
                   help=f"port of the view (the next free one if taken) [{DEFAULT_PORT}]")
    g.add_argument("--view-host", default="127.0.0.1", metavar="ADDR",
                   help="address the view binds [127.0.0.1]; anything but loopback needs --view-allow-remote")
    g.add_argument("--view-allow-remote", action="store_true",
                   help="allow a non-loopback --view-host (anyone on that network can watch)")
    if switch:
        g.add_argument("--view-wait", type=float, default=0.0, metavar="S",
                       help="wait up to S s for a browser to open the page before anything moves [0]")
    g.add_argument("--view-linger", type=float, default=None, metavar="S",
                   help="keep the page up this long after the end, s [until Enter or Ctrl-C on a terminal, else 0]"
                   if switch else "serve this long, s [until Ctrl-C]")


def check_view_arguments(args: argparse.Namespace) -> None:
    """Before anything connects or moves: viser importable, address allowed, port and linger in range."""
    from control.errors import ViewUnavailable
    from control.view import require_viser
    from control.view.server import check_view_address

    require_viser()
    check_view_address(args.view_host, args.view_allow_remote)
    if not 1 <= args.view_port <= 65535:
        raise ViewUnavailable(f"--view-port must be between 1 and 65535, got {args.view_port}")
    if not getattr(args, "view_wait", 0.0) >= 0.0:
        raise ViewUnavailable(f"--view-wait must be ≥ 0 s, got {args.view_wait:g}")
    if args.view_linger is not None and not args.view_linger >= 0.0:
        raise ViewUnavailable(f"--view-linger must be ≥ 0 s, got {args.view_linger:g}")


def hold_page(linger_s: float | None, url: str) -> None:
    """Keep the page up after the end: ``linger_s`` seconds, or (``None``) until Enter / Ctrl-C on a terminal."""
    if linger_s is None:
        if not sys.stdin.isatty():
            return
        print(f"view: {url} stays up; press Enter or Ctrl-C to close it", file=sys.stderr)
        try:
            input()
        except (EOFError, KeyboardInterrupt):
            interrupts.acknowledge()  # Enter or Ctrl-C is how the lingering page ends
        return
    try:
        time.sleep(linger_s)
    except KeyboardInterrupt:
        interrupts.acknowledge()

