"""The contact mode (``controller.contact_emulation``): a chaser's short, stiff strike emulated through the servo's
delay. Pure, deterministic, no I/O.

The problem. The probe's contact force is ``F = K δ + D δ̇`` with ``δ`` the penetration of the probe into the
*physical* mock-up, which the arm holds where the emulated body was one servo delay ago (72–80 ms on the MuJoCo arm,
longer than a 10–80 ms strike). Fed as it is to the emulated body, that force is the force of a contact against a
mock-up that does not yield: too large and too long, and the delay pumps energy into the target.

The method: the hybrid contact model's superposition of a measured and a virtual force (Zebenay, Boge, Choukroun:
a DLR EPOS docking simulator, arXiv:1309.3512 and 1409.0562), with the virtual part chosen to take the servo's
tracking error out of the contact. With the physical mock-up at ``x_a`` and the emulated body at ``x_e`` (the point of
the contact, along the contact normal ``n``), and the probe's motion independent of the target's,

    F_e = F̂ − n [K̂ (Δx − Δx₀)·n + D̂ Δv·n],     Δx = x_e − x_a,  Δv = v_e − v_a,     F_e·n ≥ 0

is the force of the same contact with the mock-up where the emulated body is (exact for a linear contact when
``K̂ = K``, ``D̂ = D``, at any delay). ``F̂`` is the reading plus the mock-up's own inertial reaction (the improved
push phase's compensation, :mod:`control.law.push_phase`); ``Δx₀`` the tracking error at the contact's onset (the
servo's static error, not the contact's); the point of the contact is on the wrench's line of action,
``r = (F̂ × τ̂)/|F̂|²`` from the TCP, so ``Δx = (p_e − p_a) + θ × r`` with ``θ = log(R_e R_aᵀ)`` (small) and
``Δv = (v_e − v_a) + (ω_e − ω_a) × r``; the force fed is ``F̂`` scaled by ``F_e·n / F̂·n`` (a friction the
reading carries scales with the normal force), or, with ``contact_friction`` ``μ̂`` configured, ``F_e·n`` along
``n`` plus ``μ̂ F_e·n`` against the emulated face point's slip ``v_t`` (the probe moving along ``n`` only; the
reading's friction belongs to the physical mock-up's slip, which the arm's compliance and lag make another one);
the torque is ``r × F_e``.

The emulated body turns about its CoM: the paper's body (Eqs. 10–15) moves its TCP with the CoM's velocity ``v``;
the contact mode moves it with ``v − ω × R c`` (after each step, ``p ← p − dt (ω × R c)``), so a strike off the CoM
spins the target about its CoM, as the free reference does.

The normal ``n`` is the configured face's (``contact_normal`` in ``{T}``, turned with the emulated body), or else
the direction of ``F̂`` summed over the contact so far; the point is the configured one (``contact_point`` in
``{T}``: the docking interface's geometry is known) or the one on the line of action below (a single early sample's direction is
noise: ±11° at 1.5 N with 0.3 N per axis), and the contact lasts while ``F̂·n > contact_threshold``. Input conditioning: a contact sample: no deadband, no confirmation wait
(the paper's 8 steps are 64 ms), no EMA, and no spike rejection below ``contact_force_limit`` (the paper's 50 N);
the improved push phase's conditioner is held reset meanwhile and takes over when the contact ends. The force
of the samples just before the onset, while it rose through a third of the threshold to the threshold, is given to
the body at the onset as an impulse (``Σ F̂·n dt``; the body had not moved, so nothing else changes).

Stability: with the true contact ``K, D`` the emulated body sees ``m s² + D̂ s + K̂`` plus the error terms
``(K − K̂ + (D − D̂) s)(1 − G(s))`` through the servo ``G``; :func:`control.law.push_phase.stability.contact_margin`
gives the range of ``K/K̂`` it stays stable over.
"""

from __future__ import annotations

from collections import deque
from typing import Sequence

import numpy as np
import pinocchio as pin

from control.config import ControllerParams
from control.law.body import FloatingBodyModel, quat_to_matrix
from control.law.brake import brake_factor
from control.law.push_phase.pipeline import PushPhasePipeline
from control.law.push_phase.stability import check_contact_margin
from control.law.step import StepResult
from control.law.vectors import Vec6


SLIP_SPEED = 1.0e-3  # m/s: below this slip the virtual friction is proportional to it


class ContactEmulation:
    """The contact mode's step around the improved push phase ``pipeline`` (see the module docstring)."""

    def __init__(self, params: ControllerParams, pipeline: PushPhasePipeline) -> None:
        self.params = params
        self.pipeline = pipeline
        self._k, self._d = float(params.contact_stiffness), float(params.contact_damping)
        self._threshold, self._limit = float(params.contact_threshold), float(params.contact_force_limit)
        # The stability gate's refusal (a contact too stiff for the rate, whatever the servo); its margin at the
        # measured servo is control run's to report (it knows the robot config).
        check_contact_margin(params, float(pipeline.physical.mass))
        self._com = np.asarray(pipeline.physical.com, dtype=float)  # c, m in {T}
        self._mu = params.contact_friction
        self._normal_t = None if params.contact_normal is None else np.asarray(params.contact_normal, dtype=float)
        self._point_t = None if params.contact_point is None else np.asarray(params.contact_point, dtype=float)
        self._recent: deque[np.ndarray] = deque(maxlen=params.confirmation_steps)  # F̂ of the last samples
        self._onset: np.ndarray | None = None  # Δx₀ (m), θ₀ (rad) at the contact's onset; None: no contact
        self._normal: np.ndarray | None = None  # n, world: the direction of the contact's summed force
        self._sum = np.zeros(3)  # N: F̂ summed over the contact
        self.in_contact = False

    def _about_com(self, model: FloatingBodyModel) -> bool:
        """A free body turns about its CoM: the step moved the TCP with the CoM's ``v``; it moves with
        ``v − ω × R c``, so the TCP is moved by ``−dt (ω × R c)`` (nothing while ``ω = 0``). True when it moved."""
        w = np.array(model.angular_velocity)
        if not np.any(w):
            return False
        rot = np.array(quat_to_matrix(model.quaternion)).reshape(3, 3)
        model.move(-self.params.dt * np.cross(w, rot @ self._com))
        return True

    def _rising_impulse(self, n: np.ndarray) -> np.ndarray:
        """What the contact gave while it rose below the threshold (N·s): the samples just before the onset whose
        force along ``n`` exceeded a third of the threshold, summed back until one did not. The emulated body had
        not moved meanwhile, so taking it at the onset keeps the contact's momentum."""
        total = np.zeros(3)
        for f in reversed(self._recent):
            if float(f @ n) <= self._threshold / 3.0:
                break
            total += float(f @ n) * n
        self._recent.clear()
        return total * self.params.dt

    def _tracking(self, model: FloatingBodyModel, q: Sequence[float], qd: Sequence[float]
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(p_e − p_a, θ, v_e − v_a, ω_e − ω_a)``: the emulated body's TCP against the actual flange (world)."""
        kin = self.pipeline.compensator._kinematics()  # noqa: SLF001 - the one kinematics object of the pipeline
        rot_a, pos_a = kin.fk(q)  # type: ignore[attr-defined]
        twist_a = kin.tcp_twist(q, qd)  # type: ignore[attr-defined]
        rot_e = np.array(quat_to_matrix(model.quaternion)).reshape(3, 3)
        pose = model.pose()
        theta = pin.log3(rot_e @ rot_a.T)
        return (np.array(pose[:3]) - pos_a, theta, np.array(model.velocity) - twist_a[:3],
                np.array(model.angular_velocity) - twist_a[3:])

    def step(self, model: FloatingBodyModel, unbiased: Sequence[float], q: Sequence[float], qd: Sequence[float]
             ) -> StepResult:
        """One step: a contact sample by the correction above, any other by the improved push phase."""
        pipe = self.pipeline
        comp = pipe.compensation(model, q, qd)
        w_hat = np.array([u + c for u, c in zip(unbiased, comp)])
        force = w_hat[:3]
        # The normal is the force's direction at the contact's onset; the contact lasts while F̂ pushes along it.
        n = self._normal if self._normal is not None else force / max(float(np.linalg.norm(force)), 1e-12)
        along = float(force @ n)
        finite = bool(np.all(np.isfinite(w_hat)))
        if not finite or along <= self._threshold or float(np.linalg.norm(force)) > self._limit:
            if self.in_contact:
                pipe.conditioner.reset()
            self.in_contact, self._onset, self._normal = False, None, None
            self._recent.append(force if finite else np.zeros(3))
            result = pipe.step(model, unbiased, q, qd, compensated=True)
            if self._about_com(model):
                result.pose = model.pose()
            return result
        dx, theta, dv, dw = self._tracking(model, q, qd)
        if self._onset is None:
            self._onset = np.concatenate([dx, theta])
            pipe.conditioner.reset()
            rising = self._rising_impulse(n)
            model.velocity = tuple(np.array(model.velocity) + rising / float(pipe.physical.mass))
            self._sum = rising / self.params.dt
        # The normal: the configured face's, or the direction of the force summed over the contact so far (one
        # early sample's is noisy; the physical friction tilts it).
        self._sum = self._sum + force
        if self._normal_t is not None:
            n = np.array(quat_to_matrix(model.quaternion)).reshape(3, 3) @ self._normal_t
        else:
            n = self._sum / float(np.linalg.norm(self._sum))
        self._normal = n
        along = float(force @ n)
        self.in_contact = True
        if self._point_t is not None:  # the configured contact point, from the TCP
            lever = np.array(quat_to_matrix(model.quaternion)).reshape(3, 3) @ self._point_t
        else:  # the line of action's point nearest the TCP
            lever = np.cross(force, w_hat[3:]) / float(force @ force)
        shift = (dx - self._onset[:3]) + np.cross(theta - self._onset[3:], lever)
        slip = dv + np.cross(dw, lever)
        normal = max(0.0, along - self._k * float(shift @ n) - self._d * float(slip @ n))
        if self._mu is None:
            f_e = (normal / along) * force  # the friction the reading carries scales with the normal force
        else:  # the probe's friction over the emulated face: against the face point's slip (probe along n only)
            rot = np.array(quat_to_matrix(model.quaternion)).reshape(3, 3)
            v_point = np.array(model.velocity) + np.cross(np.array(model.angular_velocity), lever - rot @ self._com)
            v_slip = v_point - float(v_point @ n) * n
            f_e = normal * (n - self._mu * v_slip / max(float(np.linalg.norm(v_slip)), SLIP_SPEED))
        wrench: Vec6 = (*f_e.tolist(), *np.cross(lever, f_e).tolist())  # type: ignore[assignment]
        beta = brake_factor(q, qd, self.params)
        model.step(wrench, beta)
        self._about_com(model)
        n_conf = self.params.confirmation_steps
        return StepResult(tuple(unbiased), False, tuple(w_hat.tolist()), n_conf, 0, wrench, wrench,  # type: ignore[arg-type]
                          model.velocity, model.angular_velocity, model.pose(), beta, True, False)

