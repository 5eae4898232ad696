"""The chaser's probe striking the mock-up: MuJoCo's collision and a spring-dashpot (scenario ``chaser:``). No I/O.

Geometry, fixed for the mock-up held at the scenario's ``initial_q`` (flange rotation ``R₀``, origin ``o₀``, CoM
``c₀ = o₀ + R₀ c``), world axes, ``d`` the unit approach direction:

* the contact face: a plate on the mock-up whose outer face passes through ``f = c₀ + offset − face_distance·d``
  with outward normal ``−d`` (a box geom of the mock-up body, fixed in ``{T}``);
* the probe: a sphere of radius ``ρ`` on a slide joint along ``d``, its centre at ``f − ρ d + s(t) d`` with the
  travel ``s(t) = v (t − t_touch)`` until ``t_touch + stroke_s``, then held or driven back at ``v``
  (:func:`probe_travel`). It touches the face of the mock-up at rest at ``t_touch``.

The probe is kinematic (an infinitely massive chaser): before every MuJoCo step its slide joint is set to
``(s(t), ṡ(t))``; its body is light and its state prescribed, so nothing the contact does to it counts.

The contact: MuJoCo's collision (``mj_geomDistance`` of the face's box and the probe's sphere: the signed distance
``−δ`` and the nearest point ``p`` on the face) and a linear spring-dashpot that only pushes,

    F_n = max(0, K δ + D δ̇),   δ̇ = (v_probe − v_target(p))·d,   F = F_n d + μ F_n ŝ

(``ŝ`` the probe's slip over the face, regularised below :data:`FRICTION_SPEED`), applied to the target at ``p`` as
``xfrc_applied`` before every step (so the F/T sensor's pair sees it as it sees the pushes). MuJoCo's own soft
contact is not used for the force: it fixes the contact-space *acceleration* (``a = −b ṙ − k r`` per unit effective
mass whatever else acts), so on the arm it also cancels the servo's force, a contact far stiffer than ``K``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from control.config import ChaserParams
from control.robot.sim.mjcf import mujoco_quat

PLATE_GEOM = "contact_face"
PROBE_GEOM = "probe"
PROBE_BODY = "probe"
PROBE_JOINT = "probe_slide"
PROBE_MASS = 1.0  # kg: the kinematic probe's body (its state is prescribed every step)
PLATE_HALF_SIZE = 0.13  # m: half side of the contact face
PLATE_HALF_THICKNESS = 0.0025  # m
FRICTION_SPEED = 1.0e-3  # m/s: below this slip the Coulomb friction is proportional to it (no chatter at rest)


def probe_travel(ch: ChaserParams, t: float) -> tuple[float, float]:
    """The probe's travel ``s`` (m, along ``d``, 0 at the touch) and speed ``ṡ`` (m/s) at time ``t`` (s)."""
    t_end = ch.touch_s + ch.stroke_s
    if t <= t_end:
        return ch.speed * (t - ch.touch_s), ch.speed
    if ch.then == "hold":
        return ch.speed * ch.stroke_s, 0.0
    return ch.speed * (ch.stroke_s - (t - t_end)), -ch.speed


@dataclass(frozen=True)
class ChaserGeometry:
    """Where the face and the probe are (world axes, m) for a mock-up at rest with flange ``(R₀, o₀)``."""

    params: ChaserParams
    rotation: NDArray[np.float64]  # R₀, flange in world
    origin: NDArray[np.float64]  # o₀, m
    com: NDArray[np.float64]  # c, m in {T}

    @property
    def face_point(self) -> NDArray[np.float64]:
        """``f = c₀ + offset − face_distance·d`` (m, world)."""
        ch = self.params
        return self.origin + self.rotation @ self.com + ch.offset - ch.face_distance * ch.direction

    @property
    def probe_origin(self) -> NDArray[np.float64]:
        """The probe centre at travel 0, touching the face of the mock-up at rest (m, world)."""
        return self.face_point - self.params.radius * self.params.direction

    def plate_geom(self) -> str:
        """The contact face, a box geom of the mock-up body (position and orientation in ``{T}``)."""
        d_t = self.rotation.T @ self.params.direction  # d in {T}
        centre = self.rotation.T @ (self.face_point - self.origin) + PLATE_HALF_THICKNESS * d_t
        z = -d_t  # the plate's local z is the outward normal
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = np.cross(helper, z)
        x /= np.linalg.norm(x)
        frame = np.column_stack([x, np.cross(z, x), z])
        return (f'<geom name="{PLATE_GEOM}" type="box" size="{PLATE_HALF_SIZE} {PLATE_HALF_SIZE} '
                f'{PLATE_HALF_THICKNESS}" pos="{_fmt(centre)}" quat="{_fmt(mujoco_quat(frame))}" '
                'contype="0" conaffinity="0" mass="0"/>')

    def probe_body(self) -> str:
        """The probe: a sphere on a slide joint along ``d`` at its place at ``t = 0`` (a world body, no gravity)."""
        ch = self.params
        start = self.probe_origin + probe_travel(ch, 0.0)[0] * ch.direction  # slide joint 0 is the state at t = 0
        return (f'<body name="{PROBE_BODY}" pos="{_fmt(start)}" gravcomp="1">'
                f'<joint name="{PROBE_JOINT}" type="slide" axis="{_fmt(ch.direction)}"/>'
                f'<inertial pos="0 0 0" mass="{PROBE_MASS}" diaginertia="1 1 1"/>'
                f'<geom name="{PROBE_GEOM}" type="sphere" size="{ch.radius}" contype="0" conaffinity="0"/></body>')


def _fmt(values: NDArray[np.float64]) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.asarray(values, dtype=float).ravel())


class ProbeDriver:
    """Drives the kinematic probe and applies its contact force to the target in a compiled model (module doc)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: ChaserParams, target_body: int) -> None:
        self.model, self.data, self.params = model, data, params
        joint = model.joint(PROBE_JOINT)
        self._qpos = int(joint.qposadr[0])
        self._dof = int(joint.dofadr[0])
        self._target = target_body
        self._plate = model.geom(PLATE_GEOM).id
        self._probe = model.geom(PROBE_GEOM).id
        self._jac = np.zeros((3, model.nv))
        self._fromto = np.zeros(6)
        self._s0 = probe_travel(params, 0.0)[0]
        self.force = np.zeros(3)  # N, world: the probe's force on the target at the last instant
        self.point = np.zeros(3)  # m, world: where it acts (on the face)

    def set_probe(self, t: float) -> None:
        """The probe's prescribed state at ``t`` (s): the slide joint's travel from its place at ``t = 0``."""
        s, sd = probe_travel(self.params, t)
        self.data.qpos[self._qpos] = s - self._s0
        self.data.qvel[self._dof] = sd

    def contact(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The contact force on the target and its point (world) for the current state (kinematics updated here)."""
        m, d, ch = self.model, self.data, self.params
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        dist = mujoco.mj_geomDistance(m, d, self._plate, self._probe, ch.radius, self._fromto)
        if dist >= 0.0:
            return np.zeros(3), np.zeros(3)
        point = self._fromto[:3].copy()  # on the face
        outward = d.geom_xmat[self._plate].reshape(3, 3)[:, 2]
        mujoco.mj_jac(m, d, self._jac, None, point, self._target)
        v_target = self._jac @ d.qvel
        relative = d.qvel[self._dof] * ch.direction - v_target  # the probe's motion against the face's point
        normal = max(0.0, ch.stiffness * -dist + ch.damping * float(relative @ -outward))
        force = -outward * normal
        if ch.friction > 0.0 and normal > 0.0:
            slip = relative - float(relative @ outward) * outward  # the probe slides over the face: drags it along
            force += ch.friction * normal * slip / max(float(np.linalg.norm(slip)), FRICTION_SPEED)
        return force, point

    def before_step(self, t: float, add: bool = False) -> None:
        """Call before each ``mj_step`` (and before evaluating an instant) at its time ``t`` (s): the probe's state
        and the contact's force as ``xfrc_applied`` on the target (added to what is there with ``add``)."""
        self.set_probe(t)
        self.force, self.point = self.contact()
        d = self.data
        com = d.xipos[self._target]
        wrench = np.concatenate([self.force, np.cross(self.point - com, self.force)]) if np.any(self.force) \
            else np.zeros(6)
        if add:
            d.xfrc_applied[self._target] += wrench
        else:
            d.xfrc_applied[self._target] = wrench
