"""The live 3D view of ``control run --view`` and the log replay of ``control view LOG``, in the browser (viser).

Layout: :mod:`control.view.scene` (the geometry drawn, pure), :mod:`control.view.feed` (the loop's bounded
drop-oldest hand-off, pure), :mod:`control.view.replay` (a log's rows, coasts, pushes and Simulation B, pure),
:mod:`control.view.server` (the viser server and its scene, the only module that imports viser),
:mod:`control.view.live` (what ``control run --view`` draws), :mod:`control.view.live_process` (the view in its
own process, fed at ~30 Hz from the loop's drop-oldest queue),
:mod:`control.view.preview` (the trajectory preview of ``ident sweep --view``).

viser is the optional extra ``[view]``: :func:`require_viser` is called before anything connects or moves, so a
``--view`` without it is one line and exit 2.
"""

from __future__ import annotations

import importlib.util

DEFAULT_PORT = 8080
"""Port of the browser view (the next free one is taken when it is busy)."""
INSTALL_HINT = "--view needs the optional extra `view` (viser): pip install -e '.[view]'"


def require_viser() -> None:
    """Raise :class:`control.errors.ViewUnavailable` (one line: how to install it) when viser cannot be imported."""
    from control.errors import ViewUnavailable

    try:
        found = importlib.util.find_spec("viser") is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise ViewUnavailable(INSTALL_HINT)
    try:
        import viser  # noqa: F401
    except ImportError as exc:
        raise ViewUnavailable(f"{INSTALL_HINT} (importing viser failed: {exc})") from None
