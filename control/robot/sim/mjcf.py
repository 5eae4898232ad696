"""The MuJoCo model (MJCF) of the UR10e carrying the mock-up, generated from the project's one set of arm numbers.

Everything geometric and inertial comes from :func:`trajectories.ur10e.build_model` (UR's DH parameters, link
masses and CoMs and the link inertias defined there), so the MuJoCo arm and the pinocchio arm are the same arm:

* body ``link{i}`` sits at pinocchio's ``jointPlacements[i]`` in its parent and turns about its local z
  (a ``hinge``); its ``inertial`` is pinocchio's ``inertias[i]`` (mass, CoM, ``fullinertia`` about the CoM),
  or, with ``ArmModel.link_masses`` (the plant's true masses, unlike the nominal ones of the servo's
  feed-forward), that CoM with the mass ``m_i'`` and the inertia scaled by ``m_i'/m_i``;
* body ``mockup`` is welded to ``link6`` (a child body with no joint) at the flange ``tool0``: its frame is
  ``{T}``, its inertial the scenario's true mass, CoM and full inertia (``{T}`` axes, about the CoM);
* site ``ft`` at the mock-up's origin (the flange, ``{T}`` axes) carries a ``force`` + ``torque`` sensor pair:
  what the mock-up subtree and its parent exchange across the flange (sign and frame: :mod:`control.robot.sim.mujoco_arm`),
  then the site's motion in world axes (:data:`SITE_MOTION_SENSORS`: ``framelinvel``, ``frameangvel``,
  ``framelinacc``, ``frameangacc``; the linear acceleration is MuJoCo's, which counts gravity as an upward
  acceleration, ``a − g``), all twelve following the pair in ``sensordata``;
* per joint: Coulomb ``frictionloss`` (N·m), rotor ``armature`` (kg·m²) and two actuators, a position servo
  ``τ = k (u − q) − (d + b) q̇`` (``gainprm = k``, ``biasprm = [0, −k, −(d + b)]``; actuator ``j``) and the servo's
  feed-forward torque ``τ = τ_ff`` (actuator ``6 + j``): ``k`` the joint stiffness (N·m/rad), ``d`` the servo
  damping and ``b`` the viscous joint friction (N·m·s/rad), both on the joint's own speed (the controller adds
  ``d q̇_r`` through ``u``). :class:`control.config.ArmModel` holds the numbers. Both are *integrator* actuators:
  the force acts on the activation (``act = u`` and ``act = τ_ff``), which MuJoCo's step advances by
  ``h·ctrl``, so a set-point that moves along a line is a single ``mj_step`` of several sub-steps with ``ctrl``
  its slope (:meth:`control.robot.sim.mujoco_arm.MujocoArm.step`).

The integrator is MuJoCo's semi-implicit ``Euler`` with every velocity term explicit (no joint ``damping``,
which Euler would treat implicitly): then ``data.qacc``, from which MuJoCo's sensors are computed, is exactly the
acceleration the step applies, ``q̇⁺ = q̇ + h q̈`` and ``q⁺ = q + h q̇⁺``, so the F/T reading belongs to the motion
that is logged (the second difference of the positions). ``implicitfast`` would not: its integrated acceleration
is ``(M + h D)⁻¹ f`` while the sensors use ``M⁻¹ f``, a gap of ``h D / M`` (5× for Menagerie's servo damping of
500 N·m·s/rad on a wrist of 0.1 kg·m²). Stability of the explicit velocity terms needs ``(d + b) h < 2 M``; the
config checks it with ``M`` at the scenario's ``initial_q`` (``control.config.check_arm_stability``).

Gravity is :data:`trajectories.frames.GRAVITY`. Pure: builds a string and compiles it, no I/O.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from control.config import ArmModel
from control.payload import InertialParams
from trajectories.frames import GRAVITY
from trajectories.ur10e import build_model



class ChaserParts(Protocol):
    """What the model takes of a chaser (:class:`control.robot.sim.chaser.ChaserGeometry`): its MJCF pieces."""

    def plate_geom(self) -> str: ...
    def probe_body(self) -> str: ...


MOCKUP_BODY = "mockup"
FT_SITE = "ft"
FORCE_SENSOR = "ft_force"
TORQUE_SENSOR = "ft_torque"
SITE_MOTION_SENSORS = ("framelinvel", "frameangvel", "framelinacc", "frameangacc")
"""The site's ``[v, ω]`` and ``[a − g, α]`` (world axes), after the F/T pair in ``sensordata``."""


def _fmt(values: NDArray[np.float64] | list[float] | tuple[float, ...]) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.asarray(values, dtype=float).ravel())


def mujoco_quat(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """MuJoCo quaternion ``[w, x, y, z]`` of a rotation matrix."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float))
    return np.array([q.w, q.x, q.y, q.z])


def _full_inertia(inertia: NDArray[np.float64]) -> str:
    """MJCF ``fullinertia`` order: ``Ixx Iyy Izz Ixy Ixz Iyz``."""
    i = np.asarray(inertia, dtype=float)
    return _fmt([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])


def _inertial(mass: float, com: NDArray[np.float64], inertia: NDArray[np.float64]) -> str:
    return f'<inertial pos="{_fmt(com)}" mass="{float(mass):.17g}" fullinertia="{_full_inertia(inertia)}"/>'


def build_mjcf(payload: InertialParams, joints: ArmModel, timestep_s: float = 0.001,
               chaser: ChaserParts | None = None) -> str:
    """MJCF text of the UR10e with the mock-up ``payload`` welded to its flange (see module docstring); with a
    ``chaser`` also its contact face on the mock-up, its probe and their contact (:mod:`control.robot.sim.chaser`)."""
    model = build_model()
    bodies = []
    for j in range(1, 7):
        placement = model.jointPlacements[j]
        inertia = model.inertias[j]
        i = j - 1
        if joints.link_masses is not None:
            scale = float(joints.link_masses[i]) / inertia.mass
            inertia = pin.Inertia(inertia.mass * scale, inertia.lever, inertia.inertia * scale)
        bodies.append(
            f'<body name="link{j}" pos="{_fmt(placement.translation)}" quat="{_fmt(mujoco_quat(placement.rotation))}">'
            f'{_inertial(inertia.mass, inertia.lever, inertia.inertia)}'
            f'<joint name="joint{j}" type="hinge" axis="0 0 1" '
            f'frictionloss="{joints.friction_coulomb[i]:.17g}" armature="{joints.armature[i]:.17g}"/>'
        )
    tool = model.frames[model.getFrameId("tool0")].placement
    mockup = (
        f'<body name="{MOCKUP_BODY}" pos="{_fmt(tool.translation)}" quat="{_fmt(mujoco_quat(tool.rotation))}">'
        f'{_inertial(payload.mass, payload.com, payload.inertia)}'
        f'<site name="{FT_SITE}" pos="0 0 0"/>{chaser.plate_geom() if chaser else ""}</body>'
    )
    tree = "".join(bodies) + mockup + "</body>" * 6
    actuators = "".join(
        f'<general name="servo{j + 1}" joint="joint{j + 1}" dyntype="integrator" gainprm="{joints.stiffness[j]:.17g}" '
        f'biastype="affine" biasprm="0 {-joints.stiffness[j]:.17g} '
        f'{-(joints.damping[j] + joints.friction_viscous[j]):.17g}"/>'
        for j in range(6)
    ) + "".join(f'<general name="feed_forward{j + 1}" joint="joint{j + 1}" dyntype="integrator" gainprm="1"/>'
                for j in range(6))
    return (
        '<mujoco model="ur10e_mockup">'
        f'<option timestep="{float(timestep_s):.17g}" gravity="{_fmt(GRAVITY)}" integrator="Euler"/>'
        f"<worldbody>{tree}{chaser.probe_body() if chaser else ''}</worldbody>"
        f"<actuator>{actuators}</actuator>"
        f'<sensor><force name="{FORCE_SENSOR}" site="{FT_SITE}"/><torque name="{TORQUE_SENSOR}" site="{FT_SITE}"/>'
        + "".join(f'<{kind} objtype="site" objname="{FT_SITE}"/>' for kind in SITE_MOTION_SENSORS)
        + "</sensor></mujoco>"
    )


def compile_model(payload: InertialParams, joints: ArmModel, timestep_s: float = 0.001,
                  chaser: ChaserParts | None = None) -> mujoco.MjModel:
    """Compiled :class:`mujoco.MjModel` of :func:`build_mjcf`."""
    return mujoco.MjModel.from_xml_string(build_mjcf(payload, joints, timestep_s, chaser))
