"""The kinematic arm of the simulated UR10e (``engine: kinematic``, an :class:`control.robot.sim.arm.ArmModel`):
joints under servo, move and stop commands exactly as the UR controller plans them, and the true wrench the rigid
mock-up puts on the flange. No I/O. It is also the joint reference the MuJoCo arm follows (``engine: mujoco``).

* servoL / servoJ: :class:`control.robot.sim.servo.JointServo` (interpolated target, set-point, joint tracking);
* moveJ / moveL: a trapezoidal profile of the path parameter (:class:`Profile`), executed exactly; moveL goes
  straight in position and along the geodesic ``R(s) = exp(s·log(R₁R₀ᵀ))·R₀`` in orientation;
* servoStop / protective stop: all joints decelerate in proportion (a straight line in joint space) at the given
  rate and reach rest together;
* integration exact for the tick's constant ``q̈``: ``q⁺ = q + h q̇ + ½h² q̈``, ``q̇⁺ = q̇ + h q̈``;
* the flange's wrench: the rigid mock-up's gravity and inertial reaction plus the operator's pushes,
  ``sensor_wrench(payload, R, a_o, ω, α, w_ext)`` with ``a_o, α`` the classical acceleration of the instant from
  ``(q, q̇, q̈)``; ``q̈`` there is the mean of the constant accelerations of the ticks before and after it (what a
  central second difference of the positions gives), a move's exact ``q̈`` from its profile.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from control.payload import InertialParams, sensor_wrench
from control.robot.sim.motion import IDLE, MOVE, SERVO, STOP, ArmInstant, JointLimitError, JointLimits, flange_motion
from control.robot.sim.pushes import OperatorPushes
from control.robot.sim.servo import JointServo
from trajectories.frames import GRAVITY, matrix_to_rotvec
from trajectories.ur10e import IKError, UR10eModel

SERVO_IK_TOLERANCE = 1e-8
"""IK residual accepted for a servo target (m and rad): 10 nm, far below the UR10e's ±50 µm repeatability."""


class Profile:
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


class KinematicArm:
    """Joints that follow their commands exactly as the UR controller's trajectory generator plans them, carrying a
    rigid mock-up ``payload`` pushed by ``pushes`` (see the module docstring).

    Args:
        payload: the true mock-up (mass, CoM in {T}, inertia about the CoM).
        pushes: the operator's pushes.
        q0: initial joints (rad).
        tick_s: the controller tick (s).
        stop_deceleration: joint deceleration of a stop the arm starts itself (moveL without IK on its path) (rad/s²).
        servo_truth: ``(extra delay s, bandwidth Hz or None)`` of the servo against its model (the scenario's
            ``servo:``), or None.
    """

    def __init__(self, payload: InertialParams, pushes: OperatorPushes, q0: ArrayLike, tick_s: float,
                 stop_deceleration: float, servo_truth: tuple[float, float | None] | None = None) -> None:
        self.kin = UR10eModel()
        self.tick_s = float(tick_s)
        self.payload = payload
        self.pushes = pushes
        self.limits = limits = JointLimits(self.kin)
        self._pos_min, self._pos_max = limits.pos_min, limits.pos_max
        self.q = np.asarray(q0, dtype=float).copy()
        self.qd = np.zeros(6)
        self._qdd = np.zeros(6)  # the last tick's constant acceleration (what moved the joints over it)
        self._qdd_exact: NDArray[np.float64] | None = None  # a move's exact q̈ at the tick's end instant
        self.qdd_now = np.zeros(6)  # q̈ at the instant of the published tick (what the readings use)
        self.mode = IDLE
        self.servo = JointServo(self.tick_s, self.q, limits.pos_min_list, limits.pos_max_list,
                                limits.speed_max_list, servo_truth)
        self._target_pose: NDArray[np.float64] | None = None
        self._stop_decel = float(stop_deceleration)
        self._abort_decel = float(stop_deceleration)
        self._move: dict[str, Any] | None = None
        self.move_failed = False
        self.failure = ""

    # ---- servo
    def servo_l(self, pose: NDArray[np.float64], time: float, lookahead: float, gain: float) -> bool:
        """The IK solution nearest the previous target (or the current joints) becomes the stream's joint target."""
        servo = self.servo
        if self.mode == SERVO:
            # Warm start: the previous target extrapolated by the last change (a streamed target moves smoothly),
            # so one Newton step usually lands within the 10 nm / 10 nrad tolerance.
            seed = 2.0 * servo.q_cmd - servo.q_cmd_prev
        else:
            seed = self.q
        try:
            q_c = self.kin.ik(pose, seed, tolerance=SERVO_IK_TOLERANCE, max_iterations=20)
        except IKError:
            if self.mode != SERVO:
                return False
            try:  # the extrapolation overshot into trouble: retry from the previous target
                q_c = self.kin.ik(pose, servo.q_cmd, tolerance=SERVO_IK_TOLERANCE, max_iterations=30)
            except IKError:
                return False
        if not self.limits.within_positions(q_c):
            raise JointLimitError("servoL target beyond a joint position limit")
        self._stream(q_c, pose, time, lookahead, gain)
        return True

    def servo_j(self, q: NDArray[np.float64], time: float, lookahead: float, gain: float) -> bool:
        if np.any(q < self._pos_min) or np.any(q > self._pos_max):
            raise JointLimitError("servoJ target beyond a joint position limit")
        self._stream(q, self.kin.fk_pose(q), time, lookahead, gain)
        return True

    def _stream(self, q_c: NDArray[np.float64], pose: NDArray[np.float64], time: float, lookahead: float,
                gain: float) -> None:
        servo = self.servo
        if (lookahead, gain) != servo.args:
            servo.set_params(lookahead, gain)
        servo.q_cmd_prev = servo.q_cmd if self.mode == SERVO else q_c
        servo.q_cmd = q_c
        self._target_pose = pose
        if self.mode != SERVO:
            servo.start(self.q, self.qd)
        self.mode = SERVO
        servo.start_segment(q_c, time)
        self._move = None

    @property
    def commanded_pose(self) -> NDArray[np.float64] | None:
        """The last pose streamed with servoL (or FK of the last servoJ target); None outside servo mode."""
        target = self._target_pose
        return None if target is None or self.mode != SERVO else target.copy()

    # ---- moves
    def move_j(self, q: NDArray[np.float64], speed: float, acceleration: float, now: float) -> bool:
        """A joint move, the largest joint move limited to ``speed`` (rad/s) and ``acceleration`` (rad/s²)."""
        if np.any(q < self._pos_min) or np.any(q > self._pos_max):
            return False
        q0 = self.q.copy()
        dist = float(np.max(np.abs(q - q0)))
        self.move_failed = False
        if dist < 1e-12:
            self.mode = IDLE
            return True
        self._move = {"kind": "j", "q0": q0, "dq": q - q0, "t0": now,
                      "profile": Profile(speed / dist, acceleration / dist)}
        self.mode = MOVE
        return True

    def move_l(self, pose: NDArray[np.float64], speed: float, acceleration: float, now: float) -> bool:
        """A straight-line TCP move, translation limited to ``speed``/``acceleration`` (m/s, m/s²), rotation to the
        same numbers in rad/s and rad/s²; False when the end pose has no IK solution near the current joints."""
        try:
            q_end = self.kin.ik(pose, self.q)
        except IKError:
            return False
        if np.any(q_end < self._pos_min) or np.any(q_end > self._pos_max):
            return False
        r0, p0 = self.kin.fk(self.q)
        r1 = pin.exp3(pose[3:])
        dp = pose[:3] - p0
        dth = pin.log3(r1 @ r0.T)
        length = max(float(np.linalg.norm(dp)), float(np.linalg.norm(dth)))
        self.move_failed = False
        if length < 1e-12:
            self.mode = IDLE
            return True
        self._move = {"kind": "l", "r0": r0, "p0": p0, "dp": dp, "dth": dth, "t0": now,
                      "profile": Profile(speed / length, acceleration / length), "q_end": q_end}
        self.mode = MOVE
        return True

    # ---- stops
    def stop(self, deceleration: float) -> None:
        """Decelerate all joints together at ``deceleration`` (rad/s²) to rest; a move in progress has failed."""
        if self.mode == MOVE:
            self.move_failed = True
        self._move = None
        self._target_pose = None
        self._stop_decel = max(float(deceleration), 1e-3)
        self.mode = STOP if float(np.max(np.abs(self.qd))) > 0.0 else IDLE

    def hold(self) -> None:
        """Target the current joints (a protective stop was cleared)."""
        self.servo.hold(self.q)

    def _stop_accel(self) -> tuple[NDArray[np.float64], bool]:
        """The next stopping tick's ``q̈ = −q̇·a/max|q̇|`` and whether that tick ends at rest."""
        qd = self.qd
        peak = float(np.max(np.abs(qd)))
        a = self._stop_decel
        if peak <= a * self.tick_s:
            return -qd / self.tick_s, True
        return qd * (-a / peak), False

    def _stop_step(self, h: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        q, qd = self.q, self.qd
        qdd, last = self._stop_accel()
        if last:
            self.mode = IDLE
        return q + h * qd + (0.5 * h * h) * qdd, qd + h * qdd, qdd

    # ---- the tick
    def step(self, t: float) -> bool:
        h = self.tick_s
        mode = self.mode
        self._qdd_exact = None
        checked = False
        if mode == SERVO:
            q_new, qd_new, qdd = self.servo.step(self.q, self.qd)
            checked = self.servo.within  # the servo loop already compared the new joints with the limits
        elif mode == MOVE:
            q_new, qd_new, qdd = self._move_step(t)
        elif mode == STOP:
            q_new, qd_new, qdd = self._stop_step(h)
        else:
            q_new, qd_new, qdd = self.q, self.qd, np.zeros(6)
        self.q, self.qd, self._qdd = q_new, qd_new, qdd
        self.servo.invalidate()  # the next servo tick starts from the new state
        return checked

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
                q_new = mv["q_end"] if done else self.kin.ik(pose, self.q, tolerance=1e-10)
            except IKError:
                self.move_failed = True
                self.failure = "moveL: no IK solution along the path"
                self.stop(self._abort_decel)
                return self._stop_step(h)
            twist = np.concatenate([sd * mv["dp"], sd * mv["dth"]])
            jac = self.kin.jacobian(q_new)
            qd_new = np.linalg.solve(jac, twist)
            # q̈ over the tick: the change of q̇ across it. At the instant: the set-point's classical acceleration
            # [s̈·Δp, s̈·Δθ] (a fixed rotation axis) = J q̈ + (J̇ q̇), solved for q̈.
            qdd = (qd_new - self.qd) / h
            if done:
                self._qdd_exact = np.zeros(6)
            else:
                drift = self.kin.tcp_acceleration(q_new, qd_new, np.zeros(6))
                accel = np.concatenate([sdd * mv["dp"], sdd * mv["dth"]])
                self._qdd_exact = np.linalg.solve(jac, accel - drift)
        self._target_pose = None
        if done:
            self.mode = IDLE
            self._move = None
            qd_new = np.zeros(6)
        return q_new, qd_new, qdd

    @property
    def tick_qdd(self) -> NDArray[np.float64]:
        """The last tick's constant joint acceleration (rad/s²): what moved the joints over it."""
        return self._qdd

    # ---- limits
    @property
    def reference_qd(self) -> NDArray[np.float64]:
        """The controller's joint speed: the joints' own (rad/s)."""
        return self.qd

    def within_limits(self) -> bool:
        return self.limits.within(self.q)

    def limit_violation(self) -> str:
        """Why the joints are beyond a position range or faster than a speed limit ("" when they are not)."""
        return self.limits.violation(self.q, self.qd)

    # ---- the instant
    def _instant_qdd(self) -> NDArray[np.float64]:
        """Joint acceleration at the instant of the last tick's end: the mean of the constant ``q̈`` of the ticks
        before and after it, ``(q(t+h) − 2q(t) + q(t−h))/h² = (q̈_before + q̈_after)/2``. The tick after is known
        now (servo and stop accelerations depend only on the state of this instant); a command changing the mode
        after the reading changes the tick after, as on the robot. A move's q̈ comes from its profile."""
        if self._qdd_exact is not None:
            return self._qdd_exact
        mode = self.mode
        if mode == SERVO:
            after = np.array(self.servo.plan(self.q, self.qd)[4])
        elif mode == STOP:
            after = self._stop_accel()[0]
        elif mode == IDLE:
            return 0.5 * self._qdd
        else:  # pragma: no cover - a move always sets its exact q̈
            return self._qdd
        return 0.5 * (self._qdd + after)

    def sense(self, t: float) -> ArmInstant:
        """The flange at this instant (``q, q̇`` and the instant's ``q̈``, stored as ``qdd_now``) with the true wrench
        on it, one pinocchio pass."""
        self.qdd_now = qdd = self._instant_qdd()
        rot, pos, twist, acc = flange_motion(self.kin, self.q, self.qd, qdd)
        pushes = self.pushes
        ext = pushes.wrench(t, rot) if pushes else np.zeros(6)
        wrench = sensor_wrench(self.payload, rot, acc[:3], twist[3:], acc[3:], ext if pushes else None, GRAVITY)
        return ArmInstant(rot, pos, twist, acc, wrench, ext)

    def targets(self, pose: NDArray[np.float64], now: float
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(target_TCP_pose, target_q, target_qd)`` as RTDE reports them: the servo's set-point in servo mode,
        the move's current set-point in a move, else the actual ``pose`` and joints."""
        if self.mode == SERVO:
            target_q, target_qd = np.array(self.servo.q_s), np.array(self.servo.qd_s)
            return self._pose_of(target_q), target_q, target_qd
        target = self._move_target_pose(now) if self.mode == MOVE and self._move is not None else pose.copy()
        return target, self.q, self.qd

    def _pose_of(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Flange pose of joints ``q`` (one pinocchio pass; ``fk_pose`` costs 5× more), its rotation vector by the
        logarithm that stays accurate near π (the home orientation is a half-turn)."""
        kin = self.kin
        pin.forwardKinematics(kin.model, kin.data, q)
        placement = pin.updateFramePlacement(kin.model, kin.data, kin.tool_frame)
        return np.concatenate([placement.translation, matrix_to_rotvec(placement.rotation)])

    def _move_target_pose(self, now: float) -> NDArray[np.float64]:
        mv = self._move
        assert mv is not None
        s = mv["profile"].at(now - mv["t0"])[0]
        if mv["kind"] == "j":
            return self.kin.fk_pose(mv["q0"] + s * mv["dq"])
        r = pin.exp3(s * mv["dth"]) @ mv["r0"]
        return np.concatenate([mv["p0"] + s * mv["dp"], matrix_to_rotvec(r)])

    def set_true_payload(self, payload: InertialParams) -> None:
        """A body was attached to the mock-up: the wrench from the next reading on is the combined body's, and a
        push without a point goes through its CoM."""
        self.payload = payload
        self.pushes.set_com(payload.com)

    def set_configured_payload(self, mass: float, cog: ArrayLike, inertia: ArrayLike | None = None) -> None:
        """The payload the controller was told (setPayload / setTargetPayload): the kinematic arm follows its
        commands exactly and has no feed-forward to use it for."""
