"""The arm motion model's seam: what the engine (:mod:`control.robot.sim.engine`) asks of an arm, and which arm a
scenario runs. No I/O.

The engine keeps the UR state machine, the faults, the sensor and snapshot publishing; an :class:`ArmModel` owns the
motion (servoL/servoJ/moveL/moveJ/stop) and says where the flange is at the tick's end and what true wrench the
ideal sensor there would read (all SI, world axes, torque about the TCP). Two implement it (``docs/how-it-works/simulator.md``):

* ``engine: kinematic`` (default): :class:`control.robot.sim.kinematic_arm.KinematicArm`, the joints are the UR
  controller's servo and trajectory motion itself, and the wrench the rigid mock-up's
  ``sensor_wrench(payload, R, a_o, ω, α, w_ext)``;
* ``engine: mujoco``: :class:`control.robot.sim.following_arm.FollowingArm`, the same kinematic motion as the joint
  reference that a dynamic MuJoCo arm (:class:`control.robot.sim.mujoco_arm.MujocoArm`) follows under the UR's joint
  servo; joints, limits and readings are the dynamic arm's.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.config import Scenario
from control.payload import InertialParams
from control.robot.sim.following_arm import FollowingArm
from control.robot.sim.kinematic_arm import KinematicArm
from control.robot.sim.motion import ArmInstant
from control.robot.sim.pushes import OperatorPushes
from trajectories.ur10e import UR10eModel

__all__ = ["ArmInstant", "ArmModel", "make_arm"]


class ArmModel(Protocol):
    """What the engine needs from an arm motion model (all SI, world axes, torque about the TCP).

    State of the current instant: ``q``, ``qd`` (rad, rad/s; replaced, never written into), ``qdd_now`` (q̈ the
    readings of the instant use, set by :meth:`sense`), ``reference_qd`` (the controller's joint speed: equal to
    ``qd`` for the kinematic arm), ``mode`` (``motion.IDLE``, ``SERVO``, ``MOVE`` or ``STOP``), ``move_failed``,
    ``failure`` (why the arm aborted a motion by itself, "" otherwise; the engine reads and clears it). Commands
    return False when refused and raise :class:`control.robot.sim.motion.JointLimitError` for a target beyond a
    limit; the engine has already checked the UR state (connected, not stopped).
    """

    kin: UR10eModel
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd_now: NDArray[np.float64]
    mode: str
    move_failed: bool
    failure: str

    @property
    def reference_qd(self) -> NDArray[np.float64]: ...
    def servo_l(self, pose: NDArray[np.float64], time: float, lookahead: float, gain: float) -> bool: ...
    def servo_j(self, q: NDArray[np.float64], time: float, lookahead: float, gain: float) -> bool: ...
    def move_j(self, q: NDArray[np.float64], speed: float, acceleration: float, now: float) -> bool: ...
    def move_l(self, pose: NDArray[np.float64], speed: float, acceleration: float, now: float) -> bool: ...
    def stop(self, deceleration: float) -> None: ...
    def hold(self) -> None: ...
    def step(self, t: float) -> bool:
        """Advance one tick to time ``t``; True when the new joints were already checked against the limits."""
        ...
    def limit_violation(self) -> str: ...
    def within_limits(self) -> bool: ...
    def sense(self, t: float) -> ArmInstant: ...
    def targets(self, pose: NDArray[np.float64], now: float
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]: ...
    @property
    def commanded_pose(self) -> NDArray[np.float64] | None: ...
    def set_configured_payload(self, mass: float, cog: ArrayLike, inertia: ArrayLike | None = None) -> None:
        """setPayload / setTargetPayload (kg, m in ``{T}``, kg·m²): what a joint servo's feed-forward assumes."""
        ...
    def set_true_payload(self, payload: InertialParams) -> None:
        """The mock-up itself changed (a scenario's ``payload_change``): the true body the flange carries from now."""
        ...


def make_arm(scenario: Scenario, tick_s: float, stop_deceleration: float) -> ArmModel:
    """The scenario's arm at rest at its ``initial_q``: kinematic, or the MuJoCo arm following the kinematic one.
    The scenario's servo truth (``servo:``) is in the kinematic servo, so the MuJoCo arm's reference carries it too.

    ``stop_deceleration`` (rad/s²): the stop the arm starts itself (a moveL without IK on its path).
    """
    pushes = OperatorPushes(scenario.pushes, scenario.payload.com)
    truth = scenario.servo
    reference = KinematicArm(scenario.payload, pushes, scenario.initial_q, tick_s, stop_deceleration,
                             (truth.extra_delay_s, truth.bandwidth_hz) if truth.active else None)
    if scenario.engine == "kinematic":
        return reference
    if scenario.engine != "mujoco":
        raise ValueError(f"unknown simulator engine {scenario.engine!r}: use 'kinematic' or 'mujoco'")
    # Imported here so that the kinematic engine does not load MuJoCo; a missing mujoco fails loudly right here.
    from control.robot.sim.mujoco_arm import MujocoArm

    return FollowingArm(reference, MujocoArm(scenario.payload, scenario.arm, scenario.initial_q, tick_s=tick_s,
                                                  chaser=scenario.chaser))
