"""The dynamic UR10e: MuJoCo integrates the arm and the mock-up under the UR's joint servo (no I/O).

:class:`MujocoArm` is an *arm motion model*: given the controller's joint reference of each control tick (what the
kinematic servo model of :mod:`control.robot.sim.engine` produces from servoL/servoJ/moveL/moveJ/stop), it advances the
physical arm and reports its actual ``q, q̇, q̈`` and the true flange wrench of the instant at the tick's end.

The joint controller, per joint, at every MuJoCo step (``timestep_s`` ≤ 1 ms, sub-stepped under the tick)::

    τ = k (q_r − q) + d (q̇_r − q̇) − b q̇ + τ_ff,      τ_ff = g_cfg(q_r) + C_cfg(q_r, q̇_r) q̇_r

``(q_r, q̇_r)`` is the reference at that instant (constant ``q̈_r`` over the tick, as the servo model integrates
it); ``g_cfg + C_cfg q̇`` the gravity and velocity terms of the arm's rigid-body dynamics *with the configured
payload* (setPayload), not the true one, so a wrong setPayload leaves a tracking error ``≈ k⁻¹ Δτ``. There is no
acceleration feed-forward (as in the kinematic servo model): the reference's ``q̈_r`` steps at every tick, and a
torque that steps would make the instant's acceleration, and so the F/T reading, ambiguous at the tick's end;
everything here is continuous in time. The arm trails an accelerating reference by ``≈ k⁻¹ M q̈_r``. ``k`` is the joint
stiffness (N·m/rad): an external load bends the arm by ``δq = k⁻¹ Jᵀ F`` before anything else answers. Coulomb and
viscous joint friction (``b``) are not compensated. In MuJoCo the servo is a
position actuator with ``u = q_r + (d/k) q̇_r`` and a motor with ``τ_ff`` (:mod:`control.robot.sim.mjcf`).

MuJoCo does the sub-steps itself: both actuators act on their *activation*, which its step advances by ``h·ctrl``.
Over a tick ``u(s) = A + B s + ½ C s²`` (``A = q_r + (d/k) q̇_r``, ``B = q̇_r + (d/k) q̈_r``, ``C = q̈_r``) and
``τ_ff(s)`` is linear between the tick's ends, so one ``mj_step`` of two sub-steps of length ``h`` from
``act = [u(0), τ_ff(0)]`` with ``ctrl = [(u(h) − u(0))/h, τ̇_ff]`` applies exactly ``u(0), u(h)`` and
``τ_ff(0), τ_ff(h)``, the values at the sub-steps' starts (Euler's forces are those of a step's start). Ticks
of more sub-steps are stepped two at a time; a push or a chaser, sampled at every sub-step, one at a time. The
sensors are switched off during the sub-steps (nothing reads them there) and computed for the tick's end instant.

Pushes enter as ``xfrc_applied`` on the mock-up (MuJoCo applies it at the body's CoM; :meth:`MujocoArm.step` takes
the wrench about the TCP and moves it there). The F/T reading is MuJoCo's own ``force`` + ``torque`` sensor pair at
the flange site, computed from MuJoCo's dynamics of the instant.

A scenario's chaser (``chaser:``, :class:`ChaserStrike`) adds its contact face to the mock-up and its probe after the
arm's six joints (the arm reads and writes only those, :data:`ARM_DOF`); the probe's force joins the pushes'
``xfrc_applied`` on the mock-up before every MuJoCo step (:mod:`control.robot.sim.chaser`).

Sign and frame (the one conversion, :func:`flange_wrench_from_sensor`): MuJoCo's sensors report the interaction
force *on the site's body (the mock-up) from its parent* (the flange), in the site frame, torque about the site.
The project's wrench is the one the mock-up exerts *on* the flange, world axes, about the TCP (the site): Newton's
third law flips the sign and ``R`` rotates it, ``w = −[R f, R τ]``.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from control.config import ArmModel, ChaserParams
from control.robot.sim.mjcf import FORCE_SENSOR, FT_SITE, MOCKUP_BODY, TORQUE_SENSOR, compile_model, mujoco_quat
from control.payload import InertialParams, cross3
from trajectories.frames import GRAVITY
from trajectories.ur10e import build_model

ARM_DOF = 6  # the arm's joints come first in qpos/qvel; a chaser's probe adds its slide joint after them
_NO_SENSORS = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)

ExternalWrench = Callable[[float, NDArray[np.float64]], NDArray[np.float64]]
"""``(t, R) → [F, τ]`` of the operator on the mock-up at time ``t`` (s), world axes, torque about the TCP."""


def flange_wrench_from_sensor(rotation: NDArray[np.float64], force_site: NDArray[np.float64],
                              torque_site: NDArray[np.float64]) -> NDArray[np.float64]:
    """The project's flange wrench (world axes, about the TCP) from MuJoCo's site-frame sensor pair: ``−[R f, R τ]``."""
    rows = np.array((force_site, torque_site)) @ rotation.T  # [R f, R τ] as rows: one product for both
    rows *= -1.0
    return rows.reshape(6)


def reference_rows(tick_s: float, substeps: int) -> NDArray[np.float64]:
    """Coefficients ``(2n + 3) × 5`` of the tick's values as combinations of ``[q_r, q̇_r, q̈_r, ρ q̇_r, ρ q̈_r]``
    (``ρ = d/k``, at the tick's start; ``n`` sub-steps of ``h``): per sub-step ``k`` the set-point ``u(kh)`` and
    its slope ``(u((k+1)h) − u(kh))/h``, then ``u(H)``, ``q_r(H)`` and ``q̇_r(H)``, with
    ``u(s) = q_r + ρ q̇_r + s (q̇_r + ρ q̈_r) + ½ s² q̈_r`` and ``H = n h``."""
    h = tick_s / substeps
    rows = []
    for k in range(substeps):
        s = k * h
        rows += [[1.0, s, 0.5 * s * s, 1.0, s], [0.0, 1.0, s + 0.5 * h, 0.0, 1.0]]
    rows += [[1.0, tick_s, 0.5 * tick_s**2, 1.0, tick_s], [1.0, tick_s, 0.5 * tick_s**2, 0.0, 0.0],
             [0.0, 1.0, tick_s, 0.0, 0.0]]
    return np.array(rows)


def controller_model(mass: float, cog: ArrayLike, inertia: ArrayLike | None = None) -> tuple[pin.Model, pin.Data]:
    """The controller's own arm model: the UR10e with the configured payload (kg; CoG m in ``{T}``; inertia about
    the CoG, ``{T}`` axes, kg·m², zero when not configured)."""
    model = build_model(float(mass), cog, None if inertia is None else InertialParams(mass, cog, inertia).inertia)
    return model, model.createData()


class MujocoArm:
    """MuJoCo UR10e carrying the true mock-up, driven by a joint reference through the UR-like servo.

    Args:
        payload: the true mock-up (welded to the flange).
        joints: per-joint stiffness, servo damping, friction and armature.
        q0: initial joints (rad), at rest.
        tick_s: control tick (s); each :meth:`step` advances it in ``ceil(tick_s / timestep_s)`` MuJoCo steps.
    The MuJoCo step is ``tick_s / ceil(tick_s / joints.timestep_s)`` (≤ ``joints.timestep_s`` ≤ 1 ms).
    """

    def __init__(self, payload: InertialParams, joints: ArmModel, q0: ArrayLike, tick_s: float = 0.002,
                 chaser: ChaserParams | None = None) -> None:
        timestep_s = joints.timestep_s
        if not 0.0 < timestep_s <= 0.001:
            raise ValueError(f"MuJoCo timestep must be in (0, 1 ms], got {timestep_s} s")
        self.substeps = max(1, int(np.ceil(tick_s / timestep_s - 1e-9)))
        self.tick_s = float(tick_s)
        self.payload = payload
        self.joints = joints
        self.model = compile_model(payload, joints, self.tick_s / self.substeps)
        self.model.opt.disableflags |= _NO_SENSORS
        self.data = mujoco.MjData(self.model)
        self._site = self.model.site(FT_SITE).id
        self._body = self.model.body(MOCKUP_BODY).id
        self._force_adr = int(self.model.sensor(FORCE_SENSOR).adr[0])
        self._torque_adr = int(self.model.sensor(TORQUE_SENSOR).adr[0])
        # instant() reads the pair and the site's motion as one block: force, torque, v, ω, a − g, α.
        assert self._torque_adr == self._force_adr + 3 and self.model.nsensordata == self._force_adr + 18
        self._gravity_back = np.concatenate([np.zeros(6), GRAVITY, np.zeros(3)])
        self._ratio = np.asarray(joints.damping, dtype=float) / np.asarray(joints.stiffness, dtype=float)
        self._h = self.tick_s / self.substeps
        self._rows = reference_rows(self.tick_s, self.substeps)
        self._pushed = False  # xfrc_applied holds a push (cleared when a tick without one starts)
        self.set_configured_payload(0.0, np.zeros(3))
        self.time = 0.0
        self.hold(q0)
        self.chaser: ChaserStrike | None = None
        if chaser is not None:  # the face is placed on the mock-up at rest where the arm holds it: a second model
            self.chaser = ChaserStrike(self, chaser, np.asarray(q0, dtype=float))
            self.model, self.data = self.chaser.model, self.chaser.data
            self.model.opt.disableflags |= _NO_SENSORS
            self.hold(q0)

    def set_true_payload(self, payload: InertialParams) -> None:
        """A body attached to the mock-up: the welded body's mass, CoM and inertia (principal moments and axes in
        the body frame, which is ``{T}``) replaced in the compiled model. MuJoCo recomputes the composite inertia,
        the bias forces and the F/T sensor from these every step; the state (q, q̇) is untouched."""
        model, b = self.model, self._body
        moments, axes = payload.principal()
        model.body_mass[b] = payload.mass
        model.body_ipos[b] = payload.com
        model.body_inertia[b] = moments
        model.body_iquat[b] = mujoco_quat(axes)
        self.payload = payload
        self._stale = True

    # -------------------------------------------------------------------------------------------- controller
    def set_configured_payload(self, mass: float, cog: ArrayLike, inertia: ArrayLike | None = None) -> None:
        """setPayload / setTargetPayload: the payload the servo's feed-forward assumes (kg, m in ``{T}``)."""
        self._cfg_model, self._cfg_data = controller_model(float(mass), cog, inertia)

    def _feed_forward(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> NDArray[np.float64]:
        """``τ_ff = g_cfg(q) + C_cfg(q, q̇) q̇`` (N·m): gravity and velocity terms of the configured model."""
        return pin.nonLinearEffects(self._cfg_model, self._cfg_data, q, qd)

    # -------------------------------------------------------------------------------------------- stepping
    def step(self, q_ref: NDArray[np.float64], qd_ref: NDArray[np.float64], qdd_ref: NDArray[np.float64],
             external: ExternalWrench | None = None) -> None:
        """Advance one tick following the reference that starts at ``(q_ref, q̇_ref)`` (rad, rad/s) with constant
        ``q̈_ref`` (rad/s²) over the tick; ``external(t, R)`` is sampled at every MuJoCo step and at the tick's end
        (None: no push during this tick).

        The set-point ``u`` follows the reference at every MuJoCo step; the feed-forward torque is evaluated at the
        tick's ends and interpolated linearly between them (module docstring: MuJoCo's activations carry both).
        """
        data = self.data
        n = self.substeps
        rho = self._ratio
        rows = self._rows @ np.array((q_ref, qd_ref, qdd_ref, rho * qd_ref, rho * qdd_ref))
        ff_start = self._feed_forward(q_ref, qd_ref)
        ff_end = self._feed_forward(rows[-2], rows[-1])
        ff_rate = (ff_end - ff_start) * (1.0 / self.tick_s)
        act, ctrl = data.act, data.ctrl
        ctrl[6:] = ff_rate
        chaser = self.chaser
        sampled = external is not None or chaser is not None
        if not sampled and self._pushed:
            data.xfrc_applied[self._body] = 0.0
            self._pushed = False
        stride = 1 if sampled else 2
        t0 = self.time
        for k in range(0, n, stride):
            act[:6] = rows[2 * k]
            act[6:] = ff_start + (k * self._h) * ff_rate if k else ff_start
            ctrl[:6] = rows[2 * k + 1]
            if sampled:
                self._sample(external, chaser, t0 + k * self._h)
            mujoco.mj_step(self.model, data, min(stride, n - k))
        act[:6] = rows[-3]
        act[6:] = ff_end
        self.time = t0 + self.tick_s
        if sampled:
            self._sample(external, chaser, self.time)
        # The instant at the tick's end is evaluated when first read (_evaluate): a tick nobody reads costs no pass.
        self._stale = True

    def _sample(self, external: ExternalWrench | None, chaser: "ChaserStrike | None", t: float) -> None:
        """The push's and the probe's wrenches on the mock-up at time ``t`` (s) as ``xfrc_applied``."""
        if external is not None:
            self._push(external, t)
        if chaser is not None:  # after the push: its force adds to the push's on the mock-up
            chaser.driver.before_step(t, add=external is not None)

    def _evaluate(self) -> None:
        """MuJoCo's accelerations and sensors of the instant at the tick's end, for the state there and the controls
        of that instant (set by :meth:`step`'s last row; mj_step's own sensors belong to the state before its
        integration). The next step starts from the same controls, so evaluating late changes nothing."""
        if self._stale:
            self._forward()
            self._stale = False

    def _forward(self) -> None:
        """``mj_forward`` with the sensors, which are off for every MuJoCo step (nothing reads them there)."""
        opt = self.model.opt
        opt.disableflags &= ~_NO_SENSORS
        mujoco.mj_forward(self.model, self.data)
        opt.disableflags |= _NO_SENSORS

    def _push(self, external: ExternalWrench, t: float) -> None:
        """The operator's wrench as ``xfrc_applied`` on the mock-up. MuJoCo applies it at the body's CoM: the torque
        moves from the TCP there, ``τ_c = τ − (R c) × F``."""
        data = self.data
        rot = data.xmat[self._body].reshape(3, 3)
        wrench = external(t, rot)
        force = wrench[:3]
        lever = cross3((rot @ self.payload.com).tolist(), force.tolist())
        xfrc = data.xfrc_applied[self._body]
        xfrc[:3] = force
        xfrc[3:] = wrench[3:] - lever
        self._pushed = True

    def hold(self, q_ref: ArrayLike) -> None:
        """Put the arm at rest in its static equilibrium under the servo holding ``q_ref`` (rad), as a robot that
        has been holding the pose for a while: ``k (q_r − q) + g_cfg(q_r) = g_true(q)`` solved by fixed-point
        iteration ``q ← q_r + k⁻¹ (g_cfg(q_r) − g_true(q))`` (the servo is far stiffer than gravity's change
        with ``q``). Coulomb friction's dead band is not used (the centre of it is taken)."""
        model, data = self.model, self.data
        q_r = np.asarray(q_ref, dtype=float).copy()
        ff = self._feed_forward(q_r, np.zeros(6))
        stiffness = np.asarray(self.joints.stiffness, dtype=float)
        data.qvel[:] = 0.0
        q = q_r.copy()
        for _ in range(50):
            data.qpos[:ARM_DOF] = q
            mujoco.mj_forward(model, data)
            q_next = q_r + (ff - data.qfrc_bias[:ARM_DOF]) / stiffness
            if float(np.abs(q_next - q).max()) < 1e-13:
                break
            q = q_next
        data.qpos[:ARM_DOF] = q
        data.act[:6] = q_r
        data.act[6:] = ff
        data.ctrl[:] = 0.0
        self._forward()
        self._stale = False

    # -------------------------------------------------------------------------------------------- readings
    @property
    def q(self) -> NDArray[np.float64]:
        """Actual joints (rad)."""
        return self.data.qpos[:ARM_DOF].copy()

    @property
    def qd(self) -> NDArray[np.float64]:
        """Actual joint speeds (rad/s)."""
        return self.data.qvel[:ARM_DOF].copy()

    @property
    def qdd(self) -> NDArray[np.float64]:
        """Actual joint accelerations of the instant (rad/s²)."""
        self._evaluate()
        return self.data.qacc[:ARM_DOF].copy()

    def instant(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                               NDArray[np.float64]]:
        """The flange at the instant from MuJoCo's forward pass: ``(R, p, [v, ω], [a_o, α], w)``, the site's
        rotation and position (views into the MuJoCo data: use them at once), its twist and classical acceleration
        (world axes; MuJoCo's frame sensors, gravity added back to ``a − g``) and the true flange wrench of
        :meth:`flange_wrench`. The same kinematics as :func:`control.robot.sim.motion.flange_motion` of
        ``(q, q̇, q̈)``, without a second pass through them."""
        self._evaluate()
        data = self.data
        rot = data.site_xmat[self._site].reshape(3, 3)
        block = data.sensordata[self._force_adr:self._force_adr + 18]
        motion = block[6:] + self._gravity_back  # a new array: the twist and the acceleration are handed out
        return rot, data.site_xpos[self._site], motion[:6], motion[6:], flange_wrench_from_sensor(rot, block[:3], block[3:6])

    def flange_wrench(self) -> NDArray[np.float64]:
        """True wrench of the mock-up (and the push on it) on the flange: MuJoCo's sensor pair converted by
        :func:`flange_wrench_from_sensor` (N, N·m; world axes, about the TCP)."""
        self._evaluate()
        data = self.data
        rot = data.site_xmat[self._site].reshape(3, 3)
        f = data.sensordata[self._force_adr:self._force_adr + 3]
        tau = data.sensordata[self._torque_adr:self._torque_adr + 3]
        return flange_wrench_from_sensor(rot, f, tau)

    def contact_wrench(self) -> NDArray[np.float64]:
        """Ground truth: the chaser probe's wrench on the mock-up at the instant (N, N·m; world axes, about the TCP);
        zeros without a chaser or contact."""
        if self.chaser is None:
            return np.zeros(6)
        self._evaluate()
        driver = self.chaser.driver
        force, point = driver.force, driver.point
        lever = point - self.data.site_xpos[self._site] if np.any(force) else np.zeros(3)
        return np.concatenate([force, np.cross(lever, force)])


class ChaserStrike:
    """A chaser in the arm's model: its face placed on the mock-up at the flange pose of the joints ``q0`` (where
    the servo holds it once the payload is configured: the arm's sag under an unconfigured payload is gone by the
    touch), the model recompiled with it, and the probe driver (:mod:`control.robot.sim.chaser`)."""

    def __init__(self, arm: MujocoArm, params: ChaserParams, q0: NDArray[np.float64]) -> None:
        from control.robot.sim.chaser import ChaserGeometry, ProbeDriver

        site = arm.model.site(FT_SITE).id
        at_q0 = mujoco.MjData(arm.model)
        at_q0.qpos[:ARM_DOF] = q0
        mujoco.mj_kinematics(arm.model, at_q0)
        rotation = at_q0.site_xmat[site].reshape(3, 3).copy()
        origin = at_q0.site_xpos[site].copy()
        self.payload = arm.payload  # the mock-up at the start: the reference's free body
        self.geometry = ChaserGeometry(params, rotation, origin, arm.payload.com)
        self.model = compile_model(arm.payload, arm.joints, arm.tick_s / arm.substeps, self.geometry)
        self.data = mujoco.MjData(self.model)
        self.driver = ProbeDriver(self.model, self.data, params, self.model.body(MOCKUP_BODY).id)
        self._reference: list[dict[str, object]] | None = None

    def reference(self) -> list[dict[str, object]]:
        """The same contact on the free mock-up (:func:`control.robot.sim.contact_reference.reference_contacts`)."""
        if self._reference is None:
            from control.robot.sim.contact_reference import reference_contacts

            g = self.geometry
            events = reference_contacts(g.params, self.payload, g.rotation, g.origin)
            self._reference = [e.as_dict() for e in events]
        return self._reference
