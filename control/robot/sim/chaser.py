"""The chaser's probe striking the mock-up through MuJoCo's contact model (scenario ``chaser:``). No I/O.

Geometry, fixed when the mock-up is at rest at the start (flange rotation ``R₀``, origin ``o₀``, CoM
``c₀ = o₀ + R₀ c``), world axes, ``d`` the unit approach direction:

* the contact face: a plate on the mock-up whose outer face passes through ``f = c₀ + offset − face_distance·d``
  with outward normal ``−d`` (a box geom of the mock-up body, fixed in ``{T}``);
* the probe: a sphere of radius ``ρ`` on a slide joint along ``d``, its centre at ``f − ρ d + s(t) d`` with the
  travel ``s(t) = v (t − t_touch)`` until ``t_touch + stroke_s``, then held or driven back at ``v``
  (:func:`probe_travel`). It touches the face of the mock-up at rest at ``t_touch``.

The probe is kinematic (an infinitely massive chaser): before every MuJoCo step its slide joint is set to
``(s(t), ṡ(t))``, so the contact's relative velocity includes the probe's (a mocap body would carry no velocity
and the contact damping would act on the target's absolute speed). Its body is massive (1e4 kg) so the solver
gives the probe nothing measurable within a step.

Stiffness and damping in MuJoCo: with a negative ``solref = (−k, −b)`` MuJoCo's soft contact makes the normal
relative acceleration ``a = −b ṙ − k r`` (impedance ``d`` close to 1, ``solimp = (d, d, …)``; the ``d`` scaling cancels
in MuJoCo's direct parameterisation). That is an acceleration, so ``k`` and ``b`` are per unit effective mass:
the physical contact ``F = K δ + D δ̇`` (N/m, N·s/m) needs ``k = K·A``, ``b = D·A`` with
``A = j M⁻¹ jᵀ`` the contact's inverse effective mass, ``j = nᵀ (J_target(p) − J_probe(p))`` at the contact point.
:class:`ProbeDriver` sets the pair's ``solref`` from ``A`` before every step (``A`` of the arm changes with its pose;
of a free body with its orientation), so the same ``K, D`` hold on the arm and on the free reference body.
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
PROBE_MASS = 1.0e4  # kg: the kinematic probe's body (its state is prescribed every step)
PLATE_HALF_SIZE = 0.13  # m: half side of the contact face
PLATE_HALF_THICKNESS = 0.0025  # m
IMPEDANCE = 0.9999  # MuJoCo solimp d: the soft contact's acceleration follows its reference to 1e-4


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

    def contact_pair(self) -> str:
        """The one contact the model has: face against probe (frictionless: normal only, ``condim 1``)."""
        ch = self.params
        cond = 3 if ch.friction > 0.0 else 1
        mu = max(ch.friction, 1e-6)
        return (f'<contact><pair geom1="{PLATE_GEOM}" geom2="{PROBE_GEOM}" condim="{cond}" '
                f'friction="{mu} {mu} 0.005 0.0001 0.0001" solref="-1 -0" '
                f'solimp="{IMPEDANCE} {IMPEDANCE} 0.001 0.5 2"/></contact>')


def _fmt(values: NDArray[np.float64]) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.asarray(values, dtype=float).ravel())


class ProbeDriver:
    """Drives the kinematic probe and keeps the contact's physical ``K, D`` in a compiled model (see module doc)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: ChaserParams, target_body: int) -> None:
        self.model, self.data, self.params = model, data, params
        joint = model.joint(PROBE_JOINT)
        self._qpos = int(joint.qposadr[0])
        self._dof = int(joint.dofadr[0])
        self._target = target_body
        self._probe = model.body(PROBE_BODY).id
        self._plate = model.geom(PLATE_GEOM).id
        self._jac_t = np.zeros((3, model.nv))
        self._jac_p = np.zeros((3, model.nv))
        self._minv_j = np.zeros((1, model.nv))

    def set_probe(self, t: float) -> None:
        """The probe's prescribed state at ``t`` (s): travel from the start pose is ``s(t) − s(0)``."""
        s, sd = probe_travel(self.params, t)
        s0, _ = probe_travel(self.params, 0.0)
        self.data.qpos[self._qpos] = s - s0
        self.data.qvel[self._dof] = sd

    def inverse_effective_mass(self) -> float:
        """``A = j M⁻¹ jᵀ`` (1/kg) along the face normal at the probe's tip, from the last computed kinematics."""
        m, d = self.model, self.data
        normal = d.geom_xmat[self._plate].reshape(3, 3)[:, 2]
        tip = d.xpos[self._probe] + self.params.radius * self.params.direction
        mujoco.mj_jac(m, d, self._jac_t, None, tip, self._target)
        mujoco.mj_jac(m, d, self._jac_p, None, tip, self._probe)
        j = (normal @ (self._jac_t - self._jac_p)).reshape(1, -1)
        mujoco.mj_solveM(m, d, self._minv_j, j)
        return float((j @ self._minv_j.T)[0, 0])

    def before_step(self, t: float) -> None:
        """Call before each ``mj_step`` at its start time ``t`` (s): the probe's state and the pair's ``solref``."""
        self.set_probe(t)
        a = self.inverse_effective_mass()
        self.model.pair_solref[0] = (-self.params.stiffness * a, -self.params.damping * a)

    def contact_force(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The probe's force on the mock-up (N, world) and its point (m, world) at the last evaluated instant;
        zeros when they do not touch."""
        m, d = self.model, self.data
        total, point = np.zeros(3), np.zeros(3)
        local = np.zeros(6)
        for i in range(d.ncon):
            con = d.contact[i]
            if {int(con.geom[0]), int(con.geom[1])} != {self._plate, m.geom(PROBE_GEOM).id}:
                continue
            mujoco.mj_contactForce(m, d, i, local)
            frame = con.frame.reshape(3, 3)  # rows: the contact normal (geom1 → geom2) and tangents
            f = frame.T @ local[:3]  # on geom2 (the probe) from geom1 (the face)
            if int(con.geom[0]) == self._plate:
                f = -f
            total += f
            point = con.pos.copy()
        return total, point
