"""The live view against the real loop: a browser that connects and never reads does not slow or block the loop
(the loop only writes into the drop-oldest shared ring); the replay's Simulation B path against the closed form."""

from __future__ import annotations

import base64
import os
import socket
from pathlib import Path

import numpy as np
import pytest

from browser import free_port


def _sim_run(path: Path | None, duration: float, monitor=None):
    from configs import SCENARIO_DIR
    from control.robot.sim.backend import SimRobot
    from control.config import load_mockup, load_robot_limits, load_scenario
    from control.runner import RunOptions, run_session

    opts = RunOptions(load_mockup(), load_robot_limits(), 125.0, duration, path, status=False, monitor=monitor)
    return run_session(SimRobot(load_scenario(SCENARIO_DIR / "push_x.yaml"), rate_hz=125.0), opts)


def _stalled_client(port: int) -> socket.socket:
    """A websocket client that completes viser's handshake and then never reads a byte."""
    s = socket.create_connection(("127.0.0.1", port))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
               "Sec-WebSocket-Protocol: viser-v1.1.1\r\n\r\n").encode())
    return s


def test_loop_never_blocks_on_a_client_that_never_reads() -> None:
    from control.config import load_mockup, load_robot_limits
    from control.view.live_process import open_live_view

    limits = load_robot_limits()
    live = open_live_view(load_mockup().payload, limits.workspace_min, limits.workspace_max, "127.0.0.1",
                          free_port(), False)
    stalled = _stalled_client(live.port)
    try:
        result = _sim_run(None, 8.0, monitor=live.feed.put)
        live.feed.finish(result.reason)
        live.close()
        status = live.status()
    finally:
        stalled.close()
        live.stop()
    assert result.exit_code == 0, result.reason
    assert result.steps == 1000
    assert live.feed.published == result.steps  # every period went into the feed, none waited for the reader
    assert status is not None
    drawn, stop_text, _clients, read = status
    assert drawn > 0 and stop_text == result.reason  # the view's process drew, and shows why the run ended
    assert read == result.steps  # and it read the ring up to the last period (1000 < the run's 8 s, no lap lost)


def test_replay_sim_b_path_is_the_closed_form_coast(tmp_path: Path) -> None:
    from control.analysis.report import run_validation
    from control.view.replay import build_track

    path = tmp_path / "run.csv"
    assert _sim_run(path, 8.0).exit_code == 0
    loaded, result = run_validation(path)
    track = build_track(loaded.log, result)
    assert [iv.kind for iv in track.intervals].count("coast") == 1
    assert [iv.kind for iv in track.intervals].count("push") == 1
    pred = track.predictions[0]
    p = result.params
    dt = 1.0 / p.rate_hz
    s = pred.start_row
    v0 = loaded.log.vector("actual_TCP_speed", 6)[s, :3]
    q = p.translational_decay * (1.0 - p.translational_damping * dt / loaded.payload.mass)
    k = np.arange(len(pred.sim_b_path))[:, None]
    # p_k = p_0 + dt Σ_{j=1..k} v0 q^j
    closed = pred.robot_path[0] + dt * v0 * q * (1.0 - q**k) / (1.0 - q)
    np.testing.assert_allclose(pred.sim_b_path, closed, atol=1e-9)
    # the emulation is faithful: the robot's coast ends within 10 % of its length from the prediction
    travelled = np.linalg.norm(pred.robot_path[-1] - pred.robot_path[0])
    assert travelled > 0.2
    assert np.linalg.norm(pred.robot_path[-1] - pred.sim_b_path[-1]) < 0.1 * travelled
