"""The default backend: :class:`control.robot.interface.Robot` on the in-process simulated UR10e (:mod:`control.robot.sim.engine`).

Time is simulated time: :meth:`SimRobot.init_period` returns it and :meth:`SimRobot.wait_period` advances the engine
by one control period (``1/rate_hz`` s, in 2 ms engine ticks), plus any ``late_cycles`` delay of the scenario.
Unpaced (the default) a run goes as fast as the CPU allows; with ``realtime=True`` the simulated clock follows the
wall clock: each period waits for it, and a loop slower than its period finds the robot's clock moved on (the
timestamps jump, as on a robot). Deterministic for a given scenario seed and command sequence.
"""

from __future__ import annotations

import math
import time as _time
from typing import Any

from numpy.typing import ArrayLike

from control.config import Scenario
from control.robot.interface import Robot, RobotError, RobotState
from control.robot.sim.engine import SimulatedUR10e

_MOVE_TIMEOUT_S = 600.0  # simulated seconds a blocking move may take before it is declared stuck


class SimRobot(Robot):
    """Simulated UR10e with F/T sensor, mock-up, operator pushes and faults from ``scenario``.

    Args:
        scenario: the simulator scenario (``control.config.load_scenario``).
        rate_hz: the caller's control rate (Hz); one :meth:`wait_period` is ``1/rate_hz`` s of simulated time.
        realtime: also pace :meth:`wait_period` to the wall clock.
    """

    name = "sim"

    def __init__(self, scenario: Scenario, rate_hz: float = 500.0, realtime: bool = False) -> None:
        if not rate_hz > 0.0:
            raise RobotError(f"rate_hz must be > 0, got {rate_hz}")
        self.scenario = scenario
        self.rate_hz = float(rate_hz)
        self.realtime = bool(realtime)
        self.sim = SimulatedUR10e(scenario)
        # One period is 1/rate_hz of simulated time, in whole 2 ms engine ticks (500 Hz → 1, 125 Hz → 4). At a rate
        # that does not divide 500 Hz the periods alternate (200 Hz: 2 and 3 ticks) on an ideal schedule, so the
        # mean rate is right, as a loop paced by the controller's 2 ms clock sees it.
        # The schedule is counted in whole engine ticks, never in summed float seconds: period k of a schedule ends
        # at tick origin + ceil(k·P) with P = ticks per period (4.0 at 125 Hz, 2.5 at 200 Hz). A float deadline
        # summed period by period drifted by ~1e-12 s over 40 s, enough to turn a 4-tick period into 5.
        self._ticks_per_period = 1.0 / (self.rate_hz * self.sim.tick_s)
        self._origin = 0  # tick at which the current schedule started (shifted by late-cycle delays)
        self._periods = 0  # periods of the current schedule so far
        self._deadline: int | None = None  # tick at which the last period ended
        self._wall_t0: float | None = None
        self._sim_t0 = 0.0
        self._watchdog_period: float | None = None  # s; None = no watchdog
        self._watchdog_kicked = 0.0
        self.watchdog_expired = False

    # ---- motion (all refused once the watchdog has shut the control script down, as with ur_rtde)
    def servo_l(self, pose: ArrayLike, speed: float, acceleration: float, time: float, lookahead: float,
                gain: float) -> bool:
        self._watchdog_kicked = self.sim.time  # the command's register write feeds the watchdog, as on the robot
        return not self.watchdog_expired and self.sim.servo_l(pose, time, lookahead, gain)

    def servo_j(self, q: ArrayLike, speed: float, acceleration: float, time: float, lookahead: float,
                gain: float) -> bool:
        self._watchdog_kicked = self.sim.time
        return not self.watchdog_expired and self.sim.servo_j(q, time, lookahead, gain)

    def servo_stop(self, deceleration: float = 10.0) -> bool:
        return self.sim.servo_stop(deceleration)

    def move_l(self, pose: ArrayLike, speed: float = 0.25, acceleration: float = 1.2, asynchronous: bool = False) -> bool:
        if self.watchdog_expired or not self.sim.move_l(pose, speed, acceleration):
            return False
        return True if asynchronous else self._wait_motion()

    def move_j(self, q: ArrayLike, speed: float = 1.05, acceleration: float = 1.4, asynchronous: bool = False) -> bool:
        if self.watchdog_expired or not self.sim.move_j(q, speed, acceleration):
            return False
        return True if asynchronous else self._wait_motion()

    def _wait_motion(self) -> bool:
        """Tick until the move is over (paced when realtime); True unless it was aborted."""
        deadline = self.sim.time + _MOVE_TIMEOUT_S
        while not self.sim.motion_done:
            if self.sim.time > deadline:  # pragma: no cover - a profile always ends
                self.sim.servo_stop()
                raise RobotError(f"simulated move did not finish within {_MOVE_TIMEOUT_S:g} s")
            t0 = self.init_period()
            self._advance(1)
            self._pace(t0)
        return not self.sim.move_failed

    def set_payload(self, mass: float, cog: ArrayLike) -> bool:
        return self.sim.set_payload(mass, cog)

    def set_target_payload(self, mass: float, cog: ArrayLike, inertia: ArrayLike = (0.0, 0.0, 0.0)) -> bool:
        return self.sim.set_target_payload(mass, cog, inertia)

    def zero_ft_sensor(self) -> bool:
        return self.sim.zero_ft_sensor()

    def trigger_protective_stop(self) -> bool:
        return self.sim.trigger_protective_stop()

    def unlock_protective_stop(self) -> bool:
        return self.sim.unlock_protective_stop()

    # ---- pacing
    def init_period(self) -> float:
        """Start of a control cycle: the simulated time (s)."""
        if self.realtime:
            if self._wall_t0 is None:
                self._wall_t0, self._sim_t0 = _time.perf_counter(), self.sim.time
            else:
                # A stall between periods (a collection, a busy machine) shows in the next read, as on a robot
                # whose clock kept going, instead of as a jump one period later.
                self._catch_up()
        return self.sim.time

    def _tick_of(self, t: float) -> int:
        """The engine tick at simulated time ``t`` (the engine's time is exactly ticks · tick_s)."""
        return int(round(t / self.sim.tick_s))

    def wait_period(self, t_start: Any) -> None:
        """Tick until one control period (plus any late-cycle delay) has passed since ``t_start`` (sim s)."""
        t0 = float(t_start)
        start = self._tick_of(t0)
        # Continue the schedule while the loop keeps up; restart it after a gap (a blocking move, a pause).
        if self._deadline is None or start != self._deadline:
            self._origin, self._periods = start, 0
        delay = self.sim.late_cycle_delay()
        if delay > 0.0:  # a late cycle shifts the rest of the schedule, as a late controller cycle would
            self._origin += int(math.ceil(delay / self.sim.tick_s - 1e-9))
        self._periods += 1
        end = self._origin + int(math.ceil(self._periods * self._ticks_per_period - 1e-6))
        self._deadline = end
        self._advance(max(0, end - self._tick_of(self.sim.time)))
        self._pace(t0)

    def set_watchdog(self, min_frequency: float) -> bool:
        """ur_rtde ``setWatchdog``: unless kicked at least every ``1/min_frequency`` s (simulated), the control
        script shuts down: the robot decelerates to rest and motion commands return False."""
        if not min_frequency > 0.0:
            return False
        if self.realtime and self._wall_t0 is not None:
            self._catch_up()  # the clock ran on before the watchdog was armed; that time is not the client's gap
        self._watchdog_period = 1.0 / float(min_frequency)
        self._watchdog_kicked = self.sim.time
        return True

    def kick_watchdog(self) -> bool:
        self._watchdog_kicked = self.sim.time
        return not self.watchdog_expired

    def _advance(self, n: int) -> None:
        tick = self.sim.tick
        for _ in range(n):
            tick(False)  # readings computed when state() reads them: one tick in four at 125 Hz
        if self._watchdog_period is not None and not self.watchdog_expired \
                and self.sim.time - self._watchdog_kicked > self._watchdog_period + 1e-9:
            self.watchdog_expired = True
            self.sim.servo_stop(10.0)

    def _catch_up(self) -> None:
        """The robot's clock does not wait for a slow loop: advance to the wall clock, so timestamps jump as on a
        robot."""
        tick = self.sim.tick_s
        behind = (_time.perf_counter() - self._wall_t0) - (self.sim.time - self._sim_t0)
        if behind > tick:
            self._advance(int(behind / tick))

    def _pace(self, t_start: float) -> None:
        if not self.realtime:
            return
        if self._wall_t0 is None:
            self._wall_t0, self._sim_t0 = _time.perf_counter(), float(t_start)
        self._catch_up()
        delay = self._wall_t0 + (self.sim.time - self._sim_t0) - _time.perf_counter()
        if delay > 0.0:
            _time.sleep(delay)

    def advance(self, seconds: float) -> None:
        """Let ``seconds`` of simulated time pass (ticks; paced when realtime). For tests and settling."""
        n = int(round(seconds / self.sim.tick_s))
        t0 = self.init_period()
        self._advance(n)
        self._pace(t0)

    # ---- state
    def state(self) -> RobotState:
        s = self.sim.snapshot
        return RobotState(
            timestamp=s.time,
            tcp_pose=s.tcp_pose.copy(),
            tcp_speed=s.tcp_speed.copy(),
            tcp_force=s.tcp_force.copy(),
            ft_raw_wrench=s.ft_raw_wrench.copy(),
            target_tcp_pose=s.target_tcp_pose.copy(),
            q=s.q.copy(),
            qd=s.qd.copy(),
            protective_stopped=s.protective_stopped,
            emergency_stopped=s.emergency_stopped,
            connected=self.sim.connected,
            true_external_wrench=s.true_external_wrench.copy(),
        )

    def is_connected(self) -> bool:
        return self.sim.connected

    def is_protective_stopped(self) -> bool:
        return self.sim.protective_stopped

    def is_emergency_stopped(self) -> bool:
        return self.sim.emergency_stopped

    def get_safety_status_bits(self) -> int:
        return self.sim.safety_status_bits

    def get_safety_mode(self) -> int:
        return self.sim.safety_mode

    def get_robot_mode(self) -> int:
        return self.sim.robot_mode

    def get_runtime_state(self) -> int:
        return self.sim.runtime_state

    def describe(self) -> dict[str, Any]:
        sc = self.scenario
        return {
            "backend": "sim",
            "scenario": sc.name,
            "scenario_path": str(sc.path) if sc.path is not None else None,
            "seed": int(sc.seed),
            "tick_s": self.sim.tick_s,
            "rate_hz": self.rate_hz,
            "realtime": self.realtime,
        }

    def ground_truth(self) -> dict[str, Any]:
        return self.sim.ground_truth()

    def disconnect(self) -> None:
        """Nothing to release in-process (idempotent). The engine keeps its state for inspection."""
