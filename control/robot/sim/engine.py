"""A simulated UR10e with a wrist F/T sensor carrying a rigid mock-up: the engine behind the ``sim`` backend.

:class:`SimulatedUR10e` is advanced by :meth:`SimulatedUR10e.tick`, one step (default 2 ms) of the UR controller's
500 Hz loop. Commands (``servo_l``, ``move_l``, ``move_j``, ``set_payload``, ``zero_ft_sensor``, …) take effect at the
next tick. Everything is in SI units, world axes, torque about the TCP (``shared/docs/conventions.md``). The full
model (servo dynamics, sensor, pushes, faults) is written up in ``docs/simulator.md``; in short:

Joints (per joint i, every tick of length ``h``):

* servoL / servoJ: the IK solution of each streamed pose (nearest the previous one) is reached by the joint
  target ``c(t)`` linearly over the command's ``time`` (from where ``c`` was when it arrived; at least one tick),
  so a 125 Hz stream is a continuous target at 500 Hz, not a staircase. ``c`` is followed in two stages, as in the
  UR controller: a set-point ``q̈_s = ω²(c − q_s) − 2ω q̇_s`` with ``ω = 2/lookahead`` (critically damped: a target
  moving at constant speed is trailed by the lookahead time, 50 ms at the paper's 0.05 s; a real UR10e lags its
  servoj targets by about the lookahead time), ``|q̈_s| ≤ JOINT_ACCEL_MAX``; then the joints
  ``q̈ = K_p(q_s⁺ − q) + K_d(q̇_s⁺ − q̇)`` with ``K_p = gain`` (1/s²), ``K_d = 2√K_p``: velocity feed-forward, no
  acceleration feed-forward. Both accelerations of a tick depend only on the state at its start.
  ``target_TCP_pose`` is the set-point (as RTDE reports it), :attr:`commanded_pose` what was streamed.
* moveJ / moveL: a trapezoidal profile of the path parameter, executed exactly.
* servoStop / protective stop: every joint decelerates in proportion (straight line in joint space) at the
  given rate, so all joints reach rest together.
* Integration is exact for the tick's constant ``q̈``: ``q⁺ = q + h q̇ + ½h² q̈``, ``q̇⁺ = q̇ + h q̈``.
* A joint beyond its position range or faster than its speed limit triggers a protective stop.

Sensor (``{T}`` is the sensor frame, ``R`` its rotation in ``{W}``, ``B = blockdiag(R, R)``)::

    raw = sensor_wrench(true payload, R, a_o, ω, α, external) − k_drag·[v, 0]
          + B·(bias_T + drift_T(t) + noise_T + spike_T − offset_T)
    actual_TCP_force = raw − gravity_wrench(configured mass, configured CoM, R)

with ``a_o, α`` the flange's classical acceleration from ``(q, q̇, q̈)`` of the same instant (the end of the tick):
``q̈`` there is the mean of the constant accelerations of the ticks before and after it (the tick after is
determined by the state of the instant), which is exactly what a central second difference of the positions
gives, so pose, speed and wrench of one snapshot describe one instant of one motion at any read rate.
``zero_ft_sensor`` (and ``set_payload``) choose ``offset_T`` so that the noise-free ``actual_TCP_force`` is zero
at that instant.

Threading: one lock serialises ``tick`` and the commands; every tick publishes an immutable :class:`SimSnapshot`
with one reference assignment, so readers always see one consistent tick without the lock (only the first read
of a tick deferred with ``tick(publish=False)`` takes it, to evaluate that tick).
"""

from __future__ import annotations

import math
import threading
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from control.config import TICK_S, Fault, Push, Scenario
from control.robot.sim.arm import make_arm
from control.payload import InertialParams, external_wrench_at_tcp, gravity_wrench, sensor_wrench
from control.robot.sim.sensor_artefacts import SensorArtefacts, quantise, unit_pair
from trajectories.frames import GRAVITY
from trajectories.ur10e import IKError, UR10eModel

_GRAVITY_DIR = np.asarray(GRAVITY, dtype=float) / float(np.linalg.norm(GRAVITY))

JOINT_ACCEL_MAX = 20.0
"""Joint acceleration bound of the servo set-point (rad/s²)."""
PROTECTIVE_STOP_DECEL = 10.0
"""Joint deceleration after a protective stop or a lost connection (rad/s²)."""
PROTECTIVE_UNLOCK_WAIT_S = 5.0
"""A protective stop can be unlocked no sooner than this after it occurred (s), as on a UR e-Series."""
SERVO_IK_TOLERANCE = 1e-8
"""IK residual accepted for a servo target (m and rad): 10 nm, far below the UR10e's ±50 µm repeatability."""
SERVO_ACCEL_MAX = 40.0
"""Joint acceleration bound of the joint servo tracking the set-point (rad/s²)."""
_TIME_EPS = 1e-9  # s: scenario times are compared with this slack, so "0.3 s" means tick 150 despite rounding
_NOISE_BLOCK = 2048  # ticks of pre-drawn random numbers: one RNG call per 4 s of simulated time, not one per tick

# ur_rtde / RTDE numeric codes.
ROBOT_MODE_RUNNING = 7
SAFETY_MODE_NORMAL = 1
SAFETY_MODE_PROTECTIVE_STOP = 3
SAFETY_MODE_ROBOT_EMERGENCY_STOP = 7
RUNTIME_STATE_STOPPED = 1
RUNTIME_STATE_PLAYING = 2
_SAFETY_BIT_NORMAL = 0
_SAFETY_BIT_PROTECTIVE = 2
_SAFETY_BIT_EMERGENCY = 7


class SimSnapshot(NamedTuple):
    """Everything the robot reports for one tick (arrays are not shared with the engine; do not modify them).

    A NamedTuple rather than a frozen dataclass: built every 2 ms tick, and tuple construction is ~5× cheaper.
    """

    time: float  # s since the engine started
    q: NDArray[np.float64]  # rad
    qd: NDArray[np.float64]  # rad/s
    qdd: NDArray[np.float64]  # rad/s², at this instant (mean of the ticks before and after it; a move's exact q̈)
    tcp_pose: NDArray[np.float64]  # [x, y, z, rx, ry, rz]
    tcp_speed: NDArray[np.float64]  # [v, ω], world
    tcp_acceleration: NDArray[np.float64]  # [a_o, α], world, classical, at this instant (from q, q̇, q̈)
    target_tcp_pose: NDArray[np.float64]
    tcp_force: NDArray[np.float64]  # actual_TCP_force
    ft_raw_wrench: NDArray[np.float64]
    true_external_wrench: NDArray[np.float64]  # world axes, about the TCP
    protective_stopped: bool
    emergency_stopped: bool
    target_q: NDArray[np.float64] | None = None  # rad, the controller's joint set-point (= q outside servo mode)
    target_qd: NDArray[np.float64] | None = None  # rad/s


class _Profile:
    """Trapezoidal (or triangular) profile of a path parameter ``s`` from 0 to 1.

    ``s̈ = ±a`` on the ramps, ``ṡ = v`` on the cruise; ``v, a`` in 1/s and 1/s².
    """

    def __init__(self, v: float, a: float) -> None:
        v, a = max(v, 1e-9), max(a, 1e-9)
        if v * v / a > 1.0:  # triangular: the cruise speed is never reached
            v = math.sqrt(a)
        self.v, self.a = v, a
        self.t_ramp = v / a
        self.t_cruise = 1.0 / v - self.t_ramp
        self.duration = 2.0 * self.t_ramp + self.t_cruise

    def at(self, t: float) -> tuple[float, float, float]:
        """``(s, ṡ, s̈)`` at ``t`` s after the start."""
        v, a, tr = self.v, self.a, self.t_ramp
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        if t < tr:
            return 0.5 * a * t * t, a * t, a
        if t < tr + self.t_cruise:
            return 0.5 * a * tr * tr + v * (t - tr), v, 0.0
        if t < self.duration:
            r = self.duration - t
            return 1.0 - 0.5 * a * r * r, a * r, -a
        return 1.0, 0.0, 0.0


class SimulatedUR10e:
    """The simulated robot: joints, servo and move commands, F/T sensor, operator pushes and faults.

    Args:
        scenario: true payload, sensor model, pushes, faults and seed (``control.config.Scenario``).
        tick_s: length of one controller step (s); the UR runs 500 Hz, 2 ms.
    """

    def __init__(self, scenario: Scenario, tick_s: float = TICK_S) -> None:
        self.scenario = scenario
        self.tick_s = float(tick_s)
        self.kin = UR10eModel()
        self._pos_min = np.asarray(self.kin.limits.position_min, dtype=float)
        self._pos_max = np.asarray(self.kin.limits.position_max, dtype=float)
        self._speed_max = np.asarray(self.kin.limits.speed_max, dtype=float)
        self._pos_min_list = self._pos_min.tolist()
        self._pos_max_list = self._pos_max.tolist()
        self._speed_max_list = self._speed_max.tolist()
        self._lock = threading.RLock()
        self._payload: InertialParams = scenario.payload
        sensor = scenario.sensor
        self._noise_std = np.array([sensor.force_noise_std] * 3 + [sensor.torque_noise_std] * 3)
        self._drift_step = np.array([sensor.drift_std[0]] * 3 + [sensor.drift_std[1]] * 3) * math.sqrt(self.tick_s)
        self._spike_p = 1.0 - math.exp(-sensor.spike_rate_hz * self.tick_s)
        self._drag = float(sensor.velocity_drag)
        self._bias_t = np.asarray(sensor.bias, dtype=float).copy()
        # Independent streams: sensor noise/drift, spikes, fault spike directions. Same seed, same run.
        seq = np.random.SeedSequence(int(scenario.seed))
        s_noise, s_spike, s_fault = seq.spawn(3)
        self._rng_noise = np.random.default_rng(s_noise)
        self._rng_spike = np.random.default_rng(s_spike)
        self._rng_fault = np.random.default_rng(s_fault)
        # The measured artefacts (control/robot/sim/sensor_artefacts.py) draw from a fourth stream, so the three above, and
        # every run without artefacts, stay as they were.
        art = sensor.artefacts
        self._artefacts = SensorArtefacts(art, self.tick_s, np.random.default_rng(seq.spawn(1)[0])) \
            if art.active else None
        self._noise_block = np.empty((0, 12))
        self._noise_index = 0
        self._drift_t = np.zeros(6)
        self._offset_t = np.zeros(6)
        self._sensor_const = self._bias_t - self._offset_t  # bias_T − offset_T, refreshed on every zeroing
        self._spike_block = np.empty(0)
        self._spike_u = 1.0
        self._spike_sizes = np.array([sensor.spike_force] * 3 + [sensor.spike_torque] * 3)
        # Controller-side payload (setPayload / setTargetPayload): what actual_TCP_force compensates.
        self._cfg_mass = 0.0
        self._servo_stops = 0  # servo_stop calls received while connected: ground truth that a stop was commanded
        self._cfg_cog = np.zeros(3)
        self._cfg_inertia = np.zeros(3)
        # Joint state.
        self.time = 0.0
        self._ticks = 0
        self._q = np.asarray(scenario.initial_q, dtype=float).copy()
        self._qd = np.zeros(6)
        self._qdd = np.zeros(6)  # the last tick's constant acceleration (what moved the joints over it)
        self._qdd_exact: NDArray[np.float64] | None = None  # a move's exact q̈ at the tick's end instant
        self._qdd_now = np.zeros(6)  # q̈ at the instant of the published tick (what the readings use)
        # The arm motion model. Kinematic engine: the joints are the servo model's motion (_q, _qd above). MuJoCo
        # engine: _q, _qd, _qdd are the controller's joint reference and the physical arm follows it; the readings,
        # the limits and the published joints are the arm's actual state (_q_act, _qd_act).
        self._arm = make_arm(scenario, self.tick_s)
        self._q_act, self._qd_act = (self._q, self._qd) if self._arm is None else (self._arm.q, self._arm.qd)
        # Motion mode: "idle" | "servo" | "move" | "stop".
        self._mode = "idle"
        self._q_cmd = self._q.copy()
        self._q_cmd_prev = self._q_cmd
        # The servo's joint target c(t), interpolated linearly over each command's `time` from where it was when
        # the command arrived (c0) to the new IK solution (c0 + cd): j ticks since then, fraction j·h/T.
        self._c = self._q.tolist()
        self._c0 = self._c
        self._cd = [0.0] * 6
        self._c_j = 0
        self._c_rate = 1.0  # h/T: the fraction of the segment covered per tick
        self._c_moving = False
        self._plan: tuple[Any, ...] | None = None  # the next servo tick, from the state of now
        self._servo_within = True  # the last servo tick ended inside the joint limits
        # Servo: the controller's set-point (q_s, q̇_s) trails the streamed target; the joints track the set-point.
        self._q_s = self._q.tolist()  # plain floats: only the servo loop and the published target read them
        self._qd_s = [0.0] * 6
        self._servo_omega = 2.0 / 0.05
        self._servo_kp = 500.0
        self._servo_kd = 2.0 * math.sqrt(500.0)
        self._servo_args: tuple[float, float] = (0.05, 500.0)
        self._target_pose: NDArray[np.float64] | None = None
        self._stop_decel = PROTECTIVE_STOP_DECEL
        self._move: dict[str, Any] | None = None
        self._move_failed = False
        # Safety and connection.
        self._protective = False
        self._protective_since = -math.inf
        self._emergency = False
        self.stop_reason = ""
        self._connected = True
        self._pushes: tuple[Push, ...] = tuple(scenario.pushes)
        self._faults: tuple[Fault, ...] = tuple(scenario.faults)
        self._faults_by_type: dict[str, tuple[Fault, ...]] = {
            k: tuple(f for f in self._faults if f.type == k) for k in {f.type for f in self._faults}}
        self._wrench_faults = any(f.type in ("nan_wrench", "missing_wrench", "spike_burst") for f in self._faults)
        self._has_event_faults = any(f.type in ("protective_stop", "disconnect") for f in self._faults)
        self._faults_fired: set[int] = set()
        self._faults_restored: set[int] = set()
        self._last_raw = np.zeros(6)
        self._last_force = np.zeros(6)
        self._snap: SimSnapshot
        self._pending = False  # the last tick's readings are not computed yet (tick(publish=False))
        self._tick_noise = np.zeros(6)  # this tick's sensor noise σ·n in {T}
        self._tick_spike: NDArray[np.float64] | None = None  # this tick's spike (scenario rate or spike_burst)
        self._flush_faults = any(f.type in ("disconnect", "missing_wrench") for f in self._faults)
        # Not zeroed at start: until zero_ft_sensor or set_payload the reading carries the scenario's bias.
        self._publish(*self._sense(first=True))

    # ------------------------------------------------------------------------------------------ readouts
    @property
    def snapshot(self) -> SimSnapshot:
        """The readings of the last tick (lock-free once computed; ``tick(publish=False)`` defers them to here)."""
        if self._pending:
            with self._lock:
                self._flush()
        return self._snap

    def _flush(self) -> None:
        """Compute and publish the readings of the last tick if they were deferred (call with the lock held)."""
        if self._pending:
            self._pending = False
            if self._connected:
                self._publish(*self._sense())

    @property
    def q(self) -> NDArray[np.float64]:
        """Actual joint positions (rad)."""
        return self.snapshot.q.copy()

    @property
    def qd(self) -> NDArray[np.float64]:
        """Actual joint speeds (rad/s)."""
        return self.snapshot.qd.copy()

    @property
    def qdd(self) -> NDArray[np.float64]:
        """Joint accelerations at the instant of the last tick (rad/s²; see :meth:`_instant_qdd`)."""
        return self.snapshot.qdd.copy()

    def tcp_pose(self) -> NDArray[np.float64]:
        """``actual_TCP_pose`` ``[x, y, z, rx, ry, rz]`` (m, rad)."""
        return self.snapshot.tcp_pose.copy()

    def tcp_speed(self) -> NDArray[np.float64]:
        """``actual_TCP_speed`` ``[v, ω]`` (m/s, rad/s, world axes)."""
        return self.snapshot.tcp_speed.copy()

    def tcp_acceleration(self) -> NDArray[np.float64]:
        """Classical flange acceleration ``[a_o, α]`` at the instant of the last tick (m/s², rad/s², world axes)."""
        return self.snapshot.tcp_acceleration.copy()

    def target_tcp_pose(self) -> NDArray[np.float64]:
        """``target_TCP_pose``: the last servoL pose, the move's current set-point, or the actual pose at rest."""
        return self.snapshot.target_tcp_pose.copy()

    def tcp_force(self) -> NDArray[np.float64]:
        """``actual_TCP_force``: raw wrench minus the configured payload's gravity (N, N·m; world, about the TCP)."""
        return self.snapshot.tcp_force.copy()

    def ft_raw_wrench(self) -> NDArray[np.float64]:
        """``ft_raw_wrench``: the sensor reading, not payload-compensated (N, N·m; world, about the TCP)."""
        return self.snapshot.ft_raw_wrench.copy()

    def true_external_wrench(self) -> NDArray[np.float64]:
        """Ground truth: the operator's wrench on the mock-up (N, N·m; world axes, about the TCP)."""
        return self.snapshot.true_external_wrench.copy()

    @property
    def protective_stopped(self) -> bool:
        return self._protective

    @property
    def emergency_stopped(self) -> bool:
        return self._emergency

    @property
    def connected(self) -> bool:
        return self._connected

    @property
    def motion_done(self) -> bool:
        """True when no moveL/moveJ is executing (a servo stream counts as done: it never ends by itself)."""
        return self._mode != "move"

    @property
    def at_rest(self) -> bool:
        """All joint speeds below 1e-9 rad/s."""
        return float(np.max(np.abs(self._qd))) < 1e-9

    @property
    def safety_status_bits(self) -> int:
        """RTDE ``safety_status_bits``: bit 0 normal, bit 2 protective stop, bit 7 emergency stop."""
        if self._emergency:
            return 1 << _SAFETY_BIT_EMERGENCY
        if self._protective:
            return 1 << _SAFETY_BIT_PROTECTIVE
        return 1 << _SAFETY_BIT_NORMAL

    @property
    def safety_mode(self) -> int:
        """RTDE ``safety_mode``: 1 normal, 3 protective stop, 7 robot emergency stop."""
        if self._emergency:
            return SAFETY_MODE_ROBOT_EMERGENCY_STOP
        return SAFETY_MODE_PROTECTIVE_STOP if self._protective else SAFETY_MODE_NORMAL

    @property
    def robot_mode(self) -> int:
        """RTDE ``robot_mode``: always 7 (running) — the simulated arm is powered and brakes released."""
        return ROBOT_MODE_RUNNING

    @property
    def runtime_state(self) -> int:
        """RTDE ``runtime_state``: 2 (playing) while the control script runs, 1 (stopped) after a stop or disconnect."""
        return RUNTIME_STATE_PLAYING if self._connected and not (self._protective or self._emergency) else RUNTIME_STATE_STOPPED

    @property
    def configured_payload(self) -> tuple[float, NDArray[np.float64]]:
        """``(mass, cog)`` last given to setPayload (kg, m in ``{T}``)."""
        return self._cfg_mass, self._cfg_cog.copy()

    def sensor_bias_tcp(self) -> NDArray[np.float64]:
        """Ground truth: the sensor's current bias in ``{T}``: ``bias_T + drift_T − offset_T`` (N, N·m)."""
        with self._lock:
            self._flush()
            return self._bias_t + self._drift_t - self._offset_t

    def ground_truth(self) -> dict[str, Any]:
        """True payload and sensor state, for a log's sidecar (plain lists)."""
        p = self._payload
        with self._lock:
            self._flush()
            return {
                "payload": {"mass": float(p.mass), "com": p.com.tolist(), "inertia": p.inertia.tolist()},
                "sensor_bias_tcp": (self._bias_t + self._drift_t - self._offset_t).tolist(),
                "sensor_bias_configured_tcp": self._bias_t.tolist(),
                "sensor_drift_tcp": self._drift_t.tolist(),
                "sensor_zero_offset_tcp": self._offset_t.tolist(),
                "sensor_noise_std": self._noise_std.tolist(),
                "configured_payload": {"mass": self._cfg_mass, "cog": self._cfg_cog.tolist()},
                "servo_stops": self._servo_stops,
                "time": self.time,
            }

    # ------------------------------------------------------------------------------------------ commands
    def _can_move(self) -> bool:
        return self._connected and not self._protective and not self._emergency

    def servo_l(self, pose: ArrayLike, time: float = 0.008, lookahead: float = 0.1, gain: float = 300.0) -> bool:
        """Stream one Cartesian target (ur_rtde ``servoL``; ``speed``/``acceleration`` are unused there too).

        The IK solution nearest the previous target (or the current joints) becomes the joint target ``q_c``,
        reached by the interpolated target ``c(t)`` linearly over ``time`` s (at least one 2 ms tick; the stream's
        period, as ``ident sweep`` and ``control run`` pass it); a set-point trails ``c`` by ``lookahead`` s and the
        joints track the set-point with gain ``gain`` (module docstring, :meth:`_servo_plan`). Returns False, and
        keeps the previous target, when the robot is stopped or disconnected or the pose has no IK solution.
        A target beyond a joint's position range triggers a protective stop.
        """
        target = np.array(pose, dtype=float)
        if target.shape != (6,) or not math.isfinite(float(target @ target)):  # one call instead of isfinite().all()
            return False
        with self._lock:
            self._flush()
            if not self._can_move():
                return False
            if self._mode == "servo":
                # Warm start: the previous target extrapolated by the last change (a streamed target moves
                # smoothly), so one Newton step usually lands within the 10 nm / 10 nrad tolerance.
                seed = 2.0 * self._q_cmd - self._q_cmd_prev
            else:
                seed = self._q
            try:
                q_c = self.kin.ik(target, seed, tolerance=SERVO_IK_TOLERANCE, max_iterations=20)
            except IKError:
                if self._mode != "servo":
                    return False
                try:  # the extrapolation overshot into trouble: retry from the previous target
                    q_c = self.kin.ik(target, self._q_cmd, tolerance=SERVO_IK_TOLERANCE, max_iterations=30)
                except IKError:
                    return False
            if not self._within_position_limits(q_c):
                self._protective_stop_locked("servoL target beyond a joint position limit")
                return False
            if (lookahead, gain) != self._servo_args:
                self._set_servo_params(lookahead, gain)
            self._q_cmd_prev = self._q_cmd if self._mode == "servo" else q_c
            self._q_cmd = q_c
            self._target_pose = target
            self._enter_servo()
            self._start_segment(q_c, time)
            self._move = None
            return True

    def servo_j(self, q: ArrayLike, time: float = 0.008, lookahead: float = 0.1, gain: float = 300.0) -> bool:
        """Stream one joint target (ur_rtde ``servoJ``), followed as in :meth:`servo_l`."""
        q_c = np.array(q, dtype=float)
        if q_c.shape != (6,) or not np.isfinite(q_c).all():
            return False
        with self._lock:
            self._flush()
            if not self._can_move():
                return False
            if np.any(q_c < self._pos_min) or np.any(q_c > self._pos_max):
                self._protective_stop_locked("servoJ target beyond a joint position limit")
                return False
            if (lookahead, gain) != self._servo_args:
                self._set_servo_params(lookahead, gain)
            self._q_cmd_prev = self._q_cmd if self._mode == "servo" else q_c
            self._q_cmd = q_c
            self._target_pose = self.kin.fk_pose(q_c)
            self._enter_servo()
            self._start_segment(q_c, time)
            self._move = None
            return True

    def _set_servo_params(self, lookahead: float, gain: float) -> None:
        """Set-point filter ``ω = 2/lookahead`` and joint servo ``K_p = gain`` (1/s²), ``K_d = 2√K_p`` (1/s);
        arguments clamped to ur_rtde's ranges (lookahead 0.03–0.2 s, gain 100–2000)."""
        self._servo_args = (lookahead, gain)
        la = min(max(float(lookahead), 0.03), 0.2)
        kp = min(max(float(gain), 100.0), 2000.0)
        self._servo_omega = 2.0 / la
        self._servo_kp = kp
        self._servo_kd = 2.0 * math.sqrt(kp)
        self._plan = None

    def _enter_servo(self) -> None:
        if self._mode != "servo":
            # A new servo stream starts its set-point and its interpolated target at the actual joints.
            self._q_s = self._q.tolist()
            self._qd_s = self._qd.tolist()
            self._c = self._q.tolist()
            self._plan = None
        self._mode = "servo"

    def _start_segment(self, q_c: NDArray[np.float64], duration: float) -> None:
        """Interpolate the joint target from where it is now, ``c(t)``, to ``q_c`` over ``duration`` s (servoL's
        ``time``; at least one tick), then hold it. ``c(t)`` is continuous: a command does not change the target
        of the current instant, so the accelerations of the instant (and the readings) do not depend on whether or
        when the next command arrives."""
        self._c_j = 0
        self._c_moving = True
        d = float(duration) if math.isfinite(float(duration)) else 0.0
        self._c_rate = self.tick_s / d if d > self.tick_s else 1.0
        if self._c_rate < 1.0:  # (a one-tick segment only needs its end, self._q_cmd)
            c0 = self._c
            self._c0 = c0
            self._cd = [x - c for x, c in zip(q_c.tolist(), c0)]

    @property
    def commanded_pose(self) -> NDArray[np.float64] | None:
        """The last pose streamed with servoL (or FK of the last servoJ target); None outside servo mode."""
        target = self._target_pose
        return None if target is None or self._mode != "servo" else target.copy()

    def servo_stop(self, deceleration: float = 10.0) -> bool:
        """Leave servo (or move) mode; the joints decelerate together at ``deceleration`` (rad/s²) to rest."""
        with self._lock:
            self._flush()
            if not self._connected:
                return False
            self._servo_stops += 1
            if self._mode in ("servo", "move"):
                self._begin_stop(float(deceleration))
            return True

    def stop_l(self, deceleration: float = 10.0) -> bool:
        """ur_rtde ``stopL``/``stopJ``: same as :meth:`servo_stop` here."""
        return self.servo_stop(deceleration)

    def move_j(self, q: ArrayLike, speed: float = 1.05, acceleration: float = 1.4) -> bool:
        """Start a joint move to ``q`` (rad): trapezoidal profile, the largest joint move limited to
        ``speed`` (rad/s) and ``acceleration`` (rad/s²), the others scaled to finish together. Non-blocking:
        tick until :attr:`motion_done`. Returns False when stopped, disconnected or ``q`` is beyond a limit."""
        q1 = np.array(q, dtype=float)
        with self._lock:
            self._flush()
            if not self._can_move() or q1.shape != (6,) or not np.all(np.isfinite(q1)):
                return False
            if np.any(q1 < self._pos_min) or np.any(q1 > self._pos_max):
                return False
            q0 = self._q.copy()
            dist = float(np.max(np.abs(q1 - q0)))
            self._move_failed = False
            if dist < 1e-12:
                self._mode = "idle"
                return True
            self._move = {"kind": "j", "q0": q0, "dq": q1 - q0, "t0": self.time,
                          "profile": _Profile(speed / dist, acceleration / dist)}
            self._mode = "move"
            return True

    def move_l(self, pose: ArrayLike, speed: float = 0.25, acceleration: float = 1.2) -> bool:
        """Start a straight-line TCP move to ``pose``: position along the segment, orientation along the
        geodesic ``R(s) = exp(s·log(R₁R₀ᵀ))·R₀``, trapezoidal in ``s`` with the translation limited to ``speed``
        (m/s) and ``acceleration`` (m/s²) and the rotation to the same numbers in rad/s and rad/s².
        Returns False when stopped, disconnected or the end pose has no IK solution near the current joints."""
        target = np.array(pose, dtype=float)
        with self._lock:
            self._flush()
            if not self._can_move() or target.shape != (6,) or not np.all(np.isfinite(target)):
                return False
            try:
                q_end = self.kin.ik(target, self._q)
            except IKError:
                return False
            if np.any(q_end < self._pos_min) or np.any(q_end > self._pos_max):
                return False
            r0, p0 = self.kin.fk(self._q)
            r1 = pin.exp3(target[3:])
            dp = target[:3] - p0
            dth = pin.log3(r1 @ r0.T)
            length = max(float(np.linalg.norm(dp)), float(np.linalg.norm(dth)))
            self._move_failed = False
            if length < 1e-12:
                self._mode = "idle"
                return True
            self._move = {"kind": "l", "r0": r0, "p0": p0, "dp": dp, "dth": dth, "t0": self.time,
                          "profile": _Profile(speed / length, acceleration / length), "q_end": q_end}
            self._mode = "move"
            return True

    @property
    def move_failed(self) -> bool:
        """True when the last move was aborted (protective stop, IK failure on the path, disconnect)."""
        return self._move_failed

    def set_payload(self, mass: float, cog: ArrayLike) -> bool:
        """Configure the payload compensated in ``actual_TCP_force`` (kg, m in ``{T}``); re-zeroes the sensor
        as the UR does."""
        with self._lock:
            self._flush()
            if not self._connected:
                return False
            self._cfg_mass = float(mass)
            self._cfg_cog = np.array(cog, dtype=float).reshape(3)
            if self._arm is not None:
                self._arm.set_configured_payload(self._cfg_mass, self._cfg_cog)
            self._zero_locked()
            return True

    def set_target_payload(self, mass: float, cog: ArrayLike, inertia: ArrayLike = (0.0, 0.0, 0.0)) -> bool:
        """``setTargetPayload``: as :meth:`set_payload`; the inertia (kg·m², diagonal ``[Ixx, Iyy, Izz]`` or 3×3)
        is stored but, as in ``actual_TCP_force``, only gravity is compensated."""
        with self._lock:
            self._flush()
            ok = self.set_payload(mass, cog)
            if ok:
                self._cfg_inertia = np.array(inertia, dtype=float)
                if self._arm is not None:
                    self._arm.set_configured_payload(self._cfg_mass, self._cfg_cog, self._cfg_inertia)
            return ok

    def zero_ft_sensor(self) -> bool:
        """Offset the sensor (in ``{T}``) so that the current noise-free ``actual_TCP_force`` reads zero."""
        with self._lock:
            self._flush()
            if not self._connected:
                return False
            self._zero_locked()
            return True

    def trigger_protective_stop(self, reason: str = "triggered") -> bool:
        """Protective stop: motion commands return False; the robot decelerates to rest."""
        with self._lock:
            self._flush()
            self._protective_stop_locked(reason)
            return True

    def trigger_emergency_stop(self) -> bool:
        """Emergency stop (until :meth:`release_emergency_stop`): like a protective stop, with the e-stop flags."""
        with self._lock:
            self._flush()
            self._emergency = True
            self.stop_reason = "emergency stop"
            self._begin_stop(PROTECTIVE_STOP_DECEL)
            return True

    def release_emergency_stop(self) -> bool:
        with self._lock:
            self._flush()
            if not self.at_rest:
                return False
            self._emergency = False
            return True

    def unlock_protective_stop(self) -> bool:
        """Clear a protective stop once the robot is at rest and, as on a real UR, no sooner than
        :data:`PROTECTIVE_UNLOCK_WAIT_S` after it occurred. Returns False while it is too early, still moving or
        still beyond a joint limit."""
        with self._lock:
            self._flush()
            if not self._protective:
                return True
            if self.time - self._protective_since < PROTECTIVE_UNLOCK_WAIT_S - 1e-9:
                return False
            if not self.at_rest or not self._joints_within_limits():
                return False
            self._protective = False
            self.stop_reason = ""
            self._q_cmd = self._q.copy()
            self._c = self._q.tolist()
            return True

    def disconnect(self) -> None:
        """Drop the connection for good (as a pulled cable): readouts freeze, the robot stops."""
        with self._lock:
            self._flush()
            self._disconnect_locked()

    def reconnect(self) -> bool:
        with self._lock:
            self._flush()
            self._connected = True
            return True

    # ------------------------------------------------------------------------------------------ the tick
    def tick(self, publish: bool = True) -> SimSnapshot | None:
        """Advance one controller step: faults, joint motion, sensor noise; publish and return the snapshot.

        With ``publish=False`` the tick's readings (kinematics, wrench) are computed only when first read
        (:attr:`snapshot` or any readout) and ``None`` is returned: a 125 Hz client reads one tick in four. The
        readings are the same either way (every tick draws its random numbers; a reading depends only on its tick).
        """
        with self._lock:
            h = self.tick_s
            t = (self._ticks + 1) * h  # no accumulated rounding: tick n is at exactly n·h
            if self._pending and self._flush_faults and self._flush_needed(t):
                self._flush()  # a disconnect freezes, a missing wrench repeats, the readings of the tick before it
            self._ticks += 1
            self.time = t
            if self._has_event_faults:
                self._fire_faults(t)
            q, qd = self._q, self._qd
            mode = self._mode
            self._qdd_exact = None
            checked = False
            if mode == "servo":
                q_new, qd_new, qdd = self._servo_step(h)
                checked = self._servo_within  # the servo loop already compared the new joints with the limits
            elif mode == "move":
                q_new, qd_new, qdd = self._move_step(t)
            elif mode == "stop":
                q_new, qd_new, qdd = self._stop_step(h)
            else:
                q_new, qd_new, qdd = q, qd, np.zeros(6)
            self._q, self._qd, self._qdd = q_new, qd_new, qdd
            if self._arm is not None:
                # The physical arm follows the reference that starts at (q, q̇) with this tick's constant q̈.
                self._arm.step(q, qd, qdd, self._external_wrench if self._pushes else None)
                self._q_act, self._qd_act = self._arm.q, self._arm.qd
                checked = False
            else:
                self._q_act, self._qd_act = q_new, qd_new
            self._plan = None  # the next servo tick starts from the new state
            if not checked and not self._protective and not self._emergency:
                self._check_limits()
            self._draw_sensor(t)
            self._pending = True
            if publish:
                self._flush()
                return self._snap
            return None

    def _servo_plan(self) -> tuple[Any, ...]:
        """The next servo tick from the state of this instant: set-point ``(q_s⁺, q̇_s⁺)``, joints ``(q⁺, q̇⁺)`` and
        their constant acceleration ``q̈`` over the tick (module docstring), per joint in plain floats (2× cheaper
        than numpy on 6-vectors):

        * set-point: ``q̈_s = ω²(c − q_s) − 2ω q̇_s``, clamped to ±JOINT_ACCEL_MAX, with ``c`` the interpolated target
          of this instant — a critically damped follower of the streamed target whose ramp lag is ``2/ω``;
        * joints: ``q̈ = K_p(q_s⁺ − q) + K_d(q̇_s⁺ − q̇)``, clamped to ±SERVO_ACCEL_MAX — velocity feed-forward, no
          acceleration feed-forward: on a ramp the joints are at the set-point of the tick's end, plus ``q̈_s/K_p``
          behind while it accelerates;
        * the position and speed limits of the new joints (the tick's check, for the servo done here).

        Everything here is state of the instant (a servo command only changes ``c`` after it), so the plan
        computed for a reading (:meth:`_instant_qdd`) is the one the next tick applies; it is cached until the
        state changes.
        """
        plan = self._plan
        if plan is not None:
            return plan
        h = self.tick_s
        w = self._servo_omega
        w2, w2x, hh = w * w, 2.0 * w, 0.5 * h * h
        kp, kd = self._servo_kp, self._servo_kd
        amax, smax = JOINT_ACCEL_MAX, SERVO_ACCEL_MAX
        qs_out, qds_out, q_out, qd_out, b_out = [], [], [], [], []
        within = True  # the new joints inside their position and speed limits (the tick's check, done here)
        for c, s, sd, x, xd, lo, hi, vmax in zip(self._c, self._q_s, self._qd_s, self._q.tolist(), self._qd.tolist(),
                                                 self._pos_min_list, self._pos_max_list, self._speed_max_list):
            a = w2 * (c - s) - w2x * sd
            a = amax if a > amax else (-amax if a < -amax else a)
            s += h * sd + hh * a
            sd += h * a
            b = kp * (s - x) + kd * (sd - xd)
            b = smax if b > smax else (-smax if b < -smax else b)
            x += h * xd + hh * b  # exact for the tick's constant q̈
            xd += h * b
            if x < lo or x > hi or xd > vmax or xd < -vmax:
                within = False
            qs_out.append(s)
            qds_out.append(sd)
            q_out.append(x)
            qd_out.append(xd)
            b_out.append(b)
        plan = (qs_out, qds_out, q_out, qd_out, b_out, within)
        self._plan = plan
        return plan

    def _servo_step(self, h: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """One tick of the two-stage servo (:meth:`_servo_plan`), integrated exactly for the tick's constant
        accelerations; then the interpolated target moves on by one tick."""
        qs, qds, q_out, qd_out, bs, self._servo_within = self._servo_plan()
        self._q_s, self._qd_s = qs, qds
        if self._c_moving:  # then the segment's end is held until the next command
            j = self._c_j + 1
            self._c_j = j
            f = j * self._c_rate
            if f >= 1.0 - 1e-9:
                self._c = self._q_cmd.tolist()  # exactly the target at the segment's end
                self._c_moving = False
            else:
                self._c = [c + f * d for c, d in zip(self._c0, self._cd)]
        return np.array(q_out), np.array(qd_out), np.array(bs)

    def _flush_needed(self, t: float) -> bool:
        """True when the tick at ``t`` starts a disconnect or is inside a missing-wrench window."""
        if self._connected:
            for f in self._faults_by_type.get("disconnect", ()):
                if f.start_s - _TIME_EPS <= t and (f.duration_s <= 0.0 or t < f.start_s + f.duration_s - _TIME_EPS):
                    return True
        return self._fault_active("missing_wrench", t) is not None

    def _draw_sensor(self, t: float) -> None:
        """This tick's random sensor terms (always drawn, read or not, so a run is the same however it is read):
        drift step, noise, a scenario spike, a spike-burst spike."""
        rnd = self._next_random()
        self._drift_t += rnd[6:]
        self._tick_noise = rnd[:6] if self._artefacts is None else self._artefacts.advance(t, rnd[:6])
        spike = None
        if self._spike_u < self._spike_p:
            spike = self._spike_sizes * unit_pair(self._rng_spike)
        if self._wrench_faults:
            burst = self._fault_active("spike_burst", t)
            if burst is not None:
                scale = np.array([1.0] * 3 + [self._spike_sizes[3] / max(self._spike_sizes[0], 1e-9)] * 3)
                b = float(burst.magnitude) * scale * unit_pair(self._rng_fault)
                spike = b if spike is None else spike + b
        self._tick_spike = spike

    # ------------------------------------------------------------------------------------------ internals
    def _move_step(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        mv = self._move
        assert mv is not None
        h = self.tick_s
        s, sd, sdd = mv["profile"].at(t - mv["t0"])
        done = t - mv["t0"] >= mv["profile"].duration
        if mv["kind"] == "j":
            q_new = mv["q0"] + s * mv["dq"]
            qd_new = sd * mv["dq"]
            qdd = sdd * mv["dq"]
            self._qdd_exact = qdd  # the profile's own acceleration at this instant
        else:
            r = pin.exp3(s * mv["dth"]) @ mv["r0"]
            p = mv["p0"] + s * mv["dp"]
            pose = np.concatenate([p, pin.log3(r)])
            try:
                q_new = mv["q_end"] if done else self.kin.ik(pose, self._q, tolerance=1e-10)
            except IKError:
                self._move_failed = True
                self.stop_reason = "moveL: no IK solution along the path"
                self._begin_stop(PROTECTIVE_STOP_DECEL)
                return self._stop_step(h)
            twist = np.concatenate([sd * mv["dp"], sd * mv["dth"]])
            jac = self.kin.jacobian(q_new)
            qd_new = np.linalg.solve(jac, twist)
            # q̈ over the tick: the change of q̇ across it. At the instant: the set-point's classical acceleration
            # [s̈·Δp, s̈·Δθ] (a fixed rotation axis) = J q̈ + (J̇ q̇), solved for q̈.
            qdd = (qd_new - self._qd) / h
            if done:
                self._qdd_exact = np.zeros(6)
            else:
                drift = self.kin.tcp_acceleration(q_new, qd_new, np.zeros(6))
                accel = np.concatenate([sdd * mv["dp"], sdd * mv["dth"]])
                self._qdd_exact = np.linalg.solve(jac, accel - drift)
        self._target_pose = None
        if done:
            self._mode = "idle"
            self._move = None
            qd_new = np.zeros(6)
        return q_new, qd_new, qdd

    def _stop_accel(self) -> tuple[NDArray[np.float64], bool]:
        """The next stopping tick's ``q̈ = −q̇·a/max|q̇|`` (all joints in proportion, reaching rest together), and
        whether that tick ends at rest."""
        qd = self._qd
        peak = float(np.max(np.abs(qd)))
        a = self._stop_decel
        if peak <= a * self.tick_s:
            return -qd / self.tick_s, True
        return qd * (-a / peak), False

    def _stop_step(self, h: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """All joints decelerate in proportion (:meth:`_stop_accel`)."""
        q, qd = self._q, self._qd
        qdd, last = self._stop_accel()
        if last:
            self._mode = "idle"
        return q + h * qd + (0.5 * h * h) * qdd, qd + h * qdd, qdd

    def _instant_qdd(self) -> NDArray[np.float64]:
        """Joint acceleration at the instant of the last tick's end, what the readings use.

        The joints move with a constant q̈ per tick, so at a tick boundary q̈ steps from the tick before
        (``_qdd``) to the tick after. The instant's value is the mean of the two, the second-order estimate of a
        smooth motion's q̈ there, and exactly what a central second difference of the positions gives:
        ``(q(t+h) − 2q(t) + q(t−h))/h² = (q̈_before + q̈_after)/2``. The tick after is known now: the servo's and the
        stop's accelerations depend only on the state of this instant (the servo plan is cached for that tick).
        A command changing the mode after the reading (a stop, a new stream) changes the tick after, as on the
        robot. A move's q̈ comes from its profile, exact at the instant.
        """
        if self._arm is not None:
            return self._arm.qdd  # MuJoCo's acceleration of the instant
        if self._qdd_exact is not None:
            return self._qdd_exact
        mode = self._mode
        if mode == "servo":
            after = np.array(self._servo_plan()[4])
        elif mode == "stop":
            after = self._stop_accel()[0]
        elif mode == "idle":
            return 0.5 * self._qdd
        else:  # pragma: no cover - a move always sets its exact q̈
            return self._qdd
        return 0.5 * (self._qdd + after)

    def _begin_stop(self, deceleration: float) -> None:
        if self._mode == "move":
            self._move_failed = True
        self._move = None
        self._target_pose = None
        self._stop_decel = max(float(deceleration), 1e-3)
        self._mode = "stop" if float(np.max(np.abs(self._qd))) > 0.0 else "idle"

    def _protective_stop_locked(self, reason: str) -> None:
        if not self._protective:
            self.stop_reason = reason
            self._protective_since = self.time
        self._protective = True
        self._begin_stop(PROTECTIVE_STOP_DECEL)

    def _disconnect_locked(self) -> None:
        self._connected = False
        # The control script dies with the connection: the robot stops its motion.
        self._begin_stop(PROTECTIVE_STOP_DECEL)

    def _joints_within_limits(self) -> bool:
        q = self._q_act
        return not ((q < self._pos_min).any() or (q > self._pos_max).any())

    def _within_position_limits(self, q: NDArray[np.float64]) -> bool:
        lo, hi = self._pos_min_list, self._pos_max_list
        return all(lo[i] <= x <= hi[i] for i, x in enumerate(q.tolist()))

    def _check_limits(self) -> None:
        """Protective stop on a joint beyond its position range or faster than its speed limit."""
        # Plain floats: one pass over 6 joints costs less than the numpy comparisons it replaces.
        lo, hi, vmax = self._pos_min_list, self._pos_max_list, self._speed_max_list
        for i, (x, xd) in enumerate(zip(self._q_act.tolist(), self._qd_act.tolist())):
            if x < lo[i] or x > hi[i]:
                self._protective_stop_locked(f"joint {i + 1} position limit: q = {x:.4f} rad")
                return
            if xd > vmax[i] or xd < -vmax[i]:
                self._protective_stop_locked(f"joint {i + 1} speed limit: |q̇| = {abs(xd):.3f} > {vmax[i]:.3f} rad/s")
                return

    def _fire_faults(self, t: float) -> None:
        for i, f in enumerate(self._faults):
            if t < f.start_s - _TIME_EPS:
                continue
            if i in self._faults_fired and f.type != "disconnect":
                continue
            if f.type == "protective_stop":
                self._faults_fired.add(i)
                self._protective_stop_locked(f"scenario fault at {f.start_s:g} s")
            elif f.type == "disconnect" and i not in self._faults_fired:
                self._faults_fired.add(i)
                self._disconnect_locked()
            elif f.type == "disconnect" and f.duration_s > 0.0 and i in self._faults_fired \
                    and i not in self._faults_restored and t >= f.start_s + f.duration_s - _TIME_EPS:
                # duration_s > 0: the link comes back (readouts live again); the stopped motion does not resume.
                self._faults_restored.add(i)
                self._connected = True

    def _fault_active(self, kind: str, t: float) -> Fault | None:
        for f in self._faults_by_type.get(kind, ()):
            if f.start_s - _TIME_EPS <= t < f.start_s + f.duration_s - _TIME_EPS:
                return f
        return None

    def late_cycle_delay(self, t: float | None = None) -> float:
        """Extra time (s) a control period takes at sim time ``t`` under a ``late_cycles`` fault, else 0."""
        f = self._fault_active("late_cycles", self.time if t is None else t)
        return float(f.magnitude) if f is not None else 0.0

    def _next_random(self) -> NDArray[np.float64]:
        """This tick's 12 scaled normals (6 noise ``σ·n``, 6 drift increments ``σ_d·√h·n``) and one uniform for
        spikes, drawn in blocks of ``_NOISE_BLOCK`` ticks to keep the tick cheap."""
        if self._noise_index >= len(self._noise_block):
            block = self._rng_noise.standard_normal((_NOISE_BLOCK, 12))
            block[:, :6] *= self._noise_std
            block[:, 6:] *= self._drift_step
            self._noise_block = block
            self._spike_block = self._rng_spike.random(_NOISE_BLOCK)
            self._noise_index = 0
        i = self._noise_index
        self._noise_index = i + 1
        self._spike_u = float(self._spike_block[i])
        return self._noise_block[i]

    def _kinematics(self, qdd: NDArray[np.float64]
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(R, p, [v, ω], [a_o, α])`` of the flange for the current ``(q, q̇)`` and ``q̈``, one pinocchio pass."""
        kin = self.kin
        acc = kin.tcp_acceleration(self._q_act, self._qd_act, qdd)
        placement = kin.data.oMf[kin.tool_frame]
        velocity = pin.getFrameVelocity(kin.model, kin.data, kin.tool_frame, pin.LOCAL_WORLD_ALIGNED)
        # Motion.vector is a view with no reference to its Motion: copy while `velocity` is alive. R and p are
        # views into kin.data (alive with the engine, overwritten by the next pinocchio pass: use them at once).
        twist = velocity.vector.copy()
        return placement.rotation, placement.translation, twist, acc

    def _physics(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                                          NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Kinematics of this instant (``q, q̇`` and :meth:`_instant_qdd`, stored as ``_qdd_now``) and the
        noise-free payload + external wrench (world, about the TCP).

        Returns ``(R, p, twist, accel, physics_wrench, external_wrench)``; the physics wrench includes the
        velocity-drag artefact ``−k_drag·v``.
        """
        self._qdd_now = qdd = self._instant_qdd()
        rot, pos, twist, acc = self._kinematics(qdd)
        ext = self._external_wrench(t, rot) if self._pushes else np.zeros(6)
        if self._arm is not None:
            phys = self._arm.flange_wrench()  # MuJoCo's F/T sensor pair, from its own dynamics
        else:
            phys = sensor_wrench(self._payload, rot, acc[:3], twist[3:], acc[3:], ext if self._pushes else None,
                                 GRAVITY)
        if self._drag > 0.0:
            phys[:3] -= self._drag * twist[:3]
        return rot, pos, twist, acc, phys, ext

    def _external_wrench(self, t: float, rot: NDArray[np.float64]) -> NDArray[np.float64]:
        """Sum of the active pushes: ``s(t)·[F, (R·p)×F + τ]``, ``s`` a half sine or 1 over the push."""
        total = np.zeros(6)
        for push in self._pushes:
            dt = t - push.start_s
            if dt < -_TIME_EPS or dt >= push.duration_s - _TIME_EPS:
                continue
            dt = max(dt, 0.0)
            s = math.sin(math.pi * dt / push.duration_s) if push.profile == "half_sine" else 1.0
            point = self._payload.com if push.point is None else push.point
            total += s * external_wrench_at_tcp(push.force, point, rot)
            total[3:] += s * np.asarray(push.torque, dtype=float)
        return total

    def _sense(self, first: bool = False) -> tuple[Any, ...]:
        """Physics, sensor imperfections and wrench faults of this tick → the published readings."""
        t = self.time
        rot, pos, twist, acc, phys, ext = self._physics(t)
        if first:
            sensor_t = self._bias_t + self._drift_t - self._offset_t
        else:
            sensor_t = self._sensor_const + self._drift_t + self._tick_noise
            if self._tick_spike is not None:
                sensor_t += self._tick_spike
        art = self._artefacts
        if art is not None:
            sensor_t = sensor_t + art.error(self._qd, rot.T @ _GRAVITY_DIR)
        # B·s with B = blockdiag(R, R): rotate the force and torque halves in one product.
        raw = phys + (rot @ sensor_t.reshape(2, 3).T).T.reshape(6)
        zeroed = raw
        if art is not None and art.params.reshapes_reading:
            raw, zeroed = self._reshape_reading(raw, rot)
        if self._cfg_mass != 0.0:
            force = zeroed - gravity_wrench(self._cfg_mass, self._cfg_cog, rot, GRAVITY)
        else:
            force = zeroed.copy()
        if self._wrench_faults:
            if self._fault_active("nan_wrench", t) is not None:
                raw = np.full(6, np.nan)
                force = np.full(6, np.nan)
            elif self._fault_active("missing_wrench", t) is not None:
                # The sensor stops delivering: the controller keeps reporting its last sample (stale, not NaN).
                raw = self._last_raw.copy()
                force = self._last_force.copy()
            self._last_raw, self._last_force = raw, force
        pose = np.concatenate([pos, pin.log3(rot)])
        return t, pose, twist, acc, raw, force, ext  # twist and acc are fresh copies

    def _reshape_reading(self, zeroed: NDArray[np.float64], rot: NDArray[np.float64]
                         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(ft_raw_wrench, zeroed reading)`` (world axes) from the zeroed reading: in ``{T}`` the sensor's own
        value is the zeroed one plus ``offset_T + raw_offset`` when ``raw_offset`` is set (``ft_raw_wrench`` is not
        zeroed); that value is quantised, and the zeroed reading is the quantised one minus the same offsets."""
        assert self._artefacts is not None
        p = self._artefacts.params
        own_t = np.concatenate([rot.T @ zeroed[:3], rot.T @ zeroed[3:]])
        shift = None if p.raw_offset is None else self._offset_t + p.raw_offset
        if shift is not None:
            own_t += shift
        own_t = quantise(own_t, p.resolution)
        raw = np.concatenate([rot @ own_t[:3], rot @ own_t[3:]])
        if shift is None:
            return raw, raw
        zero_t = own_t - shift
        return raw, np.concatenate([rot @ zero_t[:3], rot @ zero_t[3:]])

    def _publish(self, t: float, pose: NDArray[np.float64], twist: NDArray[np.float64], acc: NDArray[np.float64],
                 raw: NDArray[np.float64], force: NDArray[np.float64], ext: NDArray[np.float64]) -> None:
        if not self._connected and hasattr(self, "_snap"):
            return  # ur_rtde getters keep returning the last values received
        # The engine replaces q, q̇, q̈ with new arrays every tick and never writes into them: the snapshot can
        # hold them without copies (readouts hand out copies).
        q, qd = self._q_act, self._qd_act
        if self._mode == "servo":
            target_q, target_qd = np.array(self._q_s), np.array(self._qd_s)
            target = self._pose_of(target_q)  # target_TCP_pose: the controller's set-point
        else:
            target = self._move_target_pose() if self._mode == "move" and self._move is not None else pose.copy()
            target_q, target_qd = q, qd
        self._snap = SimSnapshot(
            time=t, q=q, qd=qd, qdd=self._qdd_now,
            tcp_pose=pose, tcp_speed=twist, tcp_acceleration=acc, target_tcp_pose=target,
            tcp_force=force, ft_raw_wrench=raw, true_external_wrench=ext,
            protective_stopped=self._protective, emergency_stopped=self._emergency,
            target_q=target_q, target_qd=target_qd,
        )

    def _pose_of(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Flange pose of joints ``q`` (one pinocchio pass and log3; ``fk_pose`` costs 5× more)."""
        kin = self.kin
        pin.forwardKinematics(kin.model, kin.data, q)
        placement = pin.updateFramePlacement(kin.model, kin.data, kin.tool_frame)
        return np.concatenate([placement.translation, pin.log3(placement.rotation)])

    def _move_target_pose(self) -> NDArray[np.float64]:
        mv = self._move
        assert mv is not None
        if mv["kind"] == "j":
            s = mv["profile"].at(self.time - mv["t0"])[0]
            return self.kin.fk_pose(mv["q0"] + s * mv["dq"])
        s = mv["profile"].at(self.time - mv["t0"])[0]
        r = pin.exp3(s * mv["dth"]) @ mv["r0"]
        return np.concatenate([mv["p0"] + s * mv["dp"], pin.log3(r)])

    def _noise_free_compensated(self) -> NDArray[np.float64]:
        """Current noise-free ``actual_TCP_force`` before the zero offset, in ``{T}`` axes (6)."""
        rot, _pos, _tw, _acc, phys, _ext = self._physics(self.time)
        world = phys - gravity_wrench(self._cfg_mass, self._cfg_cog, rot, GRAVITY)
        sensor_t = self._bias_t + self._drift_t
        if self._artefacts is not None:  # the slow terms are part of what zeroing removes; bursts are not
            sensor_t = sensor_t + self._artefacts.error(self._qd, rot.T @ _GRAVITY_DIR, dynamic=False)
        return np.concatenate([rot.T @ world[:3], rot.T @ world[3:]]) + sensor_t

    def _zero_locked(self) -> None:
        """``offset_T`` such that the noise-free compensated reading is zero now (held in the sensor frame)."""
        self._offset_t = self._noise_free_compensated()
        self._sensor_const = self._bias_t - self._offset_t
