"""A helper process of ``control run``: a fresh interpreter running ``python -m MODULE FD``, talking to its parent
over a socket pair, with Ctrl-C kept from it. Process I/O only (stdlib); no math.

Why a fresh interpreter: not a fork of a process that holds a robot connection (and threads), and not
multiprocessing's spawn, which would import the caller's main script again. The child inherits a blocked SIGINT
(kept across exec): a Ctrl-C meant for the run never reaches it (the parent stops it), and one that arrives while
the child is started is delivered to the parent once unblocked. The child should exit when its end of the socket
reports EOF (the parent is gone), so it cannot outlive a killed run.

Used by the live view (:mod:`control.view.live_process`) and the online identification
(:mod:`control.online.process`).
"""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import threading
from multiprocessing.connection import Connection


def start_child(module: str, pass_fds: tuple[int, ...] = ()) -> tuple[subprocess.Popen[bytes], Connection]:
    """Start ``python -m module FD`` (FD: the child's end of the socket pair, also passed ``pass_fds``); returns
    the process and the parent's end."""
    parent_sock, child_sock = socket.socketpair()
    in_main = threading.current_thread() is threading.main_thread()
    if in_main:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        proc = subprocess.Popen([sys.executable, "-m", module, str(child_sock.fileno())],
                                pass_fds=(child_sock.fileno(), *pass_fds), stdin=subprocess.DEVNULL)
    finally:
        if in_main:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        child_sock.close()
    return proc, Connection(parent_sock.detach())
