# Over 500 lines on purpose: the simulated controller's tick and the ur_rtde-shaped calls that read and command it
# share one lock and one published snapshot; the arm, servo, sensor, faults and UR state are already modules of
# their own (arm.py, servo.py, sensor.py, faults.py, ur_state.py), and what is left is their sequencing.
"""A simulated UR10e with a wrist F/T sensor carrying a rigid mock-up: the engine behind the ``sim`` backend.

:class:`SimulatedUR10e` is advanced by :meth:`SimulatedUR10e.tick`, one step (default 2 ms) of the UR controller's
500 Hz loop. Commands (``servo_l``, ``move_l``, ``move_j``, ``set_payload``, ``zero_ft_sensor``, …) take effect at the
next tick. Everything is in SI units, world axes, torque about the TCP (``docs/reference/conventions.md``). The full
model (servo dynamics, sensor, pushes, faults) is written up in ``docs/how-it-works/simulator.md``; in short:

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

The parts, one module each: the UR mode/safety state machine (:mod:`.ur_state`), the arm motion model (the seam
:mod:`.arm`; the joints above are :mod:`.kinematic_arm` with its servo in :mod:`.servo`, and ``engine: mujoco`` is
:mod:`.following_arm`, a MuJoCo arm following them, whose actual joints and F/T reading replace theirs), the
operator's pushes (:mod:`.pushes`), the sensor (:mod:`.sensor`, with :mod:`.sensor_artefacts`), the faults
(:mod:`.faults`); this module wires them and publishes the snapshots.

Threading: one lock serialises ``tick`` and the commands; every tick publishes an immutable :class:`SimSnapshot`
with one reference assignment, so readers always see one consistent tick without the lock (only the first read
of a tick deferred with ``tick(publish=False)`` takes it, to evaluate that tick).
"""

from __future__ import annotations

import math
import threading
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.config import TICK_S, Scenario
from control.payload import InertialParams
from control.robot.sim.arm import ArmModel, make_arm
from control.robot.sim.faults import DISCONNECT, PROTECTIVE_STOP, TIME_EPS, FaultSchedule
from control.robot.sim.motion import MOVE, SERVO, JointLimitError
from control.robot.sim.sensor import FTSensor
from control.robot.sim.sensor_artefacts import SensorArtefacts
from control.robot.sim.ur_state import ROBOT_MODE_RUNNING, URSafetyState
from control.robot.sim.wrench_skew import WrenchSkew
from trajectories.frames import matrix_to_rotvec

PROTECTIVE_STOP_DECEL = 10.0
"""Joint deceleration after a protective stop or a lost connection (rad/s²)."""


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


class SimulatedUR10e:
    """The simulated robot: joints, servo and move commands, F/T sensor, operator pushes and faults.

    Args:
        scenario: true payload, sensor model, pushes, faults and seed (``control.config.Scenario``).
        tick_s: length of one controller step (s); the UR runs 500 Hz, 2 ms.
        arm: the arm motion model (default: the scenario's ``engine``, :func:`control.robot.sim.arm.make_arm`).
    """

    def __init__(self, scenario: Scenario, tick_s: float = TICK_S, arm: ArmModel | None = None) -> None:
        self.scenario = scenario
        self.tick_s = float(tick_s)
        self._lock = threading.RLock()
        self._payload: InertialParams = scenario.payload
        self._changes = list(scenario.payload_changes)  # still to come, in time order
        # Independent streams: sensor noise/drift, spikes, fault spike directions. Same seed, same run.
        seq = np.random.SeedSequence(int(scenario.seed))
        s_noise, s_spike, s_fault = seq.spawn(3)
        # The measured artefacts (control/robot/sim/sensor_artefacts.py) draw from a fourth stream, so the three
        # above, and every run without artefacts, stay as they were.
        art = scenario.sensor.artefacts
        artefacts = SensorArtefacts(art, self.tick_s, np.random.default_rng(seq.spawn(1)[0])) if art.active else None
        self.sensor = FTSensor(scenario.sensor, self.tick_s, np.random.default_rng(s_noise),
                               np.random.default_rng(s_spike), artefacts)
        self.faults = FaultSchedule(scenario.faults, np.random.default_rng(s_fault))
        # A wrench–motion skew needs the true wrench of every tick, so with one every tick is evaluated.
        skew = scenario.sensor.wrench_skew_s
        self._skew = WrenchSkew(skew, self.tick_s) if skew > 0.0 else None
        self.ur = URSafetyState()
        self.arm: ArmModel = arm if arm is not None else make_arm(scenario, self.tick_s, PROTECTIVE_STOP_DECEL)
        self._servo_stops = 0  # servo_stop calls received while connected: ground truth that a stop was commanded
        self.kin = self.arm.kin
        self.time = 0.0
        self._ticks = 0
        self._snap: SimSnapshot
        self._pending = False  # the last tick's readings are not computed yet (tick(publish=False))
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
            if self.ur.connected:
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
        """Joint accelerations at the instant of the last tick (rad/s²; the arm model's instant q̈)."""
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
        """``target_TCP_pose``: the servo's set-point, the move's current set-point, or the actual pose at rest."""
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
        return self.ur.protective

    @property
    def emergency_stopped(self) -> bool:
        return self.ur.emergency

    @property
    def connected(self) -> bool:
        return self.ur.connected

    @property
    def stop_reason(self) -> str:
        """Why the robot last stopped by itself ("" while it has not, or after an unlock)."""
        return self.ur.stop_reason

    @property
    def motion_done(self) -> bool:
        """True when no moveL/moveJ is executing (a servo stream counts as done: it never ends by itself)."""
        return self.arm.mode != MOVE

    @property
    def at_rest(self) -> bool:
        """All joint speeds below 1e-9 rad/s."""
        return float(np.max(np.abs(self.arm.reference_qd))) < 1e-9

    @property
    def safety_status_bits(self) -> int:
        """RTDE ``safety_status_bits``: bit 0 normal, bit 2 protective stop, bit 7 emergency stop."""
        return self.ur.safety_status_bits

    @property
    def safety_mode(self) -> int:
        """RTDE ``safety_mode``: 1 normal, 3 protective stop, 7 robot emergency stop."""
        return self.ur.safety_mode

    @property
    def robot_mode(self) -> int:
        """RTDE ``robot_mode``: always 7 (running) — the simulated arm is powered and brakes released."""
        return ROBOT_MODE_RUNNING

    @property
    def runtime_state(self) -> int:
        """RTDE ``runtime_state``: 2 (playing) while the control script runs, 1 (stopped) after a stop or disconnect."""
        return self.ur.runtime_state

    @property
    def configured_payload(self) -> tuple[float, NDArray[np.float64]]:
        """``(mass, cog)`` last given to setPayload (kg, m in ``{T}``)."""
        return self.sensor.cfg_mass, self.sensor.cfg_cog.copy()

    def sensor_bias_tcp(self) -> NDArray[np.float64]:
        """Ground truth: the sensor's current bias in ``{T}``: ``bias_T + drift_T − offset_T`` (N, N·m)."""
        with self._lock:
            self._flush()
            return self.sensor.bias_tcp()

    def ground_truth(self) -> dict[str, Any]:
        """True payload (now) and sensor state, for a log's sidecar (plain lists); with payload changes also the
        initial payload and the changes."""
        p = self._payload
        with self._lock:
            self._flush()
            out = {"payload": {"mass": float(p.mass), "com": p.com.tolist(), "inertia": p.inertia.tolist()},
                   **self.sensor.ground_truth(), "servo_stops": self._servo_stops, "time": self.time}
            if self.scenario.payload_changes:  # the mock-up at the start and what was attached when
                p0 = self.scenario.payload
                out["initial_payload"] = {"mass": float(p0.mass), "com": p0.com.tolist(), "inertia": p0.inertia.tolist()}
                out["payload_changes"] = [{"at_s": c.at_s, "mass": float(c.body.mass), "com": c.body.com.tolist(),
                                           "inertia": c.body.inertia.tolist()} for c in self.scenario.payload_changes]
            if self.scenario.chaser is not None:  # the same contact on the free mock-up: the validation's reference
                out["contact_reference"] = {"chaser_speed": self.scenario.chaser.speed,
                                            "direction": self.scenario.chaser.direction.tolist(),
                                            "events": self.arm.contact_reference()}  # type: ignore[attr-defined]
            return out

    # ------------------------------------------------------------------------------------------ commands
    def servo_l(self, pose: ArrayLike, time: float = 0.008, lookahead: float = 0.1, gain: float = 300.0) -> bool:
        """Stream one Cartesian target (ur_rtde ``servoL``; ``speed``/``acceleration`` are unused there too).

        The IK solution nearest the previous target (or the current joints) becomes the joint target, reached
        linearly over ``time`` s (at least one 2 ms tick; the stream's period, as ``ident sweep`` and ``control run``
        pass it); a set-point trails it by ``lookahead`` s and the joints track the set-point with gain ``gain``
        (:mod:`control.robot.sim.servo`). Returns False, and keeps the previous target, when the robot is stopped or
        disconnected or the pose has no IK solution. A target beyond a joint's position range triggers a protective
        stop.
        """
        target = np.array(pose, dtype=float)
        if target.shape != (6,) or not math.isfinite(float(target @ target)):  # one call instead of isfinite().all()
            return False
        with self._lock:
            self._flush()
            if not self.ur.can_move:
                return False
            try:
                return self.arm.servo_l(target, time, lookahead, gain)
            except JointLimitError as exc:
                self._protective_stop_locked(str(exc))
                return False

    def servo_j(self, q: ArrayLike, time: float = 0.008, lookahead: float = 0.1, gain: float = 300.0) -> bool:
        """Stream one joint target (ur_rtde ``servoJ``), followed as in :meth:`servo_l`."""
        q_c = np.array(q, dtype=float)
        if q_c.shape != (6,) or not np.isfinite(q_c).all():
            return False
        with self._lock:
            self._flush()
            if not self.ur.can_move:
                return False
            try:
                return self.arm.servo_j(q_c, time, lookahead, gain)
            except JointLimitError as exc:
                self._protective_stop_locked(str(exc))
                return False

    @property
    def commanded_pose(self) -> NDArray[np.float64] | None:
        """The last pose streamed with servoL (or FK of the last servoJ target); None outside servo mode."""
        return self.arm.commanded_pose

    def servo_stop(self, deceleration: float = 10.0) -> bool:
        """Leave servo (or move) mode; the joints decelerate together at ``deceleration`` (rad/s²) to rest."""
        with self._lock:
            self._flush()
            if not self.ur.connected:
                return False
            self._servo_stops += 1
            if self.arm.mode in (SERVO, MOVE):
                self.arm.stop(float(deceleration))
            return True

    def move_j(self, q: ArrayLike, speed: float = 1.05, acceleration: float = 1.4) -> bool:
        """Start a joint move to ``q`` (rad): trapezoidal profile, the largest joint move limited to
        ``speed`` (rad/s) and ``acceleration`` (rad/s²), the others scaled to finish together. Non-blocking:
        tick until :attr:`motion_done`. Returns False when stopped, disconnected or ``q`` is beyond a limit."""
        q1 = np.array(q, dtype=float)
        with self._lock:
            self._flush()
            if not self.ur.can_move or q1.shape != (6,) or not np.all(np.isfinite(q1)):
                return False
            return self.arm.move_j(q1, speed, acceleration, self.time)

    def move_l(self, pose: ArrayLike, speed: float = 0.25, acceleration: float = 1.2) -> bool:
        """Start a straight-line TCP move to ``pose``: position along the segment, orientation along the
        geodesic ``R(s) = exp(s·log(R₁R₀ᵀ))·R₀``, trapezoidal in ``s`` with the translation limited to ``speed``
        (m/s) and ``acceleration`` (m/s²) and the rotation to the same numbers in rad/s and rad/s².
        Returns False when stopped, disconnected or the end pose has no IK solution near the current joints."""
        target = np.array(pose, dtype=float)
        with self._lock:
            self._flush()
            if not self.ur.can_move or target.shape != (6,) or not np.all(np.isfinite(target)):
                return False
            return self.arm.move_l(target, speed, acceleration, self.time)

    @property
    def move_failed(self) -> bool:
        """True when the last move was aborted (protective stop, IK failure on the path, disconnect)."""
        return self.arm.move_failed

    def set_payload(self, mass: float, cog: ArrayLike) -> bool:
        """Configure the payload compensated in ``actual_TCP_force`` (kg, m in ``{T}``); re-zeroes the sensor
        as the UR does."""
        with self._lock:
            self._flush()
            if not self.ur.connected:
                return False
            self.sensor.set_payload(mass, cog)
            self.arm.set_configured_payload(self.sensor.cfg_mass, self.sensor.cfg_cog)
            self._zero_locked()
            return True

    def set_target_payload(self, mass: float, cog: ArrayLike, inertia: ArrayLike = (0.0, 0.0, 0.0)) -> bool:
        """``setTargetPayload``: as :meth:`set_payload`; the inertia (kg·m², diagonal ``[Ixx, Iyy, Izz]`` or 3×3)
        is stored but, as in ``actual_TCP_force``, only gravity is compensated."""
        with self._lock:
            self._flush()
            ok = self.set_payload(mass, cog)
            if ok:
                s = self.sensor
                s.cfg_inertia = np.array(inertia, dtype=float)
                self.arm.set_configured_payload(s.cfg_mass, s.cfg_cog, s.cfg_inertia)
            return ok

    def zero_ft_sensor(self) -> bool:
        """Offset the sensor (in ``{T}``) so that the current noise-free ``actual_TCP_force`` reads zero."""
        with self._lock:
            self._flush()
            if not self.ur.connected:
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
            self.ur.emergency_stop()
            self.arm.stop(PROTECTIVE_STOP_DECEL)
            return True

    def release_emergency_stop(self) -> bool:
        with self._lock:
            self._flush()
            if not self.at_rest:
                return False
            self.ur.emergency = False
            return True

    def unlock_protective_stop(self) -> bool:
        """Clear a protective stop once the robot is at rest and, as on a real UR, no sooner than
        :data:`control.robot.sim.ur_state.PROTECTIVE_UNLOCK_WAIT_S` after it occurred. Returns False while it is
        too early, still moving or still beyond a joint limit."""
        with self._lock:
            self._flush()
            if not self.ur.protective:
                return True
            if not self.ur.may_unlock(self.time, self.at_rest, self.arm.within_limits()):
                return False
            self.ur.unlock()
            self.arm.hold()
            return True

    def disconnect(self) -> None:
        """Drop the connection for good (as a pulled cable): readouts freeze, the robot stops."""
        with self._lock:
            self._flush()
            self._disconnect_locked()

    def reconnect(self) -> bool:
        with self._lock:
            self._flush()
            self.ur.connected = True
            return True

    # ------------------------------------------------------------------------------------------ the tick
    def tick(self, publish: bool = True) -> SimSnapshot | None:
        """Advance one controller step: faults, joint motion, sensor noise; publish and return the snapshot.

        With ``publish=False`` the tick's readings (kinematics, wrench) are computed only when first read
        (:attr:`snapshot` or any readout) and ``None`` is returned: a 125 Hz client reads one tick in four. The
        readings are the same either way (every tick draws its random numbers; a reading depends only on its tick).
        """
        with self._lock:
            t = (self._ticks + 1) * self.tick_s  # no accumulated rounding: tick n is at exactly n·h
            faults = self.faults
            if self._pending and faults.flush_faults and faults.flush_needed(t, self.ur.connected):
                self._flush()  # a disconnect freezes, a missing wrench repeats, the readings of the tick before it
            self._ticks += 1
            self.time = t
            if faults.event_faults:
                self._fire_faults(t)
            arm = self.arm
            if self._changes and t >= self._changes[0].at_s - TIME_EPS:
                while self._changes and t >= self._changes[0].at_s - TIME_EPS:
                    self._changes.pop(0)
                # The body is attached at the start of this tick: its weight and inertia act over the tick.
                self._payload = self.scenario.payload_at(t + TIME_EPS)
                arm.set_true_payload(self._payload)
            checked = arm.step(t)
            if arm.failure:
                self.ur.stop_reason, arm.failure = arm.failure, ""
            ur = self.ur
            if not checked and not ur.protective and not ur.emergency:
                reason = arm.limit_violation()
                if reason:
                    self._protective_stop_locked(reason)
            burst = faults.spike_burst(t, self.sensor.spike_sizes) if faults.wrench_faults else None
            self.sensor.draw(t, burst)
            self._pending = True
            if self._skew is not None:
                self._flush()
            if publish:
                self._flush()
                return self._snap
            return None

    def _fire_faults(self, t: float) -> None:
        for kind, reason in self.faults.events(t):
            if kind == PROTECTIVE_STOP:
                self._protective_stop_locked(reason)
            elif kind == DISCONNECT:
                self._disconnect_locked()
            else:  # the link comes back (readouts live again); the stopped motion does not resume
                self.ur.connected = True

    def late_cycle_delay(self, t: float | None = None) -> float:
        """Extra time (s) a control period takes at sim time ``t`` under a ``late_cycles`` fault, else 0."""
        return self.faults.late_cycle_delay(self.time if t is None else t)

    def _protective_stop_locked(self, reason: str) -> None:
        self.ur.protective_stop(reason, self.time)
        self.arm.stop(PROTECTIVE_STOP_DECEL)

    def _disconnect_locked(self) -> None:
        self.ur.connected = False
        # The control script dies with the connection: the robot stops its motion.
        self.arm.stop(PROTECTIVE_STOP_DECEL)

    # ------------------------------------------------------------------------------------------ readings
    def _sense(self, first: bool = False) -> tuple[Any, ...]:
        """The arm's instant, the sensor's errors and the wrench faults of this tick → the published readings."""
        t = self.time
        inst = self.arm.sense(t)
        wrench = inst.wrench
        if self._skew is not None:
            self._skew.record(t, inst.rot, wrench)
            wrench = self._skew.read(t, inst.rot)
        # The crosstalk follows the joints' actual motion (the MuJoCo arm's, not the servo reference).
        raw, force = self.sensor.read(wrench, inst.rot, inst.twist[:3], self.arm.qd, first, joint_position=self.arm.q)
        if self.faults.wrench_faults:
            raw, force = self.faults.corrupt(t, raw, force)
        pose = np.concatenate([inst.pos, matrix_to_rotvec(inst.rot)])
        return t, pose, inst.twist, inst.accel, raw, force, inst.external  # twist and accel are fresh copies

    def _publish(self, t: float, pose: NDArray[np.float64], twist: NDArray[np.float64], acc: NDArray[np.float64],
                 raw: NDArray[np.float64], force: NDArray[np.float64], ext: NDArray[np.float64]) -> None:
        if not self.ur.connected and hasattr(self, "_snap"):
            return  # ur_rtde getters keep returning the last values received
        arm = self.arm
        # The arm replaces q, q̇, q̈ with new arrays every tick and never writes into them: the snapshot can hold
        # them without copies (readouts hand out copies).
        target, target_q, target_qd = arm.targets(pose, self.time)
        self._snap = SimSnapshot(
            time=t, q=arm.q, qd=arm.qd, qdd=arm.qdd_now,
            tcp_pose=pose, tcp_speed=twist, tcp_acceleration=acc, target_tcp_pose=target,
            tcp_force=force, ft_raw_wrench=raw, true_external_wrench=ext,
            protective_stopped=self.ur.protective, emergency_stopped=self.ur.emergency,
            target_q=target_q, target_qd=target_qd,
        )

    def _zero_locked(self) -> None:
        """``offset_T`` such that the noise-free compensated reading is zero now (held in the sensor frame)."""
        inst = self.arm.sense(self.time)
        wrench = inst.wrench if self._skew is None else self._skew.read(self.time, inst.rot)
        self.sensor.zero(wrench, inst.rot, inst.twist[:3], self.arm.qd, joint_position=self.arm.q)
