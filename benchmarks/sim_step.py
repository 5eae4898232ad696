"""Simulator step cost and real-time factor.

Runs the default scenario through :class:`control.robot.sim.backend.SimRobot` the way ``ident sweep`` and ``control run``
do: every control period one ``state()`` read, one ``servoL`` of a moving target (a 0.5 Hz, 100 mm sinusoid along X,
as in the paper's sweeps), then ``wait_period`` (1 engine tick of 2 ms at 500 Hz, 4 at 125 Hz). Prints µs per 2 ms
engine tick (including the servoL at 500 Hz), µs per control period, and the real-time factor
(simulated time / wall time; goal ≥ 20× at 500 Hz on the kinematic engine, ≥ 10× on ``engine: mujoco``, the
dynamic arm). The machine may be shared: the best of ``--repeats`` runs is reported next to the median.

    python benchmarks/sim_step.py [--seconds 4] [--repeats 5] [--engine kinematic|mujoco|both]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time

import numpy as np

from control.robot.sim.backend import SimRobot
from control.config import load_scenario


def run_once(rate_hz: float, seconds: float, engine: str = "kinematic") -> tuple[float, float, float]:
    """Wall time (s), CPU time of this process (s) and simulated time covered (s) of ``seconds`` of simulated
    servoing at ``rate_hz`` on the default scenario run on ``engine``."""
    robot = make_robot(rate_hz, engine)
    start = robot.state().tcp_pose.copy()
    sim_t0 = robot.state().timestamp
    wall0, cpu0 = time.perf_counter(), time.process_time()
    servo_periods(robot, start, 0, int(round(seconds * rate_hz)))
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return wall, cpu, robot.state().timestamp - sim_t0


def make_robot(rate_hz: float, engine: str) -> SimRobot:
    """The default scenario on ``engine``, served at ``rate_hz``, with no payload configured."""
    robot = SimRobot(dataclasses.replace(load_scenario(), engine=engine), rate_hz=rate_hz)
    robot.set_payload(0.0, [0.0, 0.0, 0.0])
    return robot


def servo_periods(robot: SimRobot, start: np.ndarray, k0: int, n: int) -> None:
    """Control periods ``k0 … k0 + n − 1``: read the state, stream the sinusoid's servoL target (from ``start``),
    wait the period."""
    dt = 1.0 / robot.rate_hz
    target = start.copy()
    for k in range(k0, k0 + n):
        t0 = robot.init_period()
        robot.state()
        t = k * dt
        target[0] = start[0] + 0.1 * math.sin(2.0 * math.pi * 0.5 * t) * min(1.0, t / 1.0)
        if not robot.servo_l(target, 0.0, 0.0, dt, 0.05, 500.0):
            raise SystemExit(f"servoL refused at t = {t:.3f} s: {robot.sim.stop_reason}")
        robot.wait_period(t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per run (s)")
    parser.add_argument("--repeats", type=int, default=5, help="runs per rate; best and median are printed")
    parser.add_argument("--engine", choices=("kinematic", "mujoco", "both"), default="both",
                        help="simulator engine(s) to time (default both)")
    args = parser.parse_args()
    engines = ("kinematic", "mujoco") if args.engine == "both" else (args.engine,)
    for engine in engines:
        run_once(500.0, 0.2, engine)  # warm-up: imports, pinocchio data, first noise block, MuJoCo model
    print(f"simulator step cost, {args.seconds:g} s simulated per run, {args.repeats} runs; best / median of wall "
          f"time, and of CPU time (what the run costs when the shared machine's other load is set aside)")
    for engine, rate in ((e, r) for e in engines for r in (500.0, 125.0)):
        walls, cpus = [], []
        for _ in range(args.repeats):
            wall, cpu, sim_s = run_once(rate, args.seconds, engine)
            walls.append(wall)
            cpus.append(cpu)
        ticks = sim_s / 0.002
        periods = sim_s * rate
        for label, xs in (("wall", walls), ("cpu ", cpus)):
            best, med = min(xs), statistics.median(xs)
            print(f"{engine:9s} {rate:5.0f} Hz control, {label}: {best / ticks * 1e6:6.1f} / {med / ticks * 1e6:6.1f} µs per 2 ms "
                  f"tick, {best / periods * 1e6:6.1f} / {med / periods * 1e6:6.1f} µs per period "
                  f"(state + servoL + wait), real-time factor {sim_s / best:5.1f}× / {sim_s / med:5.1f}×")


if __name__ == "__main__":
    main()
