"""Which arm motion model a scenario's simulator runs: ``engine: kinematic`` (default) or ``engine: mujoco``.

The kinematic engine's joints are its servo model's motion itself (no arm object). The MuJoCo engine puts a
:class:`control.robot.sim.mujoco_arm.MujocoArm` under the same servo model, state machine, faults and sensor: the servo's joint
motion becomes the reference that the dynamic arm's joint controller follows. Pure: no I/O.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from control.config import Scenario

if TYPE_CHECKING:  # pragma: no cover
    from control.robot.sim.mujoco_arm import MujocoArm


def make_arm(scenario: Scenario, tick_s: float) -> "MujocoArm | None":
    """The scenario's dynamic arm at rest at its ``initial_q``, or ``None`` for the kinematic engine."""
    if scenario.engine == "kinematic":
        return None
    if scenario.engine != "mujoco":
        raise ValueError(f"unknown simulator engine {scenario.engine!r}: use 'kinematic' or 'mujoco'")
    # Imported here so that the kinematic engine does not load MuJoCo; a missing mujoco fails loudly right here.
    from control.robot.sim.mujoco_arm import MujocoArm

    return MujocoArm(scenario.payload, scenario.arm, scenario.initial_q, tick_s=tick_s)
