"""The improved push phase's settings (``controller.push_phase`` in the config; docs/how-it-works/push-phase.md). No I/O."""

from __future__ import annotations

from dataclasses import dataclass

from control.config import PUSH_PHASE_SOURCES, ConfigError, ControllerParams, PushPhaseOptions

SOURCES = PUSH_PHASE_SOURCES
"""Where the compensator takes the motion from (module docstring)."""
_OPTIONS = PushPhaseOptions()


class CompensationSettingsError(ConfigError):
    """Compensation settings outside the documented stability region (``docs/how-it-works/push-phase.md``)."""


@dataclass(frozen=True)
class CompensationSettings:
    """How the improved mode conditions the push phase; the defaults are the improved mode (docs/how-it-works/push-phase.md).

    The paper's pipeline is the controller with ``inertial_compensation`` off, not any setting here.

    Attributes:
        gain: fraction ``g`` of the inertial reaction added back (``compensation_gain``), 0 … 1.
        source: ``"commanded"`` or ``"measured"`` (module docstring).
        measured_lead: extrapolate the differenced acceleration (the mean over the last period) by this many
            steps, ``â = a_{k−½} + L (a_{k−½} − a_{k−3/2})``, towards the instant the sensor samples
            (``"measured"`` only). ½: the reading is the acceleration at the sample, the difference the mean over
            the period before it, half a step earlier (125 Hz, half-push scenarios: momentum error 2.8/2.0/4.4 % →
            1.2/0.4/2.9 %).
        extra_delay_steps: control steps of additional delay on the motion estimate (for the analysis and for
            robots whose reading lags the joint data).
        wrench_skew_s: the measured wrench–motion skew ``s`` (s; ``control characterize``): the wrench sample of
            step ``k`` belongs to the motion at ``t_k − s``, so the ``"measured"`` motion estimate is taken there —
            the joints interpolated ``s`` back, the differenced acceleration moved from ``t_k − ½ dt`` to
            ``t_k − s + (L − ½) dt`` (inter- or extrapolated along its own history). 0: as without it, bit for bit.
        accel_filter_alpha: EMA coefficient per step on the measured acceleration (1 = none).
        com_referenced_torque: condition the torque about the CoM (the Eq. 13 fix, module docstring).
        impulse_gate: give back what Eq. 8's confirmation and Eq. 7's deadband cut out of a confirmed contact
            (:class:`ImpulseGate`); spikes still pass nothing.
        report_contact_until_settled: the reported force counter (``force_counter``/``force_confirmed`` of the
            step, what the validation's coast detection reads) stays saturated after a contact while the filtered
            force or the mock-up's reaction ``‖m â‖`` still exceeds the force deadband on an axis: the coast starts when
            the push has stopped arriving, as the paper's counter, which sees that reaction, has it. Only the
            reported value; the gating inside uses the counter as it is.
        residual_drag: ``k`` (N·s/m) of a known velocity-proportional residual ``−k v`` in the reading (the paper's
            residual sensor force, the simulator's ``velocity_drag``), added back as ``+k v`` with ``v`` the measured
            (or, for the commanded source, the model's) TCP velocity. 0 = not compensated.
        contact_ema_gain: one EMA coefficient ``α = gain·α0`` (force and torque) at every speed, instead of Eq. 9's
            switch between ``1.5·α0`` and ``0.4·α0`` (``None`` keeps Eq. 9). The high-speed ``0.4·α0`` was chosen
            against motion-induced artefacts that the compensation removes; it lags a push by ``(1 − α)/α`` steps
            (41 at 125 Hz) and drains what a push left in the filter into the first second of the coast.
        torque_ema_gain: the same for the torque alone (``None``: ``contact_ema_gain``). The defaults, 4·0.06 and
            8·0.03 (``α = 0.24`` for both at 125 Hz, a 25 ms time constant), take most of the filter's lag out of
            the push (velocity RMS 13 → 6 mm/s, rotation 0.3° → < 0.1° on a 4° turn, against 1.5·α0) and stay well
            inside the stability region (docs/how-it-works/push-phase.md).
        impulse_preserving_ema: when α changes (Eq. 9's speed switch, the contact EMA), rescale the filter state so
            that what is still to come out of it, ``y (1 − α)/α``, is unchanged. Eq. 9 as written multiplies it by
            ``(1 − α2)/α2 · α1/(1 − α1)`` (×3.9 when the body passes 5 mm/s early in a push, 1.5·α0 → 0.4·α0), so
            the emulated body receives more than the push gave.
    """

    # The user-facing defaults are the config's (controller.push_phase, control.config.PushPhaseOptions).
    gain: float = 1.0
    source: str = _OPTIONS.source
    measured_lead: float = _OPTIONS.lead_steps
    extra_delay_steps: int = 0
    wrench_skew_s: float = 0.0
    accel_filter_alpha: float = 1.0
    com_referenced_torque: bool = _OPTIONS.com_referenced_torque
    impulse_gate: bool = _OPTIONS.impulse_gate
    report_contact_until_settled: bool = _OPTIONS.report_contact_until_settled
    residual_drag: float = _OPTIONS.residual_drag
    contact_ema_gain: float | None = _OPTIONS.contact_ema_gain
    torque_ema_gain: float | None = _OPTIONS.torque_ema_gain
    impulse_preserving_ema: bool = _OPTIONS.impulse_preserving_ema

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}, got {self.source!r}")
        if not 0.0 <= self.gain <= 2.0:
            raise ValueError(f"gain must be in [0, 2], got {self.gain}")
        if not 0.0 < self.accel_filter_alpha <= 1.0:
            raise ValueError(f"accel_filter_alpha must be in (0, 1], got {self.accel_filter_alpha}")
        if self.extra_delay_steps < 0:
            raise ValueError("extra_delay_steps must be ≥ 0")
        if not 0.0 <= self.wrench_skew_s <= 0.1:
            raise ValueError(f"wrench_skew_s must be in [0, 0.1] s, got {self.wrench_skew_s}")

    @classmethod
    def from_params(cls, params: ControllerParams, **overrides: object) -> "CompensationSettings":
        """The improved mode's settings for a controller config: ``compensation_gain`` and ``push_phase``."""
        o = params.push_phase
        kw: dict[str, object] = {
            "gain": float(params.compensation_gain), "source": o.source, "measured_lead": float(o.lead_steps),
            "com_referenced_torque": o.com_referenced_torque, "impulse_gate": o.impulse_gate,
            "report_contact_until_settled": o.report_contact_until_settled, "residual_drag": float(o.residual_drag),
            "contact_ema_gain": o.contact_ema_gain, "torque_ema_gain": o.torque_ema_gain,
            "impulse_preserving_ema": o.impulse_preserving_ema,
            "wrench_skew_s": float(o.wrench_skew_s or 0.0)}
        kw.update(overrides)
        return cls(**kw)  # type: ignore[arg-type]
