"""The improved push phase's step: compensation → (CoM torque) → conditioning (impulse gate, contact EMA)
→ the floating body. Pure, deterministic, no I/O; used by :class:`control.law.controller.AdmittanceController` when
it is given one or ``params.inertial_compensation`` is on."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from control.config import ControllerParams
from control.law.body import FloatingBodyModel, quat_to_matrix
from control.law.brake import brake_factor
from control.law.conditioner import WrenchConditioner
from control.law.push_phase.compensator import InertialCompensator, wrench_about_com, wrench_about_tcp
from control.law.push_phase.gate import ImpulseGate
from control.law.push_phase.settings import CompensationSettings
from control.law.push_phase.stability import check_compensation_settings
from control.law.step import StepResult
from control.law.vectors import Vec6
from control.payload import InertialParams


class PushPhaseConditioner(WrenchConditioner):
    """Eqs. 7–8 as the paper's conditioner; the impulse gate; Eq. 9 with the contact EMA and, when α changes, the
    filter state rescaled so that the impulse still to come out of it is kept (``impulse_preserving_ema``)."""

    __slots__ = ("gate", "_alphas", "_settings", "_lo", "_hi", "_thr", "_a0f", "_a0t", "_contact")

    def __init__(self, params: ControllerParams, settings: CompensationSettings) -> None:
        self._settings = settings
        self._lo, self._hi, self._thr = params.ema_low_speed_gain, params.ema_high_speed_gain, params.ema_speed_threshold
        self._a0f, self._a0t = params.force_ema_alpha, params.torque_ema_alpha
        g = settings.contact_ema_gain
        gt = settings.torque_ema_gain if settings.torque_ema_gain is not None else g
        self._contact = None if g is None else (min(1.0, g * self._a0f),
                                                min(1.0, (gt if gt is not None else g) * self._a0t))
        super().__init__(params)
        self.gate = ImpulseGate(params.confirmation_steps) if settings.impulse_gate else None
        self._alphas = (self._lo * self._a0f, self._lo * self._a0t)  # at rest

    def reset(self) -> None:
        super().reset()
        if getattr(self, "gate", None) is not None:
            self.gate.reset()
        self._alphas = (self._lo * self._a0f, self._lo * self._a0t)

    def step(self, unbiased: Sequence[float], model_speed: float  # type: ignore[override]
             ) -> tuple[bool, Vec6, int, int, Vec6, Vec6, bool, bool]:
        lo, hi, a0f, a0t = self._lo, self._hi, self._a0f, self._a0t
        prev = self.filtered
        rejected, dead, cf, ct, conf, _, f_ok, t_ok = super().step(unbiased, model_speed)
        if self.gate is None:
            released = conf
        else:
            released = self.gate.update((0.0,) * 6 if rejected else unbiased, cf, ct, f_ok, t_ok, dead)
        if self._contact is not None:
            af, at = self._contact
        elif model_speed < self._thr:
            af, at = lo * a0f, lo * a0t
        else:
            af, at = hi * a0f, hi * a0t
        if self._settings.impulse_preserving_ema:
            # Pending output of an EMA in state y: Σ_{j>k} y_j = y (1 − α)/α with no more input. Keep it.
            pf, pt = self._alphas
            kf = (1.0 - pf) / pf * af / (1.0 - af) if af < 1.0 else 0.0
            kt = (1.0 - pt) / pt * at / (1.0 - at) if at < 1.0 else 0.0
            prev = (prev[0] * kf, prev[1] * kf, prev[2] * kf, prev[3] * kt, prev[4] * kt, prev[5] * kt)
        self._alphas = (af, at)
        bf, bt = 1.0 - af, 1.0 - at
        filt = (af * released[0] + bf * prev[0], af * released[1] + bf * prev[1], af * released[2] + bf * prev[2],
                at * released[3] + bt * prev[3], at * released[4] + bt * prev[4], at * released[5] + bt * prev[5])
        self.filtered = filt
        return rejected, dead, cf, ct, conf, filt, f_ok, t_ok


class PushPhasePipeline:
    """The improved mode's step: compensation → (CoM torque) → conditioning (+ catch-up, contact EMA) → model.

    Used by :class:`control.law.controller.AdmittanceController` when ``params.inertial_compensation`` is true; with it
    off the controller never builds one, so the paper's pipeline is untouched bit for bit.

    One step, ``w_u`` the bias-corrected reading, ``R, v_k, ω_k`` the model's state at the start of the step:

    1. ``w_c = w_u + g·w_inertial(â)`` (:class:`InertialCompensator`);
    2. with ``com_referenced_torque``: ``w_c ← [F, τ − c_w × F]`` (:func:`wrench_about_com`, ``c_w = R c``);
    3. spike, deadband, counters (:class:`control.law.conditioner.WrenchConditioner`), the impulse gate
       (:class:`ImpulseGate`), the EMA with the contact coefficient and impulse-preserving switching;
    4. back to the TCP, ``τ_f ← τ_f + c_w × F_f`` (:func:`wrench_about_tcp`), so ``wrench_filtered`` keeps its meaning
       (torque about the TCP) and the model's Eq. 13 recovers the conditioned CoM torque; brake; model step.

    The log's ``wrench_deadband`` / ``wrench_confirmed`` then hold the compensated wrench with the torque about the
    CoM; ``wrench_unbiased`` stays the reading minus the bias; :attr:`last_compensation` is the added wrench.

    Args:
        virtual: the emulated body (the controller's payload: its mass, CoM and inertia drive the model).
        params: controller parameters at the loop's rate.
        physical: the identified mock-up hanging on the sensor (defaults to ``virtual``, the paper's setup).
        settings: the improved mode's settings (defaults from ``params``).
        check: refuse settings outside the stability region (:func:`check_compensation_settings`).
    """

    def __init__(self, virtual: InertialParams, params: ControllerParams, physical: InertialParams | None = None,
                 settings: CompensationSettings | None = None, check: bool = True,
                 kinematics: object | None = None) -> None:
        self.params = params
        self.settings = settings or CompensationSettings.from_params(params)
        self.physical = physical or virtual
        self.report = check_compensation_settings(params, virtual, self.physical, self.settings) if check else None
        self.compensator = InertialCompensator(self.physical, params.dt, self.settings, kinematics=kinematics)
        self.conditioner = PushPhaseConditioner(params, self.settings)
        self._c = tuple(float(x) for x in virtual.com)
        self.last_compensation: tuple[float, ...] = (0.0,) * 6
        self._in_contact = False

    def change_payload(self, payload: InertialParams) -> None:
        """A new estimate of the mock-up: it is both the body on the sensor and the emulated one."""
        self.physical = payload
        self.compensator.physical = payload
        self._c = tuple(payload.com.tolist())

    def compensation(self, model: FloatingBodyModel, q: Sequence[float], qd: Sequence[float]) -> tuple[float, ...]:
        """Step 1's wrench ``g·w_inertial(â)`` for this step (advances the compensator: once per step)."""
        rot = np.array(quat_to_matrix(model.quaternion)).reshape(3, 3)
        comp = self.compensator.wrench(rot, model.velocity, model.angular_velocity, q, qd)
        self.last_compensation = tuple(comp.tolist())
        return self.last_compensation

    def step(self, model: FloatingBodyModel, unbiased: Sequence[float], q: Sequence[float], qd: Sequence[float],
             compensated: bool = False) -> StepResult:
        """One improved step of the controller's ``model`` on the bias-corrected reading ``unbiased`` (N, N·m) at
        joints ``q`` (rad), ``q̇`` (rad/s); ``compensated``: :meth:`compensation` was already called this step."""
        rm = quat_to_matrix(model.quaternion)
        if not compensated:
            self.compensation(model, q, qd)
        w = tuple(u + c for u, c in zip(unbiased, self.last_compensation))
        cx, cy, cz = self._c
        c_w = (rm[0] * cx + rm[1] * cy + rm[2] * cz, rm[3] * cx + rm[4] * cy + rm[5] * cz,
               rm[6] * cx + rm[7] * cy + rm[8] * cz)
        if self.settings.com_referenced_torque:
            w = wrench_about_com(w, c_w)
        rejected, dead, cf, ct, conf, filt, f_ok, t_ok = self.conditioner.step(w, model.speed)
        if self.settings.com_referenced_torque:
            filt = wrench_about_tcp(filt, c_w)
        beta = brake_factor(q, qd, self.params)
        model.step(filt, beta)
        # The reported contact (the logged counter, which the validation's coast detection reads) lasts while the push
        # is still arriving: after the last confirmed sample the filter still delivers it, and the robot is still
        # catching up with the body (the mock-up's reaction ‖m â‖ on the sensor). In the paper's pipeline that
        # reaction is in the reading itself and keeps the counter saturated just so.
        cf_out, f_out = cf, f_ok
        if f_ok:
            self._in_contact = True
        elif self._in_contact and self.settings.report_contact_until_settled:
            db = self.params.force_deadband
            comp = self.last_compensation
            if (abs(filt[0]) >= db or abs(filt[1]) >= db or abs(filt[2]) >= db
                    or abs(comp[0]) >= db or abs(comp[1]) >= db or abs(comp[2]) >= db):
                cf_out, f_out = self.params.confirmation_steps, True
            else:
                self._in_contact = False
        return StepResult(tuple(unbiased), rejected, dead, cf_out, ct, conf, tuple(filt), model.velocity,
                          model.angular_velocity, model.pose(), beta, f_out, t_ok)
