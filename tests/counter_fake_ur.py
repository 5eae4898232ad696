"""A ``control fake-ur`` whose published state is one counter: every field of tick n holds n (time n · 2 ms).

Run as a script (``python tests/counter_fake_ur.py HOST``) by ``tests/test_loopback.py``: a client that mixes two
packages in one read sees two different numbers. Prints ``control fake-ur``'s ready line; SIGTERM stops it.
"""

from __future__ import annotations

import signal
import sys
import threading
from typing import Any

import numpy as np

from control.robot.fake_ur.harness import READY_LINE
from control.config import load_scenario
from control.robot.fake_ur.server import FakeUR
from control.robot.sim.engine import SimSnapshot, SimulatedUR10e


class CounterSim(SimulatedUR10e):
    """The simulator (commands, safety, program state) with every published reading replaced by its tick count."""

    @property
    def snapshot(self) -> SimSnapshot:
        n = float(round(self.time / self.tick_s))
        v = np.full(6, n)
        return SimSnapshot(time=self.time, q=v, qd=v, qdd=v, tcp_pose=v, tcp_speed=v, tcp_acceleration=v,
                           target_tcp_pose=v, tcp_force=v, ft_raw_wrench=v, true_external_wrench=v,
                           protective_stopped=False, emergency_stopped=False, target_q=v, target_qd=v)


def main(host: str) -> int:
    server = FakeUR(sim=CounterSim(load_scenario()), host=host, log=lambda msg: None)
    server.start()
    done = threading.Event()

    def stop(signum: int, frame: Any) -> None:
        done.set()

    signal.signal(signal.SIGTERM, stop)
    print(f"{READY_LINE} on {host} (counter)", flush=True)
    done.wait()
    server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
