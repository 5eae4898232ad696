"""Simulator scenarios (``configs/scenarios/*.yaml``): the true mock-up, the sensor, the operator's pushes, faults,
bodies attached during a run, the engine and its arm, and the servo's truth.

Its keys are declared once in :data:`SCENARIO`; :func:`load_scenario` takes a file or a mapping and builds the
:class:`Scenario` the simulator runs. Reads files through :func:`control.config.errors.read_source`; the rest is pure.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from configs import DEFAULT_SCENARIO, ENGINES
from control.config.errors import ConfigError, ConfigSource, read_source
from control.config.mockup import MAX_PAYLOAD_KG, payload_keys, payload_of
from control.config.robot import load_robot_limits
from control.config.schema import FROM_CLASS, Array, Integer, Items, Number, Section, Text, read
from control.payload import InertialParams, combined_body
from trajectories.ur10e import HOME_Q, joint_inertia_diagonal

WRENCH_AXES = ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")
TICK_S = 0.002  # the UR controller's and the simulated sensor's sample period (s)
NYQUIST_HZ = 0.5 / TICK_S
MAX_WRENCH_SKEW_S = 0.1
"""Largest simulated wrench–motion skew (s): beyond the 50 ms servo lookahead, no real sensor path is that late."""
MAX_SERVO_EXTRA_DELAY_S = 0.2
"""Largest simulated extra servo delay (s): ur_rtde's longest lookahead."""
FAULT_TYPES = ("nan_wrench", "missing_wrench", "spike_burst", "disconnect", "late_cycles", "protective_stop")
PUSH_PROFILES = ("half_sine", "raised_cosine", "constant")
"""Force profiles of a scripted push over its duration (control/robot/sim/pushes.py)."""


@dataclass(frozen=True)
class SensorArtefactParams:
    """The sensor's measured artefacts (the model: control/robot/sim/sensor_artefacts.py). Zero / None = off.
    Meanings and units: the ``sensor:`` keys of :data:`SCENARIO` (``resonance_force`` is ``resonance.force``)."""

    noise_cutoff_hz: float | None = None
    noise_ar1: float | None = None
    resonance_force: float = 0.0
    resonance_torque: float = 0.0
    resonance_rate_hz: float = 0.0
    resonance_frequency_hz: float = 200.0
    resonance_decay_s: float = 0.02
    warmup_offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))
    warmup_time_constant_s: float = 150.0
    warmup_elapsed_s: float = 0.0
    step_rate_hz: float = 0.0
    step_force: float = 0.0
    step_torque: float = 0.0
    step_duration_s: float = 0.0
    crosstalk_viscous: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, 6)))
    crosstalk_coulomb: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, 6)))
    crosstalk_velocity_tolerance: float = 0.01
    gravity_offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, 3)))
    resolution: tuple[float, float] = (0.0, 0.0)
    raw_offset: NDArray[np.float64] | None = None
    ripple_terms: tuple[tuple[int, int, float, float], ...] = ()  # (axis 0–5, joint 0–5, amplitude, periods per rad)
    lever_arm: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))  # m, {T}: where joint-borne forces act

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
                    or self.raw_offset is not None or bool(self.ripple_terms))


@dataclass(frozen=True)
class SensorModel:
    """Simulated F/T sensor imperfections. Meanings and units: the ``sensor:`` keys of :data:`SCENARIO`."""

    force_noise_std: float = 0.3
    torque_noise_std: float = 0.02
    bias: NDArray[np.float64] = field(default_factory=lambda: np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03]))
    drift_std: tuple[float, float] = (0.02, 0.002)
    spike_rate_hz: float = 0.02
    spike_force: float = 80.0
    spike_torque: float = 10.0
    velocity_drag: float = 0.0
    wrench_skew_s: float = 0.0
    artefacts: SensorArtefactParams = field(default_factory=SensorArtefactParams)


@dataclass(frozen=True)
class Push:
    """A scripted operator push on the mock-up (``pushes:``)."""

    start_s: float
    duration_s: float
    force: NDArray[np.float64]  # N, world axes, peak
    point: NDArray[np.float64] | None = None  # m, {T}; None = at the CoM
    torque: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))  # N·m, world, pure couple, peak
    profile: str = "half_sine"  # PUSH_PROFILES


@dataclass(frozen=True)
class PayloadChange:
    """A scenario event: at ``at_s`` (s of simulated time) ``body`` (mass kg, CoM m in ``{T}``, inertia kg·m² about
    its own CoM, ``{T}`` axes) is attached rigidly to the mock-up — a grasped part, a docked module, ballast."""

    at_s: float
    body: InertialParams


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

    stiffness: NDArray[np.float64] = field(default_factory=lambda: np.full(6, 5000.0))
    damping: NDArray[np.float64] = field(default_factory=lambda: np.array([300.0, 400.0, 300.0, 100.0, 100.0, 100.0]))
    friction_coulomb: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))
    friction_viscous: NDArray[np.float64] = field(default_factory=lambda: np.array([10.0, 10.0, 5.0, 2.0, 2.0, 2.0]))
    armature: NDArray[np.float64] = field(default_factory=lambda: np.full(6, 0.1))
    timestep_s: float = 0.001
    link_masses: NDArray[np.float64] | None = None  # kg per link, the plant's (None: the servo model's nominal ones)


@dataclass(frozen=True)
class ServoTruth:
    """How the simulated servo differs from the controller's model of it (``servo:`` in a scenario).

    Between the interpolated joint target and the set-point filter (control/robot/sim/servo.py): a pure delay
    ``extra_delay_s`` and a first-order lag of bandwidth ``bandwidth_hz`` (−3 dB; ``None``: no lag), so the
    command-to-actual response is the modelled servo's times ``e^{−s d} / (1 + s/(2π f_b))``. Both engines.
    """

    extra_delay_s: float = 0.0
    bandwidth_hz: float | None = None

    @property
    def active(self) -> bool:
        """Whether the servo differs from its model (otherwise the run is bit for bit the unmodified servo's)."""
        return self.extra_delay_s > 0.0 or self.bandwidth_hz is not None


@dataclass(frozen=True)
class Fault:
    """A fault injected by the simulator at ``start_s`` (s of simulated time after the backend starts)."""

    type: str
    start_s: float
    duration_s: float = 0.0
    magnitude: float = 0.0  # spike_burst: N; late_cycles: extra delay per cycle (s)


def _at_least_0(name: str, meaning: str, unit: str) -> Number:
    return Number(name, meaning, unit, default=FROM_CLASS, lo=0.0)


_ART = SensorArtefactParams()
SENSOR = Section("sensor", "the simulated F/T sensor's imperfections", target=SensorModel, keys=(
    _at_least_0("force_noise_std", "1σ white noise per force axis (paper: 0.9 N at 3σ)", "N"),
    _at_least_0("torque_noise_std", "1σ white noise per torque axis (paper: 0.06 N·m at 3σ)", "N·m"),
    Array("bias", "constant bias", "N, N·m", default=FROM_CLASS, shapes=((6,),)),
    Array("drift_std", "random-walk bias drift, force and torque", "N/√s, N·m/√s", default=FROM_CLASS,
          shapes=((2,),)),
    _at_least_0("spike_rate_hz", "rare electrical spikes per second", "1/s"),
    _at_least_0("spike_force", "magnitude of a force spike", "N"),
    _at_least_0("spike_torque", "magnitude of a torque spike", "N·m"),
    _at_least_0("velocity_drag", "a residual force −k·v in the reading (the paper's friction drag)", "N·s/m"),
    Number("wrench_skew_s", "each wrench sample is this much older than the motion sample read with it", "s",
           default=FROM_CLASS, lo=0.0, hi=MAX_WRENCH_SKEW_S),
    Number("noise_cutoff_hz", "first-order low pass f_c of the white noise (absent: white)", "Hz", default=None,
           lo=0.0, lo_open=True, hi=NYQUIST_HZ, hi_open=True),
    Number("noise_ar1", "AR(1) coefficient a of the noise, instead of a cut-off", "", default=None, lo=0.0, hi=1.0,
           hi_open=True),
    Section("resonance", "bursts of ringing", keys=(
        Number("force", "peak force of a burst (A, force half)", "N", default=_ART.resonance_force, lo=0.0),
        Number("torque", "peak torque of a burst (A, torque half)", "N·m", default=_ART.resonance_torque, lo=0.0),
        Number("rate_hz", "mean rate of bursts λ_r", "1/s", default=_ART.resonance_rate_hz, lo=0.0),
        Number("frequency_hz", "ringing frequency f_r", "Hz", default=_ART.resonance_frequency_hz, lo=0.0,
               lo_open=True, hi=NYQUIST_HZ, hi_open=True),
        Number("decay_s", "envelope decay time τ_b", "s", default=_ART.resonance_decay_s, lo=0.0, lo_open=True),
    )),
    Section("warmup", "the offset that settles after power-on", keys=(
        Array("offset", "Δ, the settled change", "N, N·m in {T}", default=_ART.warmup_offset.tolist(),
              shapes=((6,),)),
        Number("time_constant_s", "τ_w", "s", default=_ART.warmup_time_constant_s, lo=0.0, lo_open=True),
        Number("elapsed_s", "t_e, time since power-on when the engine starts", "s", default=_ART.warmup_elapsed_s,
               lo=0.0),
    )),
    Section("steps", "step jumps of one axis", keys=(
        Number("rate_hz", "mean rate of jumps λ_j", "1/s", default=_ART.step_rate_hz, lo=0.0),
        Number("force", "size J of a jump on one force axis", "N", default=_ART.step_force, lo=0.0),
        Number("torque", "size J of a jump on one torque axis", "N·m", default=_ART.step_torque, lo=0.0),
        Number("duration_s", "how long a jump lasts (0: until the sensor is zeroed)", "s",
               default=_ART.step_duration_s, lo=0.0),
    )),
    Section("crosstalk", "joint-motion crosstalk into the reading", keys=(
        Items("terms", "one wrench axis's crosstalk from one joint's speed", each="{axis, joint, viscous, coulomb}",
              item=Section("term", "a crosstalk term", keys=(
                  Text("axis", "the wrench axis", choices=WRENCH_AXES),
                  Integer("joint", "the joint, 1 (base) to 6 (wrist 3)", lo=1),
                  Number("viscous", "V: per joint speed", "N·s/rad or N·m·s/rad", default=0.0),
                  Number("coulomb", "C: per sign of the joint speed", "N or N·m", default=0.0),
              ))),
        Number("velocity_tolerance", "ε of the smooth sign", "rad/s", default=_ART.crosstalk_velocity_tolerance,
               lo=0.0),
    )),
    Array("gravity_offset", "G: offset per unit gravity direction in {T}", "N, N·m per unit ĝ",
          default=_ART.gravity_offset.tolist(), shapes=((6, 3),)),
    Array("resolution", "quantisation step of the reading, force and torque (0: none)", "N, N·m",
          default=list(_ART.resolution), shapes=((2,),)),
    Array("raw_offset", "ft_raw_wrench's constant offset (absent: off)", "N, N·m in {T}", default=None,
          shapes=((6,),)),
    Section("ripple", "joint torque ripple A·sin(2π·n·q_j) on one reading axis, ringing only while the joint turns",
            keys=(
        Items("terms", "one wrench axis's ripple from one joint's angle", each="{axis, joint, amplitude, periods_per_rad}",
              item=Section("term", "a ripple term", keys=(
                  Text("axis", "the wrench axis", choices=WRENCH_AXES),
                  Integer("joint", "the joint, 1 (base) to 6 (wrist 3)", lo=1),
                  Number("amplitude", "A", "N or N·m", lo=0.0),
                  Number("periods_per_rad", "n, ripple periods per radian of the joint", "1/rad", lo=0.0,
                         lo_open=True),
              ))),
    )),
    Array("lever_arm", "where the joint-borne artefact forces (crosstalk, gravity offset, ripple) act, so they "
          "carry torque r × f", "m, {T}", default=[0.0, 0.0, 0.0], shapes=((3,),)),
))

ARM = Section("arm", "the MuJoCo arm's per-joint dynamics (engine: mujoco; joint 1 = base … 6 = wrist 3)",
              target=ArmModel, keys=(
    Array("stiffness", "servo gain", "N·m/rad", default=FROM_CLASS, shapes=((6,),)),
    Array("damping", "servo damping", "N·m·s/rad", default=FROM_CLASS, shapes=((6,),)),
    Array("friction_coulomb", "Coulomb friction", "N·m", default=FROM_CLASS, shapes=((6,),)),
    Array("friction_viscous", "viscous friction", "N·m·s/rad", default=FROM_CLASS, shapes=((6,),)),
    Array("armature", "reflected rotor inertia", "kg·m²", default=FROM_CLASS, shapes=((6,),)),
    Number("timestep_s", "MuJoCo step, sub-stepped under the control tick", "s", default=FROM_CLASS, lo=0.0,
           lo_open=True, hi=0.001),
    Array("link_masses", "the plant's true link masses, inertias scaled with them (absent: the nominal ones the "
          "servo's feed-forward assumes)", "kg", default=None, shapes=((6,),)),
))

CHASER_THEN = ("hold", "retreat")
"""What the chaser's probe does after its stroke."""


@dataclass(frozen=True)
class ChaserParams:
    """A kinematic chaser probe (infinitely massive, moved on a commanded path) and its contact with the mock-up
    (``chaser:``; MuJoCo's collision and a spring-dashpot force: control/robot/sim/chaser.py).

    The probe's sphere moves along the unit world ``direction`` at ``speed``; it reaches the mock-up's contact face
    (which the mock-up at rest at ``initial_q`` carries ``face_distance`` before its CoM, shifted by ``offset``) at
    ``touch_s``, keeps going for ``stroke_s``, then holds or retreats at the same speed.
    """

    touch_s: float  # s
    speed: float  # m/s along direction
    direction: NDArray[np.float64]  # unit, world: the approach direction (the contact normal on the target)
    offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))  # m, world, ⊥ direction
    face_distance: float = 0.1  # m: from the CoM back along the strike line to the contact face
    stroke_s: float = 0.5  # s
    then: str = "hold"  # CHASER_THEN
    stiffness: float = 1.0e4  # N/m
    damping: float = 10.0  # N·s/m
    friction: float = 0.0  # Coulomb μ
    radius: float = 0.02  # m


MAX_CHASER_OFFSET_M = 0.12
"""The contact face reaches this far from the strike line through the CoM (m)."""

CHASER = Section("chaser", "a probe that strikes the mock-up (engine: mujoco; absent: none)", target=ChaserParams,
                 nullable=True, keys=(
    Number("touch_s", "time the probe reaches the face of the mock-up held at initial_q", "s", lo=0.0, lo_open=True),
    Number("speed", "approach speed", "m/s", lo=0.0, lo_open=True, hi=0.5),
    Array("direction", "approach direction, the push on the target (normalised)", "world"),
    Array("offset", "the strike line's offset from the CoM, across the direction", "m, world",
          default=[0.0, 0.0, 0.0]),
    Number("face_distance", "from the CoM back along the strike line to the contact face", "m", default=FROM_CLASS,
           lo=0.0, hi=0.5),
    Number("stroke_s", "the probe moves on after touch_s for this long", "s", default=FROM_CLASS, lo=0.0,
           lo_open=True),
    Text("then", "what the probe does after the stroke", default=FROM_CLASS, choices=CHASER_THEN),
    Number("stiffness", "the contact's normal stiffness K", "N/m", default=FROM_CLASS, lo=1.0e2, hi=1.0e6),
    Number("damping", "the contact's normal damping D", "N·s/m", default=FROM_CLASS, lo=0.0),
    Number("friction", "Coulomb μ of the contact (0: normal force only)", "", default=FROM_CLASS, lo=0.0, hi=2.0),
    Number("radius", "the probe's sphere", "m", default=FROM_CLASS, lo=0.001, hi=0.1),
))


SCENARIO = Section("scenario", "a simulator scenario: the truth the simulated robot and sensor follow", keys=(
    Text("name", "the scenario's name (default: the file's stem)", default=""),
    Text("description", "what the scenario is for", default=""),
    Integer("seed", "seed of every random draw", default=0, lo=0),
    Array("initial_q", "the arm's start pose", "rad", default=HOME_Q.tolist(), shapes=((6,),)),
    Section("payload", "the true mock-up", keys=payload_keys(fit=False)),
    SENSOR,
    Items("pushes", "scripted operator pushes", each="pushes", item=Section("push", "a push", keys=(
        Number("start_s", "start, in simulated time since the backend started", "s", lo=0.0),
        Number("duration_s", "duration", "s", lo=0.0, lo_open=True),
        Array("force", "peak force, world axes", "N, world", default=[0.0, 0.0, 0.0]),
        Array("point", "application point (absent: the CoM)", "m, {T}", default=None),
        Array("torque", "peak pure couple, world axes", "N·m, world", default=[0.0, 0.0, 0.0]),
        Text("profile", "the force's time profile", default="half_sine", choices=PUSH_PROFILES),
    ))),
    Items("faults", "faults the simulator injects", each="faults", item=Section("fault", "a fault", keys=(
        Text("type", "the fault", choices=FAULT_TYPES),
        Number("start_s", "start, in simulated time since the backend started", "s", lo=0.0),
        Number("duration_s", "duration", "s", default=0.0, lo=0.0),
        Number("magnitude", "spike_burst: N; late_cycles: extra delay per cycle (s)", "", default=0.0, lo=0.0),
    ))),
    Items("payload_change", "bodies attached rigidly to the mock-up during the run", single=True,
          each="{at_s, mass, com, inertia}", item=Section("body", "an attached body", keys=(
              Number("at_s", "when it is attached, in simulated time", "s", lo=0.0),
              *payload_keys(fit=False),
          ))),
    Text("engine", "the simulator engine (docs/how-it-works/simulator.md)", default="kinematic", choices=ENGINES),
    Text("robot_limits", "the robot config the scenario runs with, relative to the scenario's folder: the arm starts "
         "at its home_q unless initial_q is given, and control run takes its limits when --limits is not given",
         default=None, nullable=True),
    ARM,
    Section("servo", "how the simulated servo differs from the controller's model of it", target=ServoTruth, keys=(
        Number("extra_delay_s", "a pure delay", "s", default=FROM_CLASS, lo=0.0, hi=MAX_SERVO_EXTRA_DELAY_S),
        Number("bandwidth_hz", "−3 dB bandwidth of a first-order lag (null: none)", "Hz", default=FROM_CLASS,
               lo=0.0, lo_open=True, hi=NYQUIST_HZ, hi_open=True, nullable=True),
    )),
    CHASER,
))


def _chaser(c: dict[str, Any] | None, engine: str, name: str) -> ChaserParams | None:
    if c is None:
        return None
    if engine != "mujoco":
        raise ConfigError(name, "chaser", "needs engine: mujoco (the contact is computed in the MuJoCo arm's model)",
                          "add `engine: mujoco` to the scenario")
    norm = float(np.linalg.norm(c["direction"]))
    if norm < 1e-9:
        raise ConfigError(name, "chaser.direction", "must not be zero", "give the approach direction, e.g. [-1, 0, 0]")
    direction, offset = c["direction"] / norm, c["offset"]
    if abs(float(offset @ direction)) > 1e-9:
        raise ConfigError(name, "chaser.offset", f"has {float(offset @ direction):g} m along direction",
                          "give only the offset across the strike line (perpendicular to direction)")
    if float(np.linalg.norm(offset)) > MAX_CHASER_OFFSET_M:
        raise ConfigError(name, "chaser.offset", f"is {float(np.linalg.norm(offset)):g} m from the CoM",
                          f"the contact face reaches {MAX_CHASER_OFFSET_M:g} m from the strike line through the CoM: "
                          "give less")
    return ChaserParams(**{**c, "direction": direction})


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
    robot_limits: Path | None = None  # the robot config a simulated run starts from (its home_q), when named
    chaser: ChaserParams | None = None  # a probe striking the mock-up (engine: mujoco only)

    def payload_at(self, t: float) -> InertialParams:
        """The true mock-up at simulated time ``t`` (s): the payload with every body attached by then."""
        return combined_body(self.payload, *(c.body for c in self.payload_changes if c.at_s <= t))


def _artefacts(s: dict[str, Any], name: str) -> SensorArtefactParams:
    """The artefact keys of ``sensor:`` (control/robot/sim/sensor_artefacts.py); absent keys leave a term off."""
    if s["noise_cutoff_hz"] is not None and s["noise_ar1"] is not None:
        raise ConfigError(name, "sensor.noise_ar1", "cannot be given with noise_cutoff_hz",
                          "give the low pass's cut-off or the AR(1) coefficient, not both")
    viscous, coulomb = np.zeros((6, 6)), np.zeros((6, 6))
    for i, term in enumerate(s["crosstalk"]["terms"]):
        axis, joint = _axis_and_joint(term, name, f"sensor.crosstalk.terms[{i}]")
        viscous[axis, joint] += term["viscous"]
        coulomb[axis, joint] += term["coulomb"]
    ripple = tuple((*_axis_and_joint(term, name, f"sensor.ripple.terms[{i}]"), term["amplitude"],
                    term["periods_per_rad"]) for i, term in enumerate(s["ripple"]["terms"]))
    if np.min(s["resolution"]) < 0.0:
        raise ConfigError(name, "sensor.resolution", f"must be ≥ 0 N, N·m, got {s['resolution'].tolist()}",
                          "0 leaves the reading unquantised")
    r, w, j = s["resonance"], s["warmup"], s["steps"]
    return SensorArtefactParams(
        noise_cutoff_hz=s["noise_cutoff_hz"], noise_ar1=s["noise_ar1"],
        resonance_force=r["force"], resonance_torque=r["torque"], resonance_rate_hz=r["rate_hz"],
        resonance_frequency_hz=r["frequency_hz"], resonance_decay_s=r["decay_s"],
        warmup_offset=w["offset"], warmup_time_constant_s=w["time_constant_s"], warmup_elapsed_s=w["elapsed_s"],
        step_rate_hz=j["rate_hz"], step_force=j["force"], step_torque=j["torque"], step_duration_s=j["duration_s"],
        crosstalk_viscous=viscous, crosstalk_coulomb=coulomb,
        crosstalk_velocity_tolerance=s["crosstalk"]["velocity_tolerance"],
        gravity_offset=s["gravity_offset"], resolution=(float(s["resolution"][0]), float(s["resolution"][1])),
        raw_offset=s["raw_offset"], ripple_terms=ripple, lever_arm=s["lever_arm"],
    )


def _axis_and_joint(term: dict[str, Any], name: str, where: str) -> tuple[int, int]:
    """A joint-borne artefact term's wrench axis and joint, both as indices 0–5."""
    if term["joint"] > 6:
        raise ConfigError(name, f"{where}.joint", f"must be 1–6 (base to wrist 3), got {term['joint']}")
    return WRENCH_AXES.index(term["axis"]), term["joint"] - 1


def _sensor(s: dict[str, Any], name: str) -> SensorModel:
    if np.any(s["drift_std"] < 0):
        raise ConfigError(name, "sensor.drift_std", "must be ≥ 0")
    return SensorModel(
        force_noise_std=s["force_noise_std"], torque_noise_std=s["torque_noise_std"], bias=s["bias"],
        drift_std=(float(s["drift_std"][0]), float(s["drift_std"][1])), spike_rate_hz=s["spike_rate_hz"],
        spike_force=s["spike_force"], spike_torque=s["spike_torque"], velocity_drag=s["velocity_drag"],
        wrench_skew_s=s["wrench_skew_s"], artefacts=_artefacts(s, name),
    )


def _payload_changes(items: list[dict[str, Any]], single: bool, payload: InertialParams,
                     name: str) -> tuple[PayloadChange, ...]:
    """The attached bodies in time order, none making the mock-up heavier than the UR10e's rated 12.5 kg."""
    out = [PayloadChange(v["at_s"], payload_of(v, name, "payload_change" if single else f"payload_change[{i}]"))
           for i, v in enumerate(items)]
    out.sort(key=lambda c: c.at_s)
    total = payload.mass
    for c in out:
        total += c.body.mass
        if total > MAX_PAYLOAD_KG:
            raise ConfigError(name, "payload_change", f"makes the mock-up {total:g} kg at {c.at_s:g} s",
                              f"the UR10e carries at most {MAX_PAYLOAD_KG:g} kg: attach less")
    return tuple(out)


def _arm_model(a: dict[str, Any], name: str) -> ArmModel:
    for key in ("stiffness", "damping"):
        if np.any(a[key] <= 0.0):
            raise ConfigError(name, f"arm.{key}", f"must be > 0 for every joint, got {a[key].tolist()}")
    for key in ("friction_coulomb", "friction_viscous", "armature"):
        if np.any(a[key] < 0.0):
            raise ConfigError(name, f"arm.{key}", f"must be ≥ 0 for every joint, got {a[key].tolist()}")
    if a["link_masses"] is not None and np.any(a["link_masses"] <= 0.0):
        raise ConfigError(name, "arm.link_masses", f"must be > 0 kg for every link, got {a['link_masses'].tolist()}")
    return ArmModel(**a)


def _robot_limits(value: str | None, p: Path | None, name: str) -> Path | None:
    """The scenario's ``robot_limits``, resolved against the scenario's folder (the working folder for a mapping)."""
    if value is None:
        return None
    path = ((p.parent if p is not None else Path.cwd()) / value).resolve()
    if not path.is_file():
        raise ConfigError(name, "robot_limits", f"names {path}, which does not exist",
                          "give a robot config's path relative to the scenario's folder")
    return path


def load_scenario(source: ConfigSource = DEFAULT_SCENARIO, where: str = "(mapping)") -> Scenario:
    """Load and validate a simulator scenario from a file or a mapping (``where`` names the mapping in errors)."""
    p, name, data = read_source(source, where)
    v = read(SCENARIO, data, name)
    payload = payload_of(v["payload"], name, "payload")
    sensor = _sensor(v["sensor"], name)
    pushes = tuple(Push(start_s=ps["start_s"], duration_s=ps["duration_s"], force=ps["force"], point=ps["point"],
                        torque=ps["torque"], profile=ps["profile"]) for ps in v["pushes"])
    faults = tuple(Fault(**fs) for fs in v["faults"])
    changes = _payload_changes(v["payload_change"], isinstance(data.get("payload_change"), dict), payload, name)
    arm = _arm_model(v["arm"], name)
    robot_limits = _robot_limits(v["robot_limits"], p, name)
    initial_q = v["initial_q"]
    if robot_limits is not None and "initial_q" not in data:
        initial_q = load_robot_limits(robot_limits).home_q
    scenario = Scenario(
        name=v["name"] or (p.stem if p is not None else ""), description=v["description"], seed=v["seed"],
        initial_q=initial_q, payload=payload, sensor=sensor, pushes=pushes, faults=faults, path=p,
        engine=v["engine"], arm=arm, servo=ServoTruth(**v["servo"]), payload_changes=changes,
        robot_limits=robot_limits, chaser=_chaser(v["chaser"], v["engine"], name),
    )
    if scenario.engine == "mujoco":
        for c in (0.0,) + tuple(ch.at_s for ch in changes):
            check_arm_stability(p or name, arm, scenario.payload_at(c), scenario.initial_q)
    return scenario


def check_arm_stability(path: str | Path | None, arm: ArmModel, payload: InertialParams, q: NDArray[np.float64]) -> None:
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
