"""The robot config (``configs/robot.yaml``): the UR10e's limits and its measured servo response.

Its keys are declared once in :data:`ROBOT`. :func:`load_robot_limits` gives the limits every trajectory and
commanded pose is checked against; :func:`load_servo_response` the ``servo_response:`` section that
``control characterize`` writes (:func:`with_servo_response` puts it into the file's text, every other line kept).
Reads files through :func:`control.config.errors.read_source`; the rest is pure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from configs import DEFAULT_ROBOT, SERVO_AXES
from control.config.errors import ConfigError, ConfigSource, read_source
from control.config.schema import Array, Number, Record, Section, read
from trajectories.limits import RobotLimits
from trajectories.ur10e import HOME_Q, JOINT_SPEED_LIMIT

SERVO_RESPONSE_KEY = "servo_response"
"""The robot config's section written by ``control characterize``."""


def _joints(name: str, meaning: str, unit: str, default: list[float]) -> Array:
    return Array(name, meaning, unit, default=default, shapes=((6,),))


def _positive(name: str, meaning: str, unit: str, default: float) -> Number:
    return Number(name, meaning, unit, default=default, lo=0.0, lo_open=True)


SERVO_RESPONSE = Section(SERVO_RESPONSE_KEY, "the measured servo response (control characterize writes it)",
                         nullable=True, keys=(
    Number("extra_delay_s", "extra delay d of the worst axis beyond the servo model", "s", lo=-0.05, hi=0.5),
    Number("extra_delay_std_s", "1σ of d", "s", lo=0.0),
    Number("lag_time_constant_s", "first-order lag τ of the worst axis", "s", lo=0.0, hi=1.0),
    Number("lag_time_constant_std_s", "1σ of τ", "s", lo=0.0),
    Number("wrench_skew_s", "how much older the wrench sample is than its motion sample (null: not measured)", "s",
           lo=-0.05, hi=0.1, nullable=True),
    Number("wrench_skew_std_s", "1σ of the skew", "s", lo=0.0, nullable=True),
    Number("lookahead_s", "the servoL lookahead it was measured with", "s", lo=0.03, hi=0.2),
    Number("gain", "the servoL gain it was measured with", "", lo=100.0, hi=2000.0),
    Number("rate_hz", "the loop rate it was measured at", "Hz", lo=1.0, hi=1000.0),
    Record("axes", f"per axis ({', '.join(SERVO_AXES)}): d, τ and their 1σ"),
    Record("provenance", "where and when it was measured (date, robot)"),
    Record("model", "the response model the figures belong to"),
    Record("worst_axis", "the axis of the summary figures"),
))

ROBOT = Section("robot.yaml", "the UR10e's limits, checked before anything moves and on every commanded pose",
                keys=(
    _joints("home_q", "start pose of sweeps and runs", "rad", HOME_Q.tolist()),
    Section("workspace", "the free space the mock-up may use (world frame {W})", keys=(
        Array("min", "lower corner of the box", "m"),
        Array("max", "upper corner of the box", "m"),
        Number("payload_radius", "the mock-up's extent about the flange origin: the flange stays this far inside "
               "the box (0: the box is for the flange origin itself)", "m", default=0.0, lo=0.0, hi=1.0),
    )),
    _positive("max_tcp_speed", "TCP speed limit", "m/s", 0.5),
    _positive("max_tcp_acceleration", "TCP acceleration limit", "m/s²", 3.0),
    _positive("max_tcp_angular_speed", "TCP angular speed limit", "rad/s", 1.0),
    _positive("max_tcp_angular_acceleration", "TCP angular acceleration limit", "rad/s²", 6.0),
    _joints("joint_speed_max", "joint speed limits", "rad/s", list(JOINT_SPEED_LIMIT)),
    _joints("joint_position_min", "lower joint position limits", "rad", [-2 * math.pi] * 6),
    _joints("joint_position_max", "upper joint position limits", "rad", [2 * math.pi] * 6),
    Number("singularity_margin", "q3 and q5 kept this far from 0/±π (the paper's brake zone edge)", "rad",
           default=0.12, lo=0.0, hi=1.0),
    _joints("joint_acceleration_max", "what the servo can deliver (the simulator's servoj clamp)", "rad/s²",
            [20.0] * 6),
    SERVO_RESPONSE,
))


def load_robot_limits(source: ConfigSource = DEFAULT_ROBOT, where: str = "(mapping)") -> RobotLimits:
    """Load and validate the robot limits (a file or a mapping; its servo response is checked too)."""
    _, name, data = read_source(source, where)
    v = read(ROBOT, data, name)
    ws = v["workspace"]
    lo, hi, radius = ws["min"], ws["max"], ws["payload_radius"]
    if np.any(lo >= hi):
        raise ConfigError(name, "workspace", f"min {lo.tolist()} must be below max {hi.tolist()} on every axis")
    if np.any(hi - lo <= 2.0 * radius):
        axis = "xyz"[int(np.argmin(hi - lo))]
        raise ConfigError(name, "workspace.payload_radius",
                          f"{radius:g} m leaves no room: the box is {float(np.min(hi - lo)):.3f} m wide along {axis}",
                          "give the mock-up's radius about the flange origin (m), smaller than half the box")
    if np.any(v["joint_acceleration_max"] <= 0.0):
        raise ConfigError(name, "joint_acceleration_max", f"must be > 0 rad/s² for every joint, got "
                          f"{v['joint_acceleration_max'].tolist()}")
    if v[SERVO_RESPONSE_KEY] is not None:
        _servo_response(v[SERVO_RESPONSE_KEY], name)  # checked here too, so a bad one never goes unnoticed
    # Every check is on the flange origin: keeping a sphere of the mock-up's radius inside the box is keeping the
    # flange inside the box shrunk by that radius.
    return RobotLimits(
        home_q=v["home_q"], workspace_min=lo + radius, workspace_max=hi - radius,
        max_tcp_speed=v["max_tcp_speed"], max_tcp_acceleration=v["max_tcp_acceleration"],
        max_tcp_angular_speed=v["max_tcp_angular_speed"],
        max_tcp_angular_acceleration=v["max_tcp_angular_acceleration"],
        joint_speed_max=v["joint_speed_max"], joint_position_min=v["joint_position_min"],
        joint_position_max=v["joint_position_max"], singularity_margin=v["singularity_margin"],
        payload_radius=radius, joint_acceleration_max=v["joint_acceleration_max"],
    )


@dataclass(frozen=True)
class ServoResponse:
    """A measured servo response (``servo_response:`` of a robot config; ``control characterize``).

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


def _servo_response(v: dict[str, Any], name: str) -> ServoResponse:
    axes = v["axes"] or {}
    where = SERVO_RESPONSE_KEY
    if not isinstance(axes, dict) or not set(axes) <= set(SERVO_AXES):
        raise ConfigError(name, f"{where}.axes", f"must map axis names ({', '.join(SERVO_AXES)}) to figures",
                          "re-run control characterize")
    provenance = v["provenance"] or {}
    if not isinstance(provenance, dict) or "date" not in provenance:
        raise ConfigError(name, f"{where}.provenance", "must say where the response was measured (date, robot)",
                          "re-run control characterize; a response without provenance is not trusted")
    skew = v["wrench_skew_s"]
    return ServoResponse(
        extra_delay_s=v["extra_delay_s"], extra_delay_std_s=v["extra_delay_std_s"],
        lag_time_constant_s=v["lag_time_constant_s"], lag_time_constant_std_s=v["lag_time_constant_std_s"],
        wrench_skew_s=skew, wrench_skew_std_s=None if skew is None else v["wrench_skew_std_s"],
        lookahead_s=v["lookahead_s"], gain=v["gain"], rate_hz=v["rate_hz"],
        axes=dict(axes), provenance=dict(provenance),
    )


def load_servo_response(source: ConfigSource = DEFAULT_ROBOT, where: str = "(mapping)") -> ServoResponse | None:
    """The measured servo response of a robot config, or None when it has none (checked as every config)."""
    _, name, data = read_source(source, where)
    if not isinstance(data, dict) or data.get(SERVO_RESPONSE_KEY) is None:
        return None
    return _servo_response(read(SERVO_RESPONSE, data[SERVO_RESPONSE_KEY], name, SERVO_RESPONSE_KEY), name)


def servo_response_of_text(text: str, path: str | Path) -> ServoResponse:
    """Check a robot config's text before it is written: the ``servo_response:`` it carries, parsed as on load."""
    data = yaml.safe_load(text)
    if not isinstance(data, dict):
        raise ConfigError(path, "(top level)", f"must be a mapping, got {type(data).__name__}")
    return _servo_response(read(SERVO_RESPONSE, data.get(SERVO_RESPONSE_KEY), str(path), SERVO_RESPONSE_KEY),
                           str(path))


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
