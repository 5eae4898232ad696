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
``Δv = (v_e − v_a) + (ω_e − ω_a) × r``; the torque fed is ``r × F_e``.

The normal ``n`` is the direction of ``F̂`` at the onset, kept over the contact (the contact lasts while
``F̂·n > contact_threshold``). Input conditioning: a contact sample: no deadband, no confirmation wait
(the paper's 8 steps are 64 ms), no EMA, and no spike rejection below ``contact_force_limit`` (the paper's 50 N);
the improved push phase's conditioner is held reset meanwhile and takes over when the contact ends.

Stability: with the true contact ``K, D`` the emulated body sees ``m s² + D̂ s + K̂`` plus the error terms
``(K − K̂ + (D − D̂) s)(1 − G(s))`` through the servo ``G``; :func:`control.law.push_phase.stability.contact_margin`
gives the range of ``K/K̂`` it stays stable over.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import pinocchio as pin

from control.config import ControllerParams
from control.law.body import FloatingBodyModel, quat_to_matrix
from control.law.brake import brake_factor
from control.law.push_phase.pipeline import PushPhasePipeline
from control.law.push_phase.settings import CompensationSettingsError
from control.law.push_phase.stability import contact_margin
from control.law.step import StepResult
from control.law.vectors import Vec6


class ContactEmulation:
    """The contact mode's step around the improved push phase ``pipeline`` (see the module docstring)."""

    def __init__(self, params: ControllerParams, pipeline: PushPhasePipeline) -> None:
        self.params = params
        self.pipeline = pipeline
        self._k, self._d = float(params.contact_stiffness), float(params.contact_damping)
        self._threshold, self._limit = float(params.contact_threshold), float(params.contact_force_limit)
        # The stability gate: refused when even the exact contact is unstable at this rate; the margin (the range
        # of true over configured stiffness the loop stays stable over) is kept for the run's report.
        self.margin = contact_margin(params, float(pipeline.physical.mass))
        if math.isnan(self.margin[0]):
            raise CompensationSettingsError(
                "(controller)", "contact_stiffness",
                f"a contact of {params.contact_stiffness:g} N/m on {float(pipeline.physical.mass):g} kg is unstable "
                f"at {params.rate_hz:g} Hz (√(K/m)·dt ≥ 2)", "run at 500 Hz or give a softer contact_stiffness")
        self._onset: np.ndarray | None = None  # Δx₀ (m), θ₀ (rad) at the contact's onset; None: no contact
        self._normal: np.ndarray | None = None  # n, world: the force's direction at the onset
        self.in_contact = False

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
            return pipe.step(model, unbiased, q, qd, compensated=True)
        dx, theta, dv, dw = self._tracking(model, q, qd)
        if self._onset is None:
            self._onset, self._normal = np.concatenate([dx, theta]), n
            pipe.conditioner.reset()
        self.in_contact = True
        lever = np.cross(force, w_hat[3:]) / float(force @ force)  # the line of action's point nearest the TCP
        shift = (dx - self._onset[:3]) + np.cross(theta - self._onset[3:], lever)
        slip = dv + np.cross(dw, lever)
        normal = max(0.0, along - self._k * float(shift @ n) - self._d * float(slip @ n))
        f_e = normal * n
        wrench: Vec6 = (*f_e.tolist(), *np.cross(lever, f_e).tolist())  # type: ignore[assignment]
        beta = brake_factor(q, qd, self.params)
        model.step(wrench, beta)
        n_conf = self.params.confirmation_steps
        return StepResult(tuple(unbiased), False, tuple(w_hat.tolist()), n_conf, 0, wrench, wrench,  # type: ignore[arg-type]
                          model.velocity, model.angular_velocity, model.pose(), beta, True, False)

