# Over 500 lines on purpose: the one loader of every YAML file, so all of them are checked by the same _Section
# rules and fail with the same one-line ConfigError (splitting it would split that contract).
"""The one loader for the project's YAML files: mock-up/controller config, robot limits, simulator scenarios.

Every file is validated on load: unknown keys, wrong shapes and out-of-range values raise :class:`ConfigError`
naming the file, the key, what is wrong and how to fix it, before anything moves.
Writing a config (atomically) is :func:`write_yaml_atomic`.
"""

from __future__ import annotations

import math
import os
import shutil
import stat
import tempfile
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import yaml
from numpy.typing import NDArray

from configs import CONFIG_DIR, SCENARIO_DIR
from control.payload import InertialParams, combined_body
from control.sensor_correction import N_JOINTS, SensorCorrection
from control.yaml_io import YamlFileError, load_yaml
from trajectories.limits import RobotLimits
from trajectories.ur10e import HOME_Q, JOINT_SPEED_LIMIT, joint_inertia_diagonal

DEFAULT_MOCKUP = CONFIG_DIR / "mockup.yaml"
DEFAULT_ROBOT = CONFIG_DIR / "robot.yaml"
DEFAULT_SCENARIO = SCENARIO_DIR / "default.yaml"
PAPER_RATE_HZ = 125.0
RATE_TOLERANCE = 1e-3
"""Relative difference below which two control rates are the same rate (:meth:`ControllerParams.for_rate`)."""


class ConfigError(ValueError):
    """A config file is missing, unreadable, or has a bad value. The message says where and how to fix it."""

    def __init__(self, path: str | Path, key: str, problem: str, fix: str = "") -> None:
        self.path, self.key, self.problem, self.fix = str(path), key, problem, fix
        where = f"{path}: {key}: " if key else f"{path}: "
        super().__init__(where + problem + (f" ({fix})" if fix else ""))


# ----------------------------------------------------------------------------------------------- reading helpers


class _Section:
    """Strict view of one mapping: every key must be read or it is an unknown key."""

    def __init__(self, path: Path, prefix: str, data: Any) -> None:
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(path, prefix or "(top level)", f"must be a mapping, got {type(data).__name__}")
        self.path, self.prefix, self.data = path, prefix, data
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = None) -> Any:
        self.used.add(name)
        return self.data.get(name, default)

    def section(self, name: str) -> "_Section":
        return _Section(self.path, self.key(name), self.raw(name))

    def number(self, name: str, default: float | None = None, *, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False, hi_open: bool = False, unit: str = "") -> float:
        value = self.raw(name, default)
        if value is None:
            raise ConfigError(self.path, self.key(name), "is required", f"add `{name}:` with a number{_unit(unit)}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
            raise ConfigError(self.path, self.key(name), f"must be a finite number{_unit(unit)}, got {value!r}")
        v = float(value)
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise ConfigError(self.path, self.key(name), f"must be {'>' if lo_open else '≥'} {lo:g}{_unit(unit)}, got {v:g}")
        if hi is not None and (v > hi or (hi_open and v == hi)):
            raise ConfigError(self.path, self.key(name), f"must be {'<' if hi_open else '≤'} {hi:g}{_unit(unit)}, got {v:g}")
        return v

    def integer(self, name: str, default: int | None = None, *, lo: int | None = None) -> int:
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(self.path, self.key(name), f"must be a whole number, got {value!r}")
        if lo is not None and value < lo:
            raise ConfigError(self.path, self.key(name), f"must be ≥ {lo}, got {value}")
        return int(value)

    def boolean(self, name: str, default: bool) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise ConfigError(self.path, self.key(name), f"must be true or false, got {value!r}")
        return value

    def string(self, name: str, default: str | None = None, choices: Iterable[str] | None = None) -> str:
        value = self.raw(name, default)
        if not isinstance(value, str):
            raise ConfigError(self.path, self.key(name), f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise ConfigError(self.path, self.key(name), f"must be one of {sorted(choices)}, got {value!r}")
        return value

    def array(self, name: str, shape: tuple[int, ...], default: Any = None, unit: str = "") -> NDArray[np.float64]:
        value = self.raw(name, default)
        if value is None:
            raise ConfigError(self.path, self.key(name), "is required", f"give a list of shape {shape}{_unit(unit)}")
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(self.path, self.key(name), f"must be numbers of shape {shape}{_unit(unit)}, got {value!r}") from None
        if arr.shape != shape:
            raise ConfigError(self.path, self.key(name), f"must have shape {shape}{_unit(unit)}, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ConfigError(self.path, self.key(name), "must hold finite numbers only")
        return arr

    def done(self, allowed_extra: Iterable[str] = ()) -> None:
        unknown = sorted(set(self.data) - self.used - set(allowed_extra))
        if unknown:
            known = sorted(self.used | set(allowed_extra))
            raise ConfigError(self.path, self.key(unknown[0]), "unknown key", f"known keys here: {', '.join(known)}")


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def _read_yaml(path: str | Path) -> tuple[Path, Any]:
    p = Path(path)
    if not p.exists():
        raise ConfigError(p, "", "file not found", "check the path, or omit the option to use the shipped default")
    try:
        return p, load_yaml(p, "config file")
    except YamlFileError as exc:
        raise ConfigError(p, "", exc.located_problem, exc.fix) from None


MAX_PAYLOAD_KG = 12.5
"""The UR10e's rated payload (kg; UR10e technical specifications)."""


def _payload(sec: _Section, require_consistent: bool = True) -> InertialParams:
    mass = sec.number("mass", lo=0.0, lo_open=True, hi=MAX_PAYLOAD_KG, unit="kg")
    com = sec.array("com", (3,), unit="m, {T}")
    if np.linalg.norm(com) > 1.0:
        raise ConfigError(sec.path, sec.key("com"), f"is {np.linalg.norm(com):.3f} m from the flange",
                          "the CoM is given in metres, not millimetres")
    raw_inertia = sec.raw("inertia")
    shape = (3,) if raw_inertia is not None and np.ndim(raw_inertia) == 1 else (3, 3)
    inertia = sec.array("inertia", shape, unit="kg·m², about the CoM, {T} axes")
    if inertia.shape == (3, 3) and not np.allclose(inertia, inertia.T, atol=1e-9):
        raise ConfigError(sec.path, sec.key("inertia"), "must be symmetric")
    params = InertialParams(mass, com, inertia)
    if require_consistent and not params.is_physically_consistent():
        moments = np.linalg.eigvalsh(params.inertia)
        raise ConfigError(sec.path, sec.key("inertia"),
                          f"is not physically consistent (principal moments {np.round(moments, 5).tolist()} kg·m²)",
                          "every principal moment must be > 0 and smaller than the sum of the other two")
    return params


# ------------------------------------------------------------------------------------------------ controller


PUSH_PHASE_SOURCES = ("measured", "commanded")


@dataclass(frozen=True)
class PushPhaseOptions:
    """The improved push phase, one option per improvement (``controller.push_phase``; docs/push-phase.md).

    Read only when ``inertial_compensation`` is true; the defaults are the improved mode as measured. The paper's
    behaviour is ``inertial_compensation: false``, whatever these say.
    """

    source: str = "measured"  # motion for the inertial reaction: "measured" (joints) or "commanded" (model, 1 step behind)
    lead_steps: float = 0.5  # steps the differenced joint acceleration is extrapolated towards the sample
    com_referenced_torque: bool = True  # condition the torque about the CoM (Eq. 13 with the compensated wrench)
    impulse_gate: bool = True  # give back what Eqs. 7–8 cut from a confirmed contact
    contact_ema_gain: float | None = 4.0  # one EMA α = gain·α0 at every speed; None: Eq. 9's speed switch
    torque_ema_gain: float | None = 8.0  # the same for the torque; None: contact_ema_gain
    impulse_preserving_ema: bool = True  # keep what is still to come out of the EMA when α changes
    residual_drag: float = 0.0  # N·s/m of a known velocity-proportional residual force added back (0: none)
    report_contact_until_settled: bool = True  # the logged force counter stays saturated until the push stops
    wrench_skew_s: float | None = None  # s the wrench lags the motion; None: the robot config's servo_response (else 0)


@dataclass(frozen=True)
class ControllerParams:
    """Admittance-controller parameters (Table 1); per-step values hold at ``rate_hz``."""

    rate_hz: float = PAPER_RATE_HZ
    translational_damping: float = 3.0  # b_t, N·s/m
    translational_decay: float = 0.9998  # λ_t per step
    rotational_decay: float = 0.970  # λ_r per step
    force_deadband: float = 2.5  # N, per axis
    torque_deadband: float = 0.20  # N·m, per axis
    confirmation_steps: int = 8  # N_conf at rate_hz
    force_spike: float = 50.0  # N, |F| above is a spike
    torque_spike: float = 8.0  # N·m, |τ| above is a spike
    force_ema_alpha: float = 0.06  # α0 per step
    torque_ema_alpha: float = 0.03  # α0 per step
    ema_speed_threshold: float = 0.005  # m/s
    ema_low_speed_gain: float = 1.5
    ema_high_speed_gain: float = 0.4
    ema_reset_unconfirmed: bool = True  # paper mode: the EMA's output and state are zero while its channel is unconfirmed
    max_speed: float = 0.2  # m/s
    max_angular_speed: float = 0.5  # rad/s
    servo_lookahead: float = 0.05  # s
    servo_gain: float = 500.0
    brake_joint_speed: tuple[float, float] = (0.6, 1.5)  # rad/s: β from 1 at the first to 0 at the second
    brake_zone: tuple[float, float] = (0.12, 0.05)  # rad from a singularity: β from 1 at the first to 0 at the second
    bias_samples: int = 500  # at rate_hz
    bias_max_force_std: float = 0.6  # N: more wrench variation while calibrating means someone touches the mock-up
    bias_max_torque_std: float = 0.05  # N·m
    inertial_compensation: bool = False  # issue 8: add back the mock-up's inertial reaction (off = the paper)
    compensation_gain: float = 1.0  # fraction of the inertial reaction added back
    push_phase: PushPhaseOptions = PushPhaseOptions()  # the improved mode's options (with inertial_compensation)
    online_identification: bool = False  # issue 17: estimate the payload while running and take significant changes
    sensor_correction: SensorCorrection | None = None  # issue 15 §2: the reading's fitted systematic errors (None: none)
    # --- contact mode (control/law/contact_mode.py): a chaser's strike emulated through the servo's delay
    contact_emulation: bool = False  # off: the paper's (or the improved) pipeline bit for bit
    contact_stiffness: float = 1.0e4  # N/m: K̂, the chaser contact's stiffness the virtual correction assumes
    contact_damping: float = 0.0  # N·s/m: D̂, its damping
    contact_threshold: float = 1.5  # N: |F̂| above this is a contact (no confirmation wait, no spike rejection)
    contact_force_limit: float = 400.0  # N: a contact reading above this is a fault (rejected whole, as a spike)
    contact_friction: float | None = None  # μ̂ of the contact; None: the reading's tangential force, scaled
    contact_normal: tuple[float, float, float] | None = None  # {T}: the direction a contact pushes the body; None: F̂'s
    contact_point: tuple[float, float, float] | None = None  # m, {T}: where the chaser strikes; None: F̂'s line of action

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


def _controller(sec: _Section) -> ControllerParams:
    d = ControllerParams()
    n = sec.number
    kw: dict[str, Any] = dict(
        rate_hz=n("rate_hz", d.rate_hz, lo=1.0, hi=1000.0, unit="Hz"),
        translational_damping=n("translational_damping", d.translational_damping, lo=0.0, unit="N·s/m"),
        translational_decay=n("translational_decay", d.translational_decay, lo=0.0, lo_open=True, hi=1.0),
        rotational_decay=n("rotational_decay", d.rotational_decay, lo=0.0, lo_open=True, hi=1.0),
        force_deadband=n("force_deadband", d.force_deadband, lo=0.0, unit="N"),
        torque_deadband=n("torque_deadband", d.torque_deadband, lo=0.0, unit="N·m"),
        confirmation_steps=sec.integer("confirmation_steps", d.confirmation_steps, lo=1),
        force_spike=n("force_spike", d.force_spike, lo=0.0, lo_open=True, unit="N"),
        torque_spike=n("torque_spike", d.torque_spike, lo=0.0, lo_open=True, unit="N·m"),
        force_ema_alpha=n("force_ema_alpha", d.force_ema_alpha, lo=0.0, lo_open=True, hi=1.0),
        torque_ema_alpha=n("torque_ema_alpha", d.torque_ema_alpha, lo=0.0, lo_open=True, hi=1.0),
        ema_speed_threshold=n("ema_speed_threshold", d.ema_speed_threshold, lo=0.0, unit="m/s"),
        ema_low_speed_gain=n("ema_low_speed_gain", d.ema_low_speed_gain, lo=0.0, lo_open=True),
        ema_high_speed_gain=n("ema_high_speed_gain", d.ema_high_speed_gain, lo=0.0, lo_open=True),
        ema_reset_unconfirmed=sec.boolean("ema_reset_unconfirmed", d.ema_reset_unconfirmed),
        max_speed=n("max_speed", d.max_speed, lo=0.0, lo_open=True, hi=1.0, unit="m/s"),
        max_angular_speed=n("max_angular_speed", d.max_angular_speed, lo=0.0, lo_open=True, hi=3.0, unit="rad/s"),
        servo_lookahead=n("servo_lookahead", d.servo_lookahead, lo=0.03, hi=0.2, unit="s"),
        servo_gain=n("servo_gain", d.servo_gain, lo=100.0, hi=2000.0),
        bias_samples=sec.integer("bias_samples", d.bias_samples, lo=1),
        bias_max_force_std=n("bias_max_force_std", d.bias_max_force_std, lo=0.0, lo_open=True, unit="N"),
        bias_max_torque_std=n("bias_max_torque_std", d.bias_max_torque_std, lo=0.0, lo_open=True, unit="N·m"),
        inertial_compensation=sec.boolean("inertial_compensation", d.inertial_compensation),
        compensation_gain=n("compensation_gain", d.compensation_gain, lo=0.0, hi=1.0),
        online_identification=sec.boolean("online_identification", d.online_identification),
    )
    # --- contact mode (begin)
    kw.update(
        contact_emulation=sec.boolean("contact_emulation", d.contact_emulation),
        contact_stiffness=n("contact_stiffness", d.contact_stiffness, lo=1.0e2, hi=1.0e6, unit="N/m"),
        contact_damping=n("contact_damping", d.contact_damping, lo=0.0, unit="N·s/m"),
        contact_threshold=n("contact_threshold", d.contact_threshold, lo=0.0, lo_open=True, unit="N"),
        contact_force_limit=n("contact_force_limit", d.contact_force_limit, lo=0.0, lo_open=True, unit="N"),
        contact_friction=n("contact_friction", lo=0.0, hi=2.0)
        if sec.has("contact_friction") and sec.raw("contact_friction") is not None else None,
    )
    if sec.has("contact_normal") and sec.raw("contact_normal") is not None:
        normal = sec.array("contact_normal", (3,), unit="{T}")
        if float(np.linalg.norm(normal)) < 1e-9:
            raise ConfigError(sec.path, sec.key("contact_normal"), "must not be zero",
                              "give the direction the chaser pushes the mock-up, in {T}, or leave it out")
        kw["contact_normal"] = tuple(float(x) for x in normal / np.linalg.norm(normal))
    if sec.has("contact_point") and sec.raw("contact_point") is not None:
        kw["contact_point"] = tuple(float(x) for x in sec.array("contact_point", (3,), unit="m, {T}"))
    if kw["contact_emulation"] and not kw["inertial_compensation"]:
        raise ConfigError(sec.path, sec.key("contact_emulation"), "needs inertial_compensation: true (the contact "
                          "force is the reading plus the mock-up's own inertial reaction)", "add inertial_compensation: true")
    # --- contact mode (end)
    if sec.has("push_phase"):
        kw["push_phase"] = _push_phase(sec.section("push_phase"))
    if sec.has("sensor_correction") and sec.raw("sensor_correction") is not None:
        kw["sensor_correction"] = _sensor_correction(sec.section("sensor_correction"))
    if kw["inertial_compensation"]:
        # The improved push phase's EMA gives out, after the counter drops, the impulse still in it: that tail is
        # part of the push's momentum (docs/push-phase.md), so the paper mode's reset does not apply there.
        if sec.has("ema_reset_unconfirmed") and kw["ema_reset_unconfirmed"]:
            raise ConfigError(sec.path, sec.key("ema_reset_unconfirmed"),
                              "true contradicts inertial_compensation: true (the improved push phase's EMA keeps "
                              "the push's impulse after the counter drops; docs/push-phase.md)",
                              "set ema_reset_unconfirmed: false, or inertial_compensation: false for the paper's reset")
        kw["ema_reset_unconfirmed"] = False
    bjs = sec.array("brake_joint_speed", (2,), list(d.brake_joint_speed), unit="rad/s")
    if not 0.0 < bjs[0] < bjs[1]:
        raise ConfigError(sec.path, sec.key("brake_joint_speed"), f"must be [start, stop] with 0 < start < stop, got {bjs.tolist()}")
    bz = sec.array("brake_zone", (2,), list(d.brake_zone), unit="rad")
    if not bz[0] > bz[1] >= 0.0:
        raise ConfigError(sec.path, sec.key("brake_zone"), f"must be [start, stop] with start > stop ≥ 0, got {bz.tolist()}")
    kw["brake_joint_speed"] = (float(bjs[0]), float(bjs[1]))
    kw["brake_zone"] = (float(bz[0]), float(bz[1]))
    for name in ("force_ema_alpha", "torque_ema_alpha"):
        if kw[name] * kw["ema_low_speed_gain"] > 1.0:
            raise ConfigError(sec.path, sec.key(name), f"times ema_low_speed_gain is {kw[name] * kw['ema_low_speed_gain']:g} > 1",
                              "an EMA coefficient above 1 is unstable")
    sec.done()
    return ControllerParams(**kw)


def _sensor_correction(sec: _Section) -> SensorCorrection:
    """``controller.sensor_correction`` (``ident fit --sensor-correction`` writes it; :mod:`control.sensor_correction`).
    ``apply`` is off unless said: a config that only carries the model runs the paper's pipeline bit for bit."""
    eps = sec.number("velocity_tolerance", lo=0.0, lo_open=True, hi=1.0, unit="rad/s")
    blocks = [sec.array("coulomb", (6, N_JOINTS), unit="N, N·m"), sec.array("viscous", (6, N_JOINTS), unit="N·s/rad"),
              sec.array("gravity", (6, 3), unit="N, N·m per unit gravity direction")]
    k = np.hstack(blocks)
    std = None
    if sec.has("std") and sec.raw("std") is not None:
        s = _Section(sec.path, sec.key("std"), sec.raw("std"))
        parts = []
        for name, cols in (("coulomb", N_JOINTS), ("viscous", N_JOINTS), ("gravity", 3)):
            raw = s.raw(name)
            try:
                arr = np.array([[np.nan if v is None else float(v) for v in row] for row in raw], dtype=float)
            except (TypeError, ValueError):
                raise ConfigError(sec.path, s.key(name), f"must be a 6×{cols} list of numbers or null") from None
            if arr.shape != (6, cols):
                raise ConfigError(sec.path, s.key(name), f"must have shape (6, {cols}), got {arr.shape}")
            parts.append(arr)
        s.done()
        std = np.hstack(parts)
    prov = sec.raw("provenance")
    out = SensorCorrection(k, eps, sec.boolean("apply", False), std, prov if isinstance(prov, dict) else None)
    sec.done()
    return out


def _push_phase(sec: _Section) -> PushPhaseOptions:
    d = PushPhaseOptions()

    def gain(name: str, default: float | None) -> float | None:
        if not sec.has(name):
            return default
        if sec.raw(name) is None:
            return None  # null: the fallback documented on the field
        return sec.number(name, default, lo=0.0, lo_open=True, hi=50.0)  # α = min(1, gain·α0)

    opts = PushPhaseOptions(
        source=sec.string("source", d.source, choices=PUSH_PHASE_SOURCES),
        lead_steps=sec.number("lead_steps", d.lead_steps, lo=0.0, hi=2.0),
        com_referenced_torque=sec.boolean("com_referenced_torque", d.com_referenced_torque),
        impulse_gate=sec.boolean("impulse_gate", d.impulse_gate),
        contact_ema_gain=gain("contact_ema_gain", d.contact_ema_gain),
        torque_ema_gain=gain("torque_ema_gain", d.torque_ema_gain),
        impulse_preserving_ema=sec.boolean("impulse_preserving_ema", d.impulse_preserving_ema),
        residual_drag=sec.number("residual_drag", d.residual_drag, lo=0.0, hi=200.0, unit="N·s/m"),
        report_contact_until_settled=sec.boolean("report_contact_until_settled", d.report_contact_until_settled),
        wrench_skew_s=sec.number("wrench_skew_s", lo=0.0, hi=0.1, unit="s")
        if sec.has("wrench_skew_s") and sec.raw("wrench_skew_s") is not None else None,
    )
    sec.done()
    return opts


# ---------------------------------------------------------------------------------------------------- mock-up


@dataclass(frozen=True)
class MockupConfig:
    """What ``control run`` consumes and ``ident fit`` writes: the payload and the controller parameters."""

    payload: InertialParams
    controller: ControllerParams
    path: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # informational sections (uncertainty, provenance, …)


INFORMATIONAL_SECTIONS = ("uncertainty", "principal", "ur_payload", "provenance", "damping_fit", "identification")


def load_mockup(path: str | Path = DEFAULT_MOCKUP) -> MockupConfig:
    """Load and validate a mock-up config (``payload`` and ``controller`` sections)."""
    p, data = _read_yaml(path)
    top = _Section(p, "", data)
    payload = _payload(top.section("payload"))
    controller = _controller(top.section("controller"))
    extra = {k: top.raw(k) for k in INFORMATIONAL_SECTIONS if top.has(k)}
    top.done()
    return MockupConfig(payload, controller, p, extra)


def controller_to_dict(params: ControllerParams) -> dict[str, Any]:
    """Plain-YAML form of the ``controller`` section (lists for pairs, a mapping for ``push_phase``)."""
    ctrl = {f.name: getattr(params, f.name) for f in fields(ControllerParams)}
    ctrl["brake_joint_speed"] = list(ctrl["brake_joint_speed"])
    ctrl["brake_zone"] = list(ctrl["brake_zone"])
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
    ctrl = controller_to_dict(cfg.controller)
    out: dict[str, Any] = {
        "payload": {
            "mass": float(cfg.payload.mass),
            "com": [float(x) for x in cfg.payload.com],
            "inertia": [[float(x) for x in row] for row in cfg.payload.inertia],
        },
        "controller": ctrl,
    }
    out.update(cfg.extra)
    return out


def _umask() -> int:
    """The process umask (read by setting it and putting it back: the only portable way)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_yaml_atomic(path: str | Path, data: dict[str, Any], header: str = "", backup: bool = True) -> Path | None:
    """Write YAML through a temporary file and a rename, so a crash never leaves half a file
    (:func:`write_text_atomic`). Returns the path of the backup of the previous file (``NAME.bak``) when there was one.
    """
    text = header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)
    return write_text_atomic(path, text, backup)


def write_text_atomic(path: str | Path, text: str, backup: bool = True) -> Path | None:
    """Write ``text`` through a temporary file and a rename, so a crash never leaves half a file.

    The file keeps the mode of the one it replaces (a new one gets ``0o666`` less the umask, like any file the
    user creates; ``mkstemp`` alone would make every rewrite ``0o600``); so does the backup.
    Returns the path of the backup of the previous file (``NAME.bak``) when there was one.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    backup_path = None
    try:
        mode = stat.S_IMODE(target.stat().st_mode) if target.exists() else 0o666 & ~_umask()
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fchmod(handle.fileno(), mode)
            os.fsync(handle.fileno())
        if backup and target.exists():
            backup_path = target.with_name(target.name + ".bak")
            shutil.copyfile(target, backup_path)
            shutil.copymode(target, backup_path)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return backup_path


# ------------------------------------------------------------------------------------------------ robot limits


def load_robot_limits(path: str | Path = DEFAULT_ROBOT) -> RobotLimits:
    """Load and validate the robot limits file."""
    p, data = _read_yaml(path)
    top = _Section(p, "", data)
    ws = top.section("workspace")
    lo, hi = ws.array("min", (3,), unit="m"), ws.array("max", (3,), unit="m")
    radius = ws.number("payload_radius", 0.0, lo=0.0, hi=1.0, unit="m")
    ws.done()
    if np.any(lo >= hi):
        raise ConfigError(p, "workspace", f"min {lo.tolist()} must be below max {hi.tolist()} on every axis")
    if np.any(hi - lo <= 2.0 * radius):
        axis = "xyz"[int(np.argmin(hi - lo))]
        raise ConfigError(p, "workspace.payload_radius",
                          f"{radius:g} m leaves no room: the box is {float(np.min(hi - lo)):.3f} m wide along {axis}",
                          "give the mock-up's radius about the flange origin (m), smaller than half the box")
    # Every check is on the flange origin: keeping a sphere of the mock-up's radius inside the box is keeping the
    # flange inside the box shrunk by that radius.
    lo, hi = lo + radius, hi - radius
    limits = RobotLimits(
        home_q=top.array("home_q", (6,), HOME_Q.tolist(), unit="rad"),
        workspace_min=lo,
        workspace_max=hi,
        max_tcp_speed=top.number("max_tcp_speed", 0.5, lo=0.0, lo_open=True, unit="m/s"),
        max_tcp_acceleration=top.number("max_tcp_acceleration", 3.0, lo=0.0, lo_open=True, unit="m/s²"),
        max_tcp_angular_speed=top.number("max_tcp_angular_speed", 1.0, lo=0.0, lo_open=True, unit="rad/s"),
        max_tcp_angular_acceleration=top.number("max_tcp_angular_acceleration", 6.0, lo=0.0, lo_open=True, unit="rad/s²"),
        joint_speed_max=top.array("joint_speed_max", (6,), list(JOINT_SPEED_LIMIT), unit="rad/s"),
        joint_position_min=top.array("joint_position_min", (6,), [-2 * math.pi] * 6, unit="rad"),
        joint_position_max=top.array("joint_position_max", (6,), [2 * math.pi] * 6, unit="rad"),
        singularity_margin=top.number("singularity_margin", 0.12, lo=0.0, hi=1.0, unit="rad"),
        payload_radius=radius,
        joint_acceleration_max=top.array("joint_acceleration_max", (6,), [20.0] * 6, unit="rad/s²"),
    )
    if np.any(limits.joint_acceleration_max <= 0.0):
        raise ConfigError(p, "joint_acceleration_max", f"must be > 0 rad/s² for every joint, got "
                          f"{limits.joint_acceleration_max.tolist()}")
    if top.has(SERVO_RESPONSE_KEY):
        _servo_response(top.section(SERVO_RESPONSE_KEY))  # checked here too, so a bad one never goes unnoticed
    top.done()
    return limits


SERVO_RESPONSE_KEY = "servo_response"
"""The robot config's section written by ``control characterize`` (issue 15)."""
SERVO_AXES = ("x", "y", "z", "rx", "ry", "rz")
"""Axes a servo response is measured on: translations along and rotations about the world axes."""


@dataclass(frozen=True)
class ServoResponse:
    """A measured servo response (``servo_response:`` of a robot config; ``control characterize``, issue 15).

    Per axis (``axes``): the extra delay ``d`` (s) and first-order lag ``τ`` (s) of the command-to-actual response
    beyond the controller's servo model, with 1σ; the summary values are the worst axis (largest ``d + τ``). The
    wrench–motion skew ``s`` (s): the wrench sample is that much older than the motion sample it comes with.
    """

    extra_delay_s: float
    extra_delay_std_s: float
    lag_time_constant_s: float
    lag_time_constant_std_s: float
    wrench_skew_s: float | None
    wrench_skew_std_s: float | None
    lookahead_s: float  # the servoL settings it was measured with
    gain: float
    rate_hz: float
    axes: dict[str, dict[str, Any]]
    provenance: dict[str, Any]


def _servo_response(sec: _Section) -> ServoResponse:
    n = sec.number
    skew = sec.raw("wrench_skew_s")
    axes = sec.raw("axes", {}) or {}
    if not isinstance(axes, dict) or not set(axes) <= set(SERVO_AXES):
        raise ConfigError(sec.path, sec.key("axes"), f"must map axis names ({', '.join(SERVO_AXES)}) to figures",
                          "re-run control characterize")
    provenance = sec.raw("provenance", {})
    if not isinstance(provenance, dict) or "date" not in provenance:
        raise ConfigError(sec.path, sec.key("provenance"), "must say where the response was measured (date, robot)",
                          "re-run control characterize; a response without provenance is not trusted")
    resp = ServoResponse(
        extra_delay_s=n("extra_delay_s", lo=-0.05, hi=0.5, unit="s"),
        extra_delay_std_s=n("extra_delay_std_s", lo=0.0, unit="s"),
        lag_time_constant_s=n("lag_time_constant_s", lo=0.0, hi=1.0, unit="s"),
        lag_time_constant_std_s=n("lag_time_constant_std_s", lo=0.0, unit="s"),
        wrench_skew_s=None if skew is None else n("wrench_skew_s", lo=-0.05, hi=0.1, unit="s"),
        wrench_skew_std_s=None if skew is None else n("wrench_skew_std_s", lo=0.0, unit="s"),
        lookahead_s=n("lookahead_s", lo=0.03, hi=0.2, unit="s"),
        gain=n("gain", lo=100.0, hi=2000.0),
        rate_hz=n("rate_hz", lo=1.0, hi=1000.0, unit="Hz"),
        axes=dict(axes),
        provenance=dict(provenance),
    )
    sec.raw("model")
    sec.raw("worst_axis")
    sec.done()
    return resp


def load_servo_response(path: str | Path = DEFAULT_ROBOT) -> ServoResponse | None:
    """The measured servo response of a robot config, or None when it has none (checked as every config)."""
    p, data = _read_yaml(path)
    top = _Section(p, "", data)
    if not top.has(SERVO_RESPONSE_KEY):
        return None
    return _servo_response(top.section(SERVO_RESPONSE_KEY))


def servo_response_of_text(text: str, path: str | Path) -> ServoResponse:
    """Check a robot config's text before it is written: the ``servo_response:`` it carries, parsed as on load."""
    data = yaml.safe_load(text)
    return _servo_response(_Section(Path(path), "", data).section(SERVO_RESPONSE_KEY))


def with_servo_response(text: str, response: dict[str, Any]) -> str:
    """A robot config's text with its ``servo_response:`` section replaced by (or extended with) ``response``; every
    other line, comments included, kept as it was."""
    lines = text.splitlines(keepends=True)
    out: list[str] = []
    skipping = False
    for line in lines:
        top_level = bool(line.strip()) and not line[0].isspace() and not line.lstrip().startswith("#")
        if top_level:
            skipping = line.split(":", 1)[0].strip() == SERVO_RESPONSE_KEY
        if not skipping:
            out.append(line)
    body = "".join(out).rstrip("\n")
    block = yaml.safe_dump({SERVO_RESPONSE_KEY: response}, sort_keys=False, default_flow_style=None,
                           allow_unicode=True)
    return (body + "\n" if body else "") + block


# --------------------------------------------------------------------------------------------------- scenarios


@dataclass(frozen=True)
class SensorArtefactParams:
    """The sensor's measured artefacts (the model: control/robot/sim/sensor_artefacts.py). Zero / None = off."""

    noise_cutoff_hz: float | None = None  # Hz: first-order low pass of the white noise (f_c)
    noise_ar1: float | None = None  # –: AR(1) coefficient a of the noise, 0 ≤ a < 1 (instead of a cut-off)
    resonance_force: float = 0.0  # N: peak force of a resonance burst (A, force half)
    resonance_torque: float = 0.0  # N·m: peak torque of a burst (A, torque half)
    resonance_rate_hz: float = 0.0  # 1/s: mean rate of bursts (λ_r)
    resonance_frequency_hz: float = 200.0  # Hz: ringing frequency f_r
    resonance_decay_s: float = 0.02  # s: envelope decay time τ_b
    warmup_offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))  # N, N·m: Δ, the settled change
    warmup_time_constant_s: float = 150.0  # s: τ_w
    warmup_elapsed_s: float = 0.0  # s: t_e, time since power-on when the engine starts
    step_rate_hz: float = 0.0  # 1/s: mean rate of step jumps (λ_j)
    step_force: float = 0.0  # N: size J of a jump on one force axis
    step_torque: float = 0.0  # N·m: size J of a jump on one torque axis
    step_duration_s: float = 0.0  # s: how long a jump lasts (0: it stays until the sensor is zeroed)
    crosstalk_viscous: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, 6)))  # N·s/rad, N·m·s/rad: V
    crosstalk_coulomb: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, 6)))  # N, N·m: C
    crosstalk_velocity_tolerance: float = 0.01  # rad/s: ε of the smooth sign
    gravity_offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, 3)))  # N, N·m per unit ĝ: G
    resolution: tuple[float, float] = (0.0, 0.0)  # N, N·m: quantisation step of the reading
    raw_offset: NDArray[np.float64] | None = None  # N, N·m in {T}: ft_raw_wrench's constant offset (None: off)

    @property
    def reshapes_reading(self) -> bool:
        """Whether the reading itself is changed (quantised, or ``ft_raw_wrench`` kept apart from the zeroed one)."""
        return self.raw_offset is not None or any(r > 0.0 for r in self.resolution)

    @property
    def active(self) -> bool:
        """Whether any term is on (an engine skips the model otherwise, so its run stays bit-identical)."""
        return bool(self.noise_cutoff_hz is not None or self.noise_ar1 is not None
                    or (self.resonance_rate_hz > 0.0 and (self.resonance_force > 0.0 or self.resonance_torque > 0.0))
                    or np.any(self.warmup_offset != 0.0)
                    or (self.step_rate_hz > 0.0 and (self.step_force > 0.0 or self.step_torque > 0.0))
                    or np.any(self.crosstalk_viscous != 0.0) or np.any(self.crosstalk_coulomb != 0.0)
                    or np.any(self.gravity_offset != 0.0) or any(r > 0.0 for r in self.resolution)
                    or self.raw_offset is not None)


@dataclass(frozen=True)
class SensorModel:
    """Simulated F/T sensor imperfections."""

    force_noise_std: float = 0.3  # N, 1σ white noise per axis (paper: 0.9 N at 3σ)
    torque_noise_std: float = 0.02  # N·m, 1σ (paper: 0.06 N·m at 3σ)
    bias: NDArray[np.float64] = field(default_factory=lambda: np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03]))
    drift_std: tuple[float, float] = (0.02, 0.002)  # random-walk bias drift: N/√s, N·m/√s
    spike_rate_hz: float = 0.02  # rare electrical spikes per second
    spike_force: float = 80.0  # N, magnitude of a spike
    spike_torque: float = 10.0  # N·m
    velocity_drag: float = 0.0  # N·s/m: a residual force −k·v in the reading (the paper's friction drag)
    wrench_skew_s: float = 0.0  # s: each wrench sample is this much older than the motion sample read with it
    artefacts: SensorArtefactParams = field(default_factory=SensorArtefactParams)  # measured UR artefacts, all off


WRENCH_AXES = ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")
TICK_S = 0.002  # the UR controller's and the simulated sensor's sample period (s)


def _artefacts(s: _Section) -> SensorArtefactParams:
    """The optional artefact keys of ``sensor:`` (control/robot/sim/sensor_artefacts.py); absent keys leave a term off."""
    d = SensorArtefactParams()
    nyquist = 0.5 / TICK_S
    cutoff = s.number("noise_cutoff_hz", lo=0.0, lo_open=True, hi=nyquist, hi_open=True, unit="Hz") \
        if s.has("noise_cutoff_hz") else None
    ar1 = s.number("noise_ar1", lo=0.0, hi=1.0, hi_open=True) if s.has("noise_ar1") else None
    if cutoff is not None and ar1 is not None:
        raise ConfigError(s.path, s.key("noise_ar1"), "cannot be given with noise_cutoff_hz",
                          "give the low pass's cut-off or the AR(1) coefficient, not both")
    r = s.section("resonance")
    w = s.section("warmup")
    j = s.section("steps")
    c = s.section("crosstalk")
    viscous, coulomb = np.zeros((6, 6)), np.zeros((6, 6))
    terms = c.raw("terms", []) or []
    if not isinstance(terms, list):
        raise ConfigError(s.path, c.key("terms"), "must be a list of {axis, joint, viscous, coulomb}")
    for i, item in enumerate(terms):
        ts = _Section(s.path, f"{c.key('terms')}[{i}]", item)
        axis = WRENCH_AXES.index(ts.string("axis", None, WRENCH_AXES))
        joint = ts.integer("joint", None, lo=1)
        if joint > 6:
            raise ConfigError(s.path, ts.key("joint"), f"must be 1–6 (base to wrist 3), got {joint}")
        viscous[axis, joint - 1] += ts.number("viscous", 0.0, unit="N·s/rad or N·m·s/rad")
        coulomb[axis, joint - 1] += ts.number("coulomb", 0.0, unit="N or N·m")
        ts.done()
    params = SensorArtefactParams(
        noise_cutoff_hz=cutoff,
        noise_ar1=ar1,
        resonance_force=r.number("force", d.resonance_force, lo=0.0, unit="N"),
        resonance_torque=r.number("torque", d.resonance_torque, lo=0.0, unit="N·m"),
        resonance_rate_hz=r.number("rate_hz", d.resonance_rate_hz, lo=0.0, unit="1/s"),
        resonance_frequency_hz=r.number("frequency_hz", d.resonance_frequency_hz, lo=0.0, lo_open=True,
                                        hi=nyquist, hi_open=True, unit="Hz"),
        resonance_decay_s=r.number("decay_s", d.resonance_decay_s, lo=0.0, lo_open=True, unit="s"),
        warmup_offset=w.array("offset", (6,), d.warmup_offset.tolist(), unit="N, N·m in {T}"),
        warmup_time_constant_s=w.number("time_constant_s", d.warmup_time_constant_s, lo=0.0, lo_open=True, unit="s"),
        warmup_elapsed_s=w.number("elapsed_s", d.warmup_elapsed_s, lo=0.0, unit="s"),
        step_rate_hz=j.number("rate_hz", d.step_rate_hz, lo=0.0, unit="1/s"),
        step_force=j.number("force", d.step_force, lo=0.0, unit="N"),
        step_torque=j.number("torque", d.step_torque, lo=0.0, unit="N·m"),
        step_duration_s=j.number("duration_s", d.step_duration_s, lo=0.0, unit="s"),
        crosstalk_viscous=viscous,
        crosstalk_coulomb=coulomb,
        crosstalk_velocity_tolerance=c.number("velocity_tolerance", d.crosstalk_velocity_tolerance, lo=0.0,
                                              unit="rad/s"),
        gravity_offset=s.array("gravity_offset", (6, 3), d.gravity_offset.tolist(), unit="N, N·m per unit ĝ"),
        resolution=tuple(float(x) for x in s.array("resolution", (2,), list(d.resolution), unit="N, N·m")),  # type: ignore[arg-type]
        raw_offset=s.array("raw_offset", (6,), unit="N, N·m in {T}") if s.has("raw_offset") else None,
    )
    if min(params.resolution) < 0.0:
        raise ConfigError(s.path, s.key("resolution"), f"must be ≥ 0 N, N·m, got {list(params.resolution)}",
                          "0 leaves the reading unquantised")
    for sec in (r, w, j, c):
        sec.done()
    return params


@dataclass(frozen=True)
class Push:
    """A scripted operator push on the mock-up."""

    start_s: float
    duration_s: float
    force: NDArray[np.float64]  # N, world axes, peak
    point: NDArray[np.float64] | None = None  # m, {T}; None = at the CoM
    torque: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))  # N·m, world, pure couple, peak
    profile: str = "half_sine"  # half_sine | constant


@dataclass(frozen=True)
class PayloadChange:
    """A scenario event: at ``at_s`` (s of simulated time) ``body`` (mass kg, CoM m in ``{T}``, inertia kg·m² about
    its own CoM, ``{T}`` axes) is attached rigidly to the mock-up — a grasped part, a docked module, ballast."""

    at_s: float
    body: InertialParams


ENGINES = ("kinematic", "mujoco")
"""Simulator engines: the kinematic servo model (default) or the dynamic MuJoCo arm (``docs/simulator.md``)."""


@dataclass(frozen=True)
class ArmModel:
    """Per-joint dynamics of the MuJoCo arm (``engine: mujoco``; 6 values, joint 1 = base … 6 = wrist 3).

    Sources of the defaults: stiffness (servo gain 5000 N·m/rad), armature (0.1 kg·m²) and viscous friction
    (MuJoCo joint damping 10/10/5/2/2/2 N·m·s/rad for the size 4/4/3/2/2/2 joints) are MuJoCo Menagerie's UR10e
    (``universal_robots_ur10e/ur10e.xml``). Its servo damping, 500 N·m·s/rad, needs its implicit integrator, which
    would break the sensor's consistency with the motion (``control/robot/sim/mjcf.py``); the default here is about
    critical (``2√(k M)``) for the default 7.2 kg mock-up at the home pose, with ``M`` the joint's inertia (4–9 kg·m² for
    joints 1–3, 0.5–0.8 kg·m² for the wrists). Menagerie has no Coulomb friction: 0 by default.
    """

    stiffness: NDArray[np.float64] = field(default_factory=lambda: np.full(6, 5000.0))  # N·m/rad, servo gain
    damping: NDArray[np.float64] = field(
        default_factory=lambda: np.array([300.0, 400.0, 300.0, 100.0, 100.0, 100.0]))  # N·m·s/rad, servo damping
    friction_coulomb: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))  # N·m
    friction_viscous: NDArray[np.float64] = field(
        default_factory=lambda: np.array([10.0, 10.0, 5.0, 2.0, 2.0, 2.0]))  # N·m·s/rad
    armature: NDArray[np.float64] = field(default_factory=lambda: np.full(6, 0.1))  # kg·m², reflected rotor inertia
    timestep_s: float = 0.001  # s, MuJoCo step (≤ 1 ms), sub-stepped under the control tick


MAX_WRENCH_SKEW_S = 0.1
"""Largest simulated wrench–motion skew (s): beyond the 50 ms servo lookahead, no real sensor path is that late."""
MAX_SERVO_EXTRA_DELAY_S = 0.2
"""Largest simulated extra servo delay (s): ur_rtde's longest lookahead."""


@dataclass(frozen=True)
class ServoTruth:
    """How the simulated servo differs from the controller's model of it (``servo:`` in a scenario; issue 15).

    Between the interpolated joint target and the set-point filter (control/robot/sim/servo.py): a pure delay
    ``extra_delay_s`` and a first-order lag of bandwidth ``bandwidth_hz`` (−3 dB; ``None``: no lag), so the
    command-to-actual response is the modelled servo's times ``e^{−s d} / (1 + s/(2π f_b))``. Both engines.
    """

    extra_delay_s: float = 0.0  # s
    bandwidth_hz: float | None = None  # Hz, first-order lag; None = none

    @property
    def active(self) -> bool:
        """Whether the servo differs from its model (otherwise the run is bit for bit the unmodified servo's)."""
        return self.extra_delay_s > 0.0 or self.bandwidth_hz is not None


FAULT_TYPES = ("nan_wrench", "missing_wrench", "spike_burst", "disconnect", "late_cycles", "protective_stop")


@dataclass(frozen=True)
class Fault:
    """A fault injected by the simulator at ``start_s`` (s of simulated time after the backend starts)."""

    type: str
    start_s: float
    duration_s: float = 0.0
    magnitude: float = 0.0  # spike_burst: N; late_cycles: extra delay per cycle (s)


# ---------------------------------------------------------------------------------------------------- chaser (begin)
# The ``chaser:`` key of a scenario: a probe that strikes the mock-up in the MuJoCo arm's model (MuJoCo's collision,
# a spring-dashpot force: control/robot/sim/chaser.py). One block so the schema can take it over whole.
CHASER_THEN = ("hold", "retreat")


@dataclass(frozen=True)
class ChaserParams:
    """A kinematic chaser probe (infinitely massive, moved on a commanded path) and its contact with the mock-up.

    The probe's sphere moves along the unit world ``direction`` at ``speed``; it reaches the mock-up's contact face
    (which the mock-up at rest at ``initial_q`` carries ``face_distance`` before its CoM, shifted by ``offset``) at
    ``touch_s``, keeps going for ``stroke_s``, then holds or retreats at the same speed.
    """

    touch_s: float  # s: the probe reaches the face of the mock-up (at rest) at this time
    speed: float  # m/s: approach speed along direction
    direction: NDArray[np.float64]  # unit, world: the probe's approach direction (the contact normal on the target)
    offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))  # m, world, ⊥ direction: strike line − CoM
    face_distance: float = 0.1  # m: from the CoM back along the strike line to the contact face
    stroke_s: float = 0.5  # s: the probe moves on after touch_s for this long
    then: str = "hold"  # CHASER_THEN: what it does after the stroke
    stiffness: float = 1.0e4  # N/m: the contact's normal stiffness K
    damping: float = 10.0  # N·s/m: the contact's normal damping D
    friction: float = 0.0  # Coulomb μ of the contact (0: frictionless, normal force only)
    radius: float = 0.02  # m: the probe's sphere


def _chaser(sec: _Section) -> ChaserParams:
    d = ChaserParams(0.0, 0.0, np.array([1.0, 0.0, 0.0]))
    n = sec.number
    direction = sec.array("direction", (3,), unit="world")
    norm = float(np.linalg.norm(direction))
    if norm < 1e-9:
        raise ConfigError(sec.path, sec.key("direction"), "must not be zero", "give the approach direction, e.g. [-1, 0, 0]")
    direction = direction / norm
    offset = sec.array("offset", (3,), [0.0, 0.0, 0.0], unit="m, world")
    if abs(float(offset @ direction)) > 1e-9:
        raise ConfigError(sec.path, sec.key("offset"), f"has {float(offset @ direction):g} m along direction",
                          "give only the offset across the strike line (perpendicular to direction)")
    out = ChaserParams(
        touch_s=n("touch_s", lo=0.0, lo_open=True, unit="s"),
        speed=n("speed", lo=0.0, lo_open=True, hi=0.5, unit="m/s"),
        direction=direction,
        offset=offset,
        face_distance=n("face_distance", d.face_distance, lo=0.0, hi=0.5, unit="m"),
        stroke_s=n("stroke_s", d.stroke_s, lo=0.0, lo_open=True, unit="s"),
        then=sec.string("then", d.then, CHASER_THEN),
        stiffness=n("stiffness", d.stiffness, lo=1.0e2, hi=1.0e6, unit="N/m"),
        damping=n("damping", d.damping, lo=0.0, unit="N·s/m"),
        friction=n("friction", d.friction, lo=0.0, hi=2.0),
        radius=n("radius", d.radius, lo=0.001, hi=0.1, unit="m"),
    )
    if float(np.linalg.norm(offset)) > 0.12:
        raise ConfigError(sec.path, sec.key("offset"), f"is {float(np.linalg.norm(offset)):g} m from the CoM",
                          "the contact face reaches 0.12 m from the strike line through the CoM: give less")
    sec.done()
    return out
# ---------------------------------------------------------------------------------------------------- chaser (end)

@dataclass(frozen=True)
class Scenario:
    """A simulator scenario: the true mock-up, the sensor, the operator's pushes and faults."""

    name: str
    description: str
    seed: int
    initial_q: NDArray[np.float64]
    payload: InertialParams  # the truth
    sensor: SensorModel
    pushes: tuple[Push, ...]
    faults: tuple[Fault, ...]
    path: Path | None = None
    engine: str = "kinematic"  # ENGINES
    arm: ArmModel = field(default_factory=ArmModel)  # used by engine: mujoco
    servo: ServoTruth = field(default_factory=ServoTruth)  # the servo's truth against the controller's model
    payload_changes: tuple[PayloadChange, ...] = ()  # bodies attached during the run, in time order
    chaser: ChaserParams | None = None  # a probe striking the mock-up (engine: mujoco only)

    def payload_at(self, t: float) -> InertialParams:
        """The true mock-up at simulated time ``t`` (s): the payload with every body attached by then."""
        return combined_body(self.payload, *(c.body for c in self.payload_changes if c.at_s <= t))


def load_scenario(path: str | Path = DEFAULT_SCENARIO) -> Scenario:
    """Load and validate a simulator scenario."""
    p, data = _read_yaml(path)
    top = _Section(p, "", data)
    payload = _payload(top.section("payload"))
    s = top.section("sensor")
    d = SensorModel()
    sensor = SensorModel(
        force_noise_std=s.number("force_noise_std", d.force_noise_std, lo=0.0, unit="N"),
        torque_noise_std=s.number("torque_noise_std", d.torque_noise_std, lo=0.0, unit="N·m"),
        bias=s.array("bias", (6,), d.bias.tolist(), unit="N, N·m"),
        drift_std=tuple(float(x) for x in s.array("drift_std", (2,), list(d.drift_std), unit="N/√s, N·m/√s")),  # type: ignore[arg-type]
        spike_rate_hz=s.number("spike_rate_hz", d.spike_rate_hz, lo=0.0, unit="1/s"),
        spike_force=s.number("spike_force", d.spike_force, lo=0.0, unit="N"),
        spike_torque=s.number("spike_torque", d.spike_torque, lo=0.0, unit="N·m"),
        velocity_drag=s.number("velocity_drag", d.velocity_drag, lo=0.0, unit="N·s/m"),
        wrench_skew_s=s.number("wrench_skew_s", d.wrench_skew_s, lo=0.0, hi=MAX_WRENCH_SKEW_S, unit="s"),
        artefacts=_artefacts(s),
    )
    if np.any(np.asarray(sensor.drift_std) < 0):
        raise ConfigError(p, "sensor.drift_std", "must be ≥ 0")
    s.done()
    pushes = []
    raw_pushes = top.raw("pushes", []) or []
    if not isinstance(raw_pushes, list):
        raise ConfigError(p, "pushes", "must be a list of pushes")
    for i, item in enumerate(raw_pushes):
        ps = _Section(p, f"pushes[{i}]", item)
        point = ps.array("point", (3,), unit="m, {T}") if ps.has("point") else None
        pushes.append(Push(
            start_s=ps.number("start_s", lo=0.0, unit="s"),
            duration_s=ps.number("duration_s", lo=0.0, lo_open=True, unit="s"),
            force=ps.array("force", (3,), [0.0, 0.0, 0.0], unit="N, world"),
            point=point,
            torque=ps.array("torque", (3,), [0.0, 0.0, 0.0], unit="N·m, world"),
            profile=ps.string("profile", "half_sine", ("half_sine", "constant")),
        ))
        ps.done()
    faults = []
    raw_faults = top.raw("faults", []) or []
    if not isinstance(raw_faults, list):
        raise ConfigError(p, "faults", "must be a list of faults")
    for i, item in enumerate(raw_faults):
        fs = _Section(p, f"faults[{i}]", item)
        faults.append(Fault(
            type=fs.string("type", None, FAULT_TYPES),
            start_s=fs.number("start_s", lo=0.0, unit="s"),
            duration_s=fs.number("duration_s", 0.0, lo=0.0, unit="s"),
            magnitude=fs.number("magnitude", 0.0, lo=0.0),
        ))
        fs.done()
    changes = _payload_changes(p, top, payload)
    engine = top.string("engine", "kinematic", ENGINES)
    arm = _arm_model(top.section("arm")) if top.has("arm") else ArmModel()
    servo = _servo_truth(top.section("servo")) if top.has("servo") else ServoTruth()
    chaser = _chaser(top.section("chaser")) if top.raw("chaser") is not None else None
    if chaser is not None and engine != "mujoco":
        raise ConfigError(p, "chaser", "needs engine: mujoco (the contact is computed in the MuJoCo arm's model)",
                          "add `engine: mujoco` to the scenario")
    scenario = Scenario(
        name=top.string("name", p.stem),
        description=top.string("description", ""),
        seed=top.integer("seed", 0, lo=0),
        initial_q=top.array("initial_q", (6,), HOME_Q.tolist(), unit="rad"),
        payload=payload,
        sensor=sensor,
        pushes=tuple(pushes),
        faults=tuple(faults),
        path=p,
        engine=engine,
        arm=arm,
        servo=servo,
        payload_changes=changes,
        chaser=chaser,
    )
    top.done()
    if engine == "mujoco":
        for c in (0.0,) + tuple(ch.at_s for ch in changes):
            check_arm_stability(p, arm, scenario.payload_at(c), scenario.initial_q)
    return scenario


def _payload_changes(p: Path, top: "_Section", payload: InertialParams) -> tuple[PayloadChange, ...]:
    """The ``payload_change`` key: one ``{at_s, mass, com, inertia}`` or a list of them; the bodies attached, in
    time order, none making the mock-up heavier than the UR10e's rated 12.5 kg."""
    raw = top.raw("payload_change", []) or []
    items = [raw] if isinstance(raw, dict) else raw
    if not isinstance(items, list):
        raise ConfigError(p, "payload_change", "must be {at_s, mass, com, inertia} or a list of them")
    out = []
    for i, item in enumerate(items):
        where = "payload_change" if isinstance(raw, dict) else f"payload_change[{i}]"
        sec = _Section(p, where, item)
        at_s = sec.number("at_s", lo=0.0, unit="s")
        out.append(PayloadChange(at_s, _payload(sec)))
        sec.done()
    out.sort(key=lambda c: c.at_s)
    total = payload.mass
    for c in out:
        total += c.body.mass
        if total > MAX_PAYLOAD_KG:
            raise ConfigError(p, "payload_change", f"makes the mock-up {total:g} kg at {c.at_s:g} s",
                              f"the UR10e carries at most {MAX_PAYLOAD_KG:g} kg: attach less")
    return tuple(out)


def _servo_truth(sec: "_Section") -> ServoTruth:
    """The ``servo:`` block of a scenario: ``extra_delay_s`` (s) and ``bandwidth_hz`` (Hz), both optional."""
    nyquist = 0.5 / TICK_S
    truth = ServoTruth(
        extra_delay_s=sec.number("extra_delay_s", 0.0, lo=0.0, hi=MAX_SERVO_EXTRA_DELAY_S, unit="s"),
        bandwidth_hz=sec.number("bandwidth_hz", lo=0.0, lo_open=True, hi=nyquist, hi_open=True, unit="Hz")
        if sec.has("bandwidth_hz") and sec.raw("bandwidth_hz") is not None else None,
    )
    sec.done()
    return truth


def _arm_model(a: "_Section") -> ArmModel:
    """The ``arm:`` block of a scenario (per-joint arrays of 6; every key optional, defaults :class:`ArmModel`)."""
    d = ArmModel()
    arm = ArmModel(
        stiffness=a.array("stiffness", (6,), d.stiffness.tolist(), unit="N·m/rad"),
        damping=a.array("damping", (6,), d.damping.tolist(), unit="N·m·s/rad"),
        friction_coulomb=a.array("friction_coulomb", (6,), d.friction_coulomb.tolist(), unit="N·m"),
        friction_viscous=a.array("friction_viscous", (6,), d.friction_viscous.tolist(), unit="N·m·s/rad"),
        armature=a.array("armature", (6,), d.armature.tolist(), unit="kg·m²"),
        timestep_s=a.number("timestep_s", d.timestep_s, lo=0.0, lo_open=True, hi=0.001, unit="s"),
    )
    for key in ("stiffness", "damping"):
        if np.any(getattr(arm, key) <= 0.0):
            raise ConfigError(a.path, a.key(key), f"must be > 0 for every joint, got {getattr(arm, key).tolist()}")
    for key in ("friction_coulomb", "friction_viscous", "armature"):
        if np.any(getattr(arm, key) < 0.0):
            raise ConfigError(a.path, a.key(key), f"must be ≥ 0 for every joint, got {getattr(arm, key).tolist()}")
    a.done()
    return arm


def check_arm_stability(path: Path | None, arm: ArmModel, payload: InertialParams, q: NDArray[np.float64]) -> None:
    """The MuJoCo arm integrates its servo's velocity terms explicitly (``control/robot/sim/mjcf.py``): stable while
    ``(d + b)·h < 2·M_ii``, ``M_ii`` the joint's inertia (armature + arm + payload) at the start pose ``q``."""
    m_diag = arm.armature + joint_inertia_diagonal(q, payload.mass, payload.com, payload.inertia)
    load = (arm.damping + arm.friction_viscous) * arm.timestep_s
    unstable = load >= 2.0 * m_diag
    if np.any(unstable):
        j = int(np.argmax(unstable))
        raise ConfigError(path or "(scenario)", "arm.damping", f"joint {j + 1}: (damping + friction_viscous)·timestep_s"
                          f" = {load[j]:g} kg·m² must be < 2·M = {2 * m_diag[j]:g} kg·m² (M: the joint's inertia at "
                          "initial_q) for a stable step", "lower the damping, raise the armature or shorten timestep_s")
