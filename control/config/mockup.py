"""The mock-up config (``configs/mockup.yaml``): the payload and the admittance controller's parameters.

What ``control run`` consumes and ``ident fit`` writes. Its keys are declared once in :data:`MOCKUP`; the loader
:func:`load_mockup` takes a file or a mapping (a log's sidecar carries the config it ran with). Reads files through
:func:`control.config.errors.read_source`; the rest is pure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from configs import DEFAULT_MOCKUP
from control.config.errors import ConfigError, ConfigSource, read_source
from control.config.schema import (FROM_CLASS, REQUIRED, Array, Integer, Number, Record, Section, Switch, Text,
                                   read)
from control.payload import InertialParams
from control.sensor_correction import N_JOINTS, SensorCorrection

PAPER_RATE_HZ = 125.0
RATE_TOLERANCE = 1e-3
"""Relative difference below which two control rates are the same rate (:meth:`ControllerParams.for_rate`)."""
MAX_PAYLOAD_KG = 12.5
"""The UR10e's rated payload (kg; UR10e technical specifications)."""


def payload_keys(fit: bool) -> tuple[Number | Array, ...]:
    """The keys of a rigid body (``payload``, a scenario's ``payload_change``); ``fit``: ``ident fit`` writes them."""
    return (
        Number("mass", "mass", "kg", lo=0.0, lo_open=True, hi=MAX_PAYLOAD_KG, fit=fit),
        Array("com", "centre of mass from the flange", "m, {T}", fit=fit),
        Array("inertia", "inertia about the CoM: the 3×3 tensor or its diagonal", "kg·m², about the CoM, {T} axes",
              shapes=((3, 3), (3,)), fit=fit),
    )


PAYLOAD = Section("payload", "the mock-up as a rigid body on the flange", keys=payload_keys(fit=True))


def payload_of(values: dict[str, Any], path: str, where: str, require_consistent: bool = True) -> InertialParams:
    """The body of a :func:`payload_keys` section's values: the CoM within 1 m, the tensor symmetric and (with
    ``require_consistent``) physically consistent."""
    com, inertia = values["com"], values["inertia"]
    at = (lambda key: f"{where}.{key}") if where else (lambda key: key)
    if np.linalg.norm(com) > 1.0:
        raise ConfigError(path, at("com"), f"is {np.linalg.norm(com):.3f} m from the flange",
                          "the CoM is given in metres, not millimetres")
    if inertia.shape == (3, 3) and not np.allclose(inertia, inertia.T, atol=1e-9):
        raise ConfigError(path, at("inertia"), "must be symmetric")
    params = InertialParams(values["mass"], com, inertia)
    if require_consistent and not params.is_physically_consistent():
        moments = np.linalg.eigvalsh(params.inertia)
        raise ConfigError(path, at("inertia"),
                          f"is not physically consistent (principal moments {np.round(moments, 5).tolist()} kg·m²)",
                          "every principal moment must be > 0 and smaller than the sum of the other two")
    return params


# ------------------------------------------------------------------------------------------------ controller


PUSH_PHASE_SOURCES = ("measured", "commanded")


@dataclass(frozen=True)
class PushPhaseOptions:
    """The improved push phase, one option per improvement (``controller.push_phase``; docs/how-it-works/push-phase.md).

    Read only when ``inertial_compensation`` is true; the defaults are the improved mode as measured. The paper's
    behaviour is ``inertial_compensation: false``, whatever these say. Meanings and units: :data:`PUSH_PHASE`.
    """

    source: str = "measured"
    lead_steps: float = 0.5
    com_referenced_torque: bool = True
    impulse_gate: bool = True
    contact_ema_gain: float | None = 4.0
    torque_ema_gain: float | None = 8.0
    impulse_preserving_ema: bool = True
    residual_drag: float = 0.0
    report_contact_until_settled: bool = True
    wrench_skew_s: float | None = None


def _ema_gain(name: str, meaning: str) -> Number:
    return Number(name, meaning + "; α = min(1, gain·α0)", default=FROM_CLASS, lo=0.0, lo_open=True, hi=50.0,
                  nullable=True)


PUSH_PHASE = Section("push_phase", "the improved push phase's options (read with inertial_compensation: true)",
                     target=PushPhaseOptions, keys=(
    Text("source", "motion for the inertial reaction: measured joints, or the model one step behind",
         default=FROM_CLASS, choices=PUSH_PHASE_SOURCES),
    Number("lead_steps", "steps the differenced joint acceleration is extrapolated towards the sample", "steps",
           default=FROM_CLASS, lo=0.0, hi=2.0),
    Switch("com_referenced_torque", "condition the torque about the CoM (Eq. 13 with the compensated wrench)",
           default=FROM_CLASS),
    Switch("impulse_gate", "give back what Eqs. 7–8 cut from a confirmed contact", default=FROM_CLASS),
    _ema_gain("contact_ema_gain", "one EMA gain at every speed (null: Eq. 9's speed switch)"),
    _ema_gain("torque_ema_gain", "the same for the torque (null: contact_ema_gain)"),
    Switch("impulse_preserving_ema", "keep what is still to come out of the EMA when α changes", default=FROM_CLASS),
    Number("residual_drag", "a known velocity-proportional residual force added back (0: none)", "N·s/m",
           default=FROM_CLASS, lo=0.0, hi=200.0, fit=True),
    Switch("report_contact_until_settled", "the logged force counter stays saturated until the push stops",
           default=FROM_CLASS),
    Number("wrench_skew_s", "the wrench's lag behind the motion (null: the robot config's servo_response, else 0)",
           "s", default=FROM_CLASS, lo=0.0, hi=0.1, nullable=True),
))


@dataclass(frozen=True)
class ControllerParams:
    """Admittance-controller parameters (Table 1); per-step values hold at ``rate_hz``. Meanings and units:
    :data:`CONTROLLER`."""

    rate_hz: float = PAPER_RATE_HZ
    translational_damping: float = 3.0
    translational_decay: float = 0.9998
    rotational_decay: float = 0.970
    force_deadband: float = 2.5
    torque_deadband: float = 0.20
    confirmation_steps: int = 8
    force_spike: float = 50.0
    torque_spike: float = 8.0
    force_ema_alpha: float = 0.06
    torque_ema_alpha: float = 0.03
    ema_speed_threshold: float = 0.005
    ema_low_speed_gain: float = 1.5
    ema_high_speed_gain: float = 0.4
    ema_reset_unconfirmed: bool = True
    max_speed: float = 0.2
    max_angular_speed: float = 0.5
    servo_lookahead: float = 0.05
    servo_gain: float = 500.0
    brake_joint_speed: tuple[float, float] = (0.6, 1.5)
    brake_zone: tuple[float, float] = (0.12, 0.05)
    bias_samples: int = 500
    bias_max_force_std: float = 0.6
    bias_max_torque_std: float = 0.05
    inertial_compensation: bool = False
    compensation_gain: float = 1.0
    push_phase: PushPhaseOptions = PushPhaseOptions()
    online_identification: bool = False
    sensor_correction: SensorCorrection | None = None
    contact_emulation: bool = False
    contact_stiffness: float = 1.0e4
    contact_damping: float = 0.0
    contact_threshold: float = 1.5
    contact_force_limit: float = 400.0
    contact_friction: float | None = None
    contact_normal: tuple[float, float, float] | None = None
    contact_point: tuple[float, float, float] | None = None

    def at_rate(self, rate_hz: float) -> "ControllerParams":
        """The same physical behaviour at another rate (conventions: λ, EMA α and step counts rescaled)."""
        ratio = self.rate_hz / rate_hz
        return replace(
            self,
            rate_hz=float(rate_hz),
            translational_decay=self.translational_decay**ratio,
            rotational_decay=self.rotational_decay**ratio,
            force_ema_alpha=1.0 - (1.0 - self.force_ema_alpha) ** ratio,
            torque_ema_alpha=1.0 - (1.0 - self.torque_ema_alpha) ** ratio,
            confirmation_steps=max(1, int(round(self.confirmation_steps / ratio))),
            bias_samples=max(1, int(round(self.bias_samples / ratio))),
        )

    def for_rate(self, rate_hz: float) -> "ControllerParams":
        """These parameters for a loop at ``rate_hz``: unchanged when they already hold at that rate (within
        :data:`RATE_TOLERANCE`), else :meth:`at_rate`. The one rule the loop, the validation's replay and the damping
        fit all use, so a config written at the loop rate is used exactly as written."""
        if abs(self.rate_hz - rate_hz) <= RATE_TOLERANCE * rate_hz:
            return self
        return self.at_rate(rate_hz)

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return 1.0 / self.rate_hz


def _rows(name: str, meaning: str, unit: str, cols: int, nulls: bool = False) -> Array:
    return Array(name, meaning, unit, shapes=((6, cols),), null_entries=nulls)


SENSOR_CORRECTION = Section(
    "sensor_correction", "the reading's fitted systematic errors (control/sensor_correction.py; null: none)",
    nullable=True, fit=True, keys=(
        Switch("apply", "subtract the model from the reading (off: the paper's pipeline bit for bit)", default=False),
        Number("velocity_tolerance", "ε of the smooth sign of the joint speed", "rad/s", lo=0.0, lo_open=True,
               hi=1.0),
        _rows("coulomb", "Coulomb crosstalk per wrench axis and joint", "N, N·m", N_JOINTS),
        _rows("viscous", "viscous crosstalk per wrench axis and joint", "N·s/rad", N_JOINTS),
        _rows("gravity", "offset per wrench axis and gravity direction", "N, N·m per unit gravity direction", 3),
        Section("std", "1σ of each entry (null where the sweeps do not determine it)", nullable=True, keys=(
            _rows("coulomb", "1σ of coulomb", "N, N·m", N_JOINTS, nulls=True),
            _rows("viscous", "1σ of viscous", "N·s/rad", N_JOINTS, nulls=True),
            _rows("gravity", "1σ of gravity", "N, N·m per unit gravity direction", 3, nulls=True),
        )),
        Record("provenance", "where the correction was fitted (logs, residual RMS)"),
    ))


def _decay(name: str, meaning: str) -> Number:
    return Number(name, meaning, "per step", default=FROM_CLASS, lo=0.0, lo_open=True, hi=1.0, fit=True)


def _alpha(name: str, meaning: str) -> Number:
    return Number(name, meaning, "per step", default=FROM_CLASS, lo=0.0, lo_open=True, hi=1.0)


def _positive(name: str, meaning: str, unit: str, hi: float | None = None) -> Number:
    return Number(name, meaning, unit, default=FROM_CLASS, lo=0.0, lo_open=True, hi=hi)


CONTROLLER = Section("controller", "the admittance controller (Table 1); per-step values hold at rate_hz",
                     target=ControllerParams, keys=(
    Number("rate_hz", "control rate the per-step values hold at", "Hz", default=FROM_CLASS, lo=1.0, hi=1000.0),
    Number("translational_damping", "b_t, the damping of the model's push recursion", "N·s/m", default=FROM_CLASS,
           lo=0.0, fit=True),
    _decay("translational_decay", "λ_t, the model's velocity decay"),
    _decay("rotational_decay", "λ_r, the model's angular-momentum decay"),
    Number("force_deadband", "per-axis force below which there is no contact", "N", default=FROM_CLASS, lo=0.0),
    Number("torque_deadband", "per-axis torque below which there is no contact", "N·m", default=FROM_CLASS, lo=0.0),
    Integer("confirmation_steps", "N_conf, steps over the deadband before a contact counts", "steps",
            default=FROM_CLASS, lo=1),
    _positive("force_spike", "|F| above which a sample is a spike", "N"),
    _positive("torque_spike", "|τ| above which a sample is a spike", "N·m"),
    _alpha("force_ema_alpha", "α0 of the force EMA"),
    _alpha("torque_ema_alpha", "α0 of the torque EMA"),
    Number("ema_speed_threshold", "speed at which the EMA switches gain (Eq. 9)", "m/s", default=FROM_CLASS, lo=0.0),
    _positive("ema_low_speed_gain", "EMA gain below the threshold speed", ""),
    _positive("ema_high_speed_gain", "EMA gain above the threshold speed", ""),
    Switch("ema_reset_unconfirmed", "paper mode: the EMA's output and state are zero while its channel is "
           "unconfirmed", default=FROM_CLASS),
    _positive("max_speed", "the model's speed limit", "m/s", hi=1.0),
    _positive("max_angular_speed", "the model's angular speed limit", "rad/s", hi=3.0),
    Number("servo_lookahead", "servoL lookahead time", "s", default=FROM_CLASS, lo=0.03, hi=0.2),
    Number("servo_gain", "servoL gain", "", default=FROM_CLASS, lo=100.0, hi=2000.0),
    Array("brake_joint_speed", "[start, stop]: the brake factor β goes from 1 at start to 0 at stop", "rad/s",
          default=FROM_CLASS, shapes=((2,),)),
    Array("brake_zone", "[start, stop] distance from a singularity: β from 1 at start to 0 at stop", "rad",
          default=FROM_CLASS, shapes=((2,),)),
    Integer("bias_samples", "samples averaged for the static bias", "samples", default=FROM_CLASS, lo=1),
    _positive("bias_max_force_std", "more force variation while calibrating means someone touches the mock-up",
              "N"),
    _positive("bias_max_torque_std", "the same for the torque", "N·m"),
    Switch("inertial_compensation", "add back the mock-up's inertial reaction (off: the paper)", default=FROM_CLASS),
    Number("compensation_gain", "fraction of the inertial reaction added back", "", default=FROM_CLASS, lo=0.0,
           hi=1.0),
    PUSH_PHASE,
    Switch("online_identification", "estimate the payload while running and take significant changes",
           default=FROM_CLASS),
    SENSOR_CORRECTION,
    Switch("contact_emulation", "contact mode: a chaser's strike emulated through the servo's delay "
           "(control/law/contact_mode.py; needs inertial_compensation; off: the pipeline bit for bit)",
           default=FROM_CLASS),
    Number("contact_stiffness", "K̂, the chaser contact's stiffness the virtual correction assumes", "N/m",
           default=FROM_CLASS, lo=1.0e2, hi=1.0e6),
    Number("contact_damping", "D̂, the chaser contact's damping", "N·s/m", default=FROM_CLASS, lo=0.0),
    _positive("contact_threshold", "|F̂| above which a reading is a contact (no confirmation wait, no spike "
              "rejection)", "N"),
    _positive("contact_force_limit", "a contact reading above this is a fault, rejected whole as a spike", "N"),
    Number("contact_friction", "μ̂ of the contact (null: the reading's tangential force, scaled)", "",
           default=None, lo=0.0, hi=2.0, nullable=True),
    Array("contact_normal", "the direction a contact pushes the mock-up (null: the force's)", "{T}", default=None,
          shapes=((3,),), nullable=True),
    Array("contact_point", "where the chaser strikes (null: the wrench's line of action)", "m, {T}", default=None,
          shapes=((3,),), nullable=True),
))


def _sensor_correction(v: dict[str, Any] | None) -> SensorCorrection | None:
    if v is None:
        return None
    k = np.hstack([v["coulomb"], v["viscous"], v["gravity"]])
    std = None if v["std"] is None else np.hstack([v["std"]["coulomb"], v["std"]["viscous"], v["std"]["gravity"]])
    prov = v["provenance"]
    return SensorCorrection(k, v["velocity_tolerance"], v["apply"], std, prov if isinstance(prov, dict) else None)


def controller_of(v: dict[str, Any], given: dict[str, Any], path: str, where: str) -> ControllerParams:
    """The controller of :data:`CONTROLLER`'s values ``v`` (``given``: the mapping as written, for the checks that
    depend on what the user said)."""
    at = (lambda key: f"{where}.{key}") if where else (lambda key: key)
    kw = {name: value for name, value in v.items() if name not in ("push_phase", "sensor_correction")}
    kw["push_phase"] = PushPhaseOptions(**v["push_phase"])
    kw["sensor_correction"] = _sensor_correction(v["sensor_correction"])
    if kw["inertial_compensation"]:
        # The improved push phase's EMA gives out, after the counter drops, the impulse still in it: that tail is
        # part of the push's momentum (docs/how-it-works/push-phase.md), so the paper mode's reset does not apply there.
        if "ema_reset_unconfirmed" in given and kw["ema_reset_unconfirmed"]:
            raise ConfigError(path, at("ema_reset_unconfirmed"),
                              "true contradicts inertial_compensation: true (the improved push phase's EMA keeps "
                              "the push's impulse after the counter drops; docs/how-it-works/push-phase.md)",
                              "set ema_reset_unconfirmed: false, or inertial_compensation: false for the paper's reset")
        kw["ema_reset_unconfirmed"] = False
    if kw["contact_emulation"] and not kw["inertial_compensation"]:
        raise ConfigError(path, at("contact_emulation"), "needs inertial_compensation: true (the contact force is the "
                          "reading plus the mock-up's own inertial reaction)", "add inertial_compensation: true")
    if kw["contact_normal"] is not None:
        norm = float(np.linalg.norm(kw["contact_normal"]))
        if norm < 1e-9:
            raise ConfigError(path, at("contact_normal"), "must not be zero",
                              "give the direction the chaser pushes the mock-up, in {T}, or leave it out")
        kw["contact_normal"] = tuple(float(x) / norm for x in kw["contact_normal"])
    if kw["contact_point"] is not None:
        kw["contact_point"] = tuple(float(x) for x in kw["contact_point"])
    bjs, bz = kw["brake_joint_speed"], kw["brake_zone"]
    if not 0.0 < bjs[0] < bjs[1]:
        raise ConfigError(path, at("brake_joint_speed"),
                          f"must be [start, stop] with 0 < start < stop, got {bjs.tolist()}")
    if not bz[0] > bz[1] >= 0.0:
        raise ConfigError(path, at("brake_zone"), f"must be [start, stop] with start > stop ≥ 0, got {bz.tolist()}")
    kw["brake_joint_speed"] = (float(bjs[0]), float(bjs[1]))
    kw["brake_zone"] = (float(bz[0]), float(bz[1]))
    for name in ("force_ema_alpha", "torque_ema_alpha"):
        if kw[name] * kw["ema_low_speed_gain"] > 1.0:
            raise ConfigError(path, at(name), f"times ema_low_speed_gain is {kw[name] * kw['ema_low_speed_gain']:g} "
                              "> 1", "an EMA coefficient above 1 is unstable")
    return ControllerParams(**kw)


# ---------------------------------------------------------------------------------------------------- mock-up


@dataclass(frozen=True)
class MockupConfig:
    """What ``control run`` consumes and ``ident fit`` writes: the payload and the controller parameters."""

    payload: InertialParams
    controller: ControllerParams
    path: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # the records ident fit writes beside them


MOCKUP = Section("mockup.yaml", "the mock-up config: what control run consumes and ident fit writes", keys=(
    PAYLOAD,
    CONTROLLER,
    Record("uncertainty", "1σ of the fitted payload and the sensor bias", fit=True),
    Record("principal", "principal moments and axes of the fitted inertia", fit=True),
    Record("ur_payload", "the payload as the UR controller takes it (set_target_payload)", fit=True),
    Record("provenance", "the fit's inputs, method, software version, time and command", fit=True),
    Record("damping_fit", "the coast fit's b_t, λ_t, λ_r with 1σ and sources", fit=True),
    Record("identification", "the fit's method, verdicts, diagnostics and held-out validation", fit=True),
))
INFORMATIONAL_SECTIONS = tuple(k.name for k in MOCKUP.keys if isinstance(k, Record))


def load_mockup(source: ConfigSource = DEFAULT_MOCKUP, where: str = "(mapping)") -> MockupConfig:
    """Load and validate a mock-up config (``payload`` and ``controller`` sections) from a file or a mapping
    (``where`` names the mapping in errors)."""
    p, name, data = read_source(source, where)
    v = read(MOCKUP, data, name)
    payload = payload_of(v["payload"], name, "payload")
    controller = controller_of(v["controller"], data.get("controller") or {}, name, "controller")
    extra = {k: data[k] for k in INFORMATIONAL_SECTIONS if k in data}
    return MockupConfig(payload, controller, p, extra)


def controller_over(base: ControllerParams, given: Any, path: str, where: str) -> ControllerParams:
    """``base`` with the keys of ``given`` (a sidecar's possibly partial ``controller``), each checked as in a config
    file; ``path`` and ``where`` name it in errors."""
    merged: Any = given
    if isinstance(given, dict):
        merged = {**controller_to_dict(base), **given}
        if isinstance(given.get("push_phase"), dict):
            merged["push_phase"] = {**controller_to_dict(base)["push_phase"], **given["push_phase"]}
    return controller_of(read(CONTROLLER, merged, path, where), given, path, where)


def partial_body(given: Any, path: str, where: str) -> tuple[float | None, NDArray[np.float64] | None]:
    """The mass (kg) and inertia about the CoM (3×3, kg·m², {T} axes) of a possibly partial ``payload`` (a
    sidecar's), each key checked as in a config file; ``None`` for an absent one."""
    v = read(PAYLOAD, given, path, where, partial=True)
    inertia = v.get("inertia")
    return v.get("mass"), (np.diag(inertia) if inertia is not None and inertia.shape == (3,) else inertia)


def controller_to_dict(params: ControllerParams) -> dict[str, Any]:
    """Plain-YAML form of the ``controller`` section (lists for pairs, a mapping for ``push_phase``)."""
    ctrl = {f.name: getattr(params, f.name) for f in fields(ControllerParams)}
    ctrl["brake_joint_speed"] = list(ctrl["brake_joint_speed"])
    ctrl["brake_zone"] = list(ctrl["brake_zone"])
    for key in ("contact_normal", "contact_point"):
        if ctrl[key] is not None:
            ctrl[key] = list(ctrl[key])
    ctrl["push_phase"] = {f.name: getattr(params.push_phase, f.name) for f in fields(PushPhaseOptions)}
    sc = ctrl.pop("sensor_correction")
    if sc is not None:
        ctrl["sensor_correction"] = sensor_correction_to_dict(sc)
    return ctrl


def sensor_correction_to_dict(sc: SensorCorrection) -> dict[str, Any]:
    """Plain-YAML form of ``controller.sensor_correction`` (the inverse of its loader; NaN σ as null)."""
    def rows(a: NDArray[np.float64]) -> list[list[float | None]]:
        return [[float(v) if math.isfinite(float(v)) else None for v in row] for row in a]

    out: dict[str, Any] = {"apply": bool(sc.apply), "velocity_tolerance": float(sc.velocity_tolerance),
                           "coulomb": rows(sc.coulomb), "viscous": rows(sc.viscous), "gravity": rows(sc.gravity)}
    if sc.std is not None:
        out["std"] = {"coulomb": rows(sc.std[:, :N_JOINTS]), "viscous": rows(sc.std[:, N_JOINTS:2 * N_JOINTS]),
                      "gravity": rows(sc.std[:, 2 * N_JOINTS:])}
    if sc.provenance:
        out["provenance"] = sc.provenance
    return out


def mockup_to_dict(cfg: MockupConfig) -> dict[str, Any]:
    """Plain-YAML form of a mock-up config, the inverse of :func:`load_mockup`."""
    out: dict[str, Any] = {
        "payload": {
            "mass": float(cfg.payload.mass),
            "com": [float(x) for x in cfg.payload.com],
            "inertia": [[float(x) for x in row] for row in cfg.payload.inertia],
        },
        "controller": controller_to_dict(cfg.controller),
    }
    out.update(cfg.extra)
    return out


__all__ = ["CONTROLLER", "DEFAULT_MOCKUP", "INFORMATIONAL_SECTIONS", "MAX_PAYLOAD_KG", "MOCKUP", "PAYLOAD",
           "PAPER_RATE_HZ", "PUSH_PHASE", "PUSH_PHASE_SOURCES", "RATE_TOLERANCE", "REQUIRED", "ControllerParams",
           "MockupConfig", "PushPhaseOptions", "controller_of", "controller_over", "controller_to_dict",
           "load_mockup", "mockup_to_dict", "partial_body", "payload_keys", "payload_of", "sensor_correction_to_dict"]
