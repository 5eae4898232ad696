"""``engine: mujoco`` as an :class:`control.robot.sim.arm.ArmModel`: a dynamic arm following the kinematic arm's
joint motion under the UR's joint servo. No I/O.

The UR controller's trajectory generator (servoL/servoJ interpolation and set-point, moves, stops) is the
:class:`control.robot.sim.kinematic_arm.KinematicArm`; its joints ``(q_r, q̇_r)`` and each tick's constant ``q̈_r``
are the reference that :class:`control.robot.sim.mujoco_arm.MujocoArm` follows. Commands, modes and targets are the
reference's; the joints, the limit checks, the instant's ``q̈``, the flange's motion (MuJoCo's frame sensors at the
flange site) and its true wrench (MuJoCo's own F/T sensor pair) are the dynamic arm's actual state.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.robot.sim.kinematic_arm import KinematicArm
from control.robot.sim.motion import SERVO, ArmInstant

if TYPE_CHECKING:  # pragma: no cover - MuJoCo is imported only by a scenario that runs it (control.robot.sim.arm)
    from control.payload import InertialParams
    from control.robot.sim.mujoco_arm import MujocoArm


class FollowingArm:
    """The dynamic ``arm`` following the joint reference of ``reference`` (see the module docstring)."""

    def __init__(self, reference: KinematicArm, arm: "MujocoArm") -> None:
        self.reference = reference
        self.dynamic = arm
        self.kin = reference.kin
        self.q, self.qd = arm.q, arm.qd
        self.qdd_now = np.zeros(6)

    # ---- the reference's state and commands
    @property
    def mode(self) -> str:
        return self.reference.mode

    @property
    def move_failed(self) -> bool:
        return self.reference.move_failed

    @property
    def failure(self) -> str:
        return self.reference.failure

    @failure.setter
    def failure(self, reason: str) -> None:
        self.reference.failure = reason

    @property
    def reference_qd(self) -> NDArray[np.float64]:
        """The controller's joint speed (rad/s): the reference's, not the dynamic arm's."""
        return self.reference.qd

    @property
    def commanded_pose(self) -> NDArray[np.float64] | None:
        return self.reference.commanded_pose

    def servo_l(self, pose: NDArray[np.float64], time: float, lookahead: float, gain: float) -> bool:
        return self.reference.servo_l(pose, time, lookahead, gain)

    def servo_j(self, q: NDArray[np.float64], time: float, lookahead: float, gain: float) -> bool:
        return self.reference.servo_j(q, time, lookahead, gain)

    def move_j(self, q: NDArray[np.float64], speed: float, acceleration: float, now: float) -> bool:
        return self.reference.move_j(q, speed, acceleration, now)

    def move_l(self, pose: NDArray[np.float64], speed: float, acceleration: float, now: float) -> bool:
        return self.reference.move_l(pose, speed, acceleration, now)

    def stop(self, deceleration: float) -> None:
        self.reference.stop(deceleration)

    def hold(self) -> None:
        self.reference.hold()

    def set_configured_payload(self, mass: float, cog: ArrayLike, inertia: ArrayLike | None = None) -> None:
        self.dynamic.set_configured_payload(mass, cog, inertia)

    def set_true_payload(self, payload: "InertialParams") -> None:
        """The reference's pushes follow the new CoM; the dynamic arm carries the new body."""
        self.reference.set_true_payload(payload)
        self.dynamic.set_true_payload(payload)

    # ---- the tick and the actual state
    def step(self, t: float) -> bool:
        """The reference's tick, then the dynamic arm's over the same tick; the new joints are not yet checked."""
        ref = self.reference
        q_r, qd_r = ref.q, ref.qd
        ref.step(t)
        # The physical arm follows the reference that starts at (q_r, q̇_r) with this tick's constant q̈_r.
        pushes = ref.pushes
        acting = pushes and pushes.acting_within(t - ref.tick_s, t)
        self.dynamic.step(q_r, qd_r, ref.tick_qdd, pushes.wrench if acting else None)
        self.q, self.qd = self.dynamic.q, self.dynamic.qd
        return False

    def limit_violation(self) -> str:
        return self.reference.limits.violation(self.q, self.qd)

    def within_limits(self) -> bool:
        return self.reference.limits.within(self.q)

    def sense(self, t: float) -> ArmInstant:
        """The flange of the actual joints at this instant with MuJoCo's acceleration and F/T reading."""
        dynamic = self.dynamic
        rot, pos, twist, acc, wrench = dynamic.instant()  # MuJoCo's own kinematics and F/T pair of the instant
        self.qdd_now = dynamic.qdd
        pushes = self.reference.pushes
        ext = pushes.wrench(t, rot) if pushes else np.zeros(6)
        if dynamic.chaser is not None:  # the probe's contact is an external wrench on the mock-up too
            ext = ext + dynamic.contact_wrench()
        return ArmInstant(rot, pos, twist, acc, wrench, ext)

    def contact_reference(self) -> list[dict[str, object]]:
        """The scenario chaser's contact on the free mock-up (:meth:`control.robot.sim.mujoco_arm.ChaserStrike.reference`)."""
        return self.dynamic.chaser.reference() if self.dynamic.chaser is not None else []

    def targets(self, pose: NDArray[np.float64], now: float
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The reference's set-point in servo mode; otherwise its target pose with the actual joints."""
        target = self.reference.targets(pose, now)
        if self.reference.mode == SERVO:
            return target
        return target[0], self.q, self.qd
