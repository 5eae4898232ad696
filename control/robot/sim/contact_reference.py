"""The reference outcome of a chaser's contact: the same contact on the mock-up as a free body in zero gravity, no
arm (MuJoCo, the same contact model as the emulated run). No I/O.

The model: the true mock-up (mass ``m``, CoM, inertia) on a free joint at the flange's start pose, the contact face
and the kinematic probe of :mod:`control.robot.sim.chaser`, no gravity, a 0.1 ms step. The run goes from rest through
the probe's whole path plus :data:`SETTLE_S`; every contact event (a span of steps with a non-zero contact force)
gives

* the impulse ``J = ∫F dt`` (N·s, world; the probe's force on the target), the peak ``|F|`` and the duration;
* the target's momenta after it, ``p = m v_c`` (linear, world) and ``L = R I Rᵀ ω`` (about its CoM, world);
* the restitution along the normal ``d`` at the contact point, ``e = −u⁺/u⁻`` with ``u = (v_probe − v_point)·d``
  the closing speed just before (``u⁻``) and after (``u⁺``) the event;
* the energy the target took, ``ΔE`` of ``½ m |v_c|² + ½ ωᵀ I_w ω`` (after minus before).

Closed form (the test's): a kinematic probe at fixed speed ``v`` hits the free mass through its CoM with
``F = K δ + D δ̇``. The probe does not accelerate, so the penetration ``δ = s_probe − s_target`` obeys
``m δ̈ = −(K δ + D δ̇)``, ``δ(0) = 0``, ``δ̇(0) = v``: a damped oscillator in the *relative* coordinate with the target's
mass, ``ω = √(K/m)``, ``ζ = D / (2√(K m))``, ``ω_d = ω√(1 − ζ²)``. A contact that may pull (the textbook Kelvin–Voigt
contact, ending at ``δ = 0``) lasts ``π/ω_d`` and ends with ``δ̇ = −v e^{−ζπ/√(1−ζ²)}``, so ``e = e^{−ζπ/√(1−ζ²)}``.
A contact that only pushes ends earlier, where ``K δ + D δ̇ = 0``: ``tan(ω_d t) = −2ζ√(1−ζ²)/(1 − 2ζ²)``, i.e.
``ω_d t₁ = π − 2 asin ζ``, and there ``δ̇ = −v e^{−ζ ω t₁}``: ``e = exp(−ζ(π − 2 asin ζ)/√(1 − ζ²))``. The two meet
as ``ζ → 0``. The target leaves at ``v(1 + e)``, the impulse is ``m v (1 + e)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from control.config import ChaserParams
from control.payload import InertialParams
from control.robot.sim.chaser import ChaserGeometry, ProbeDriver, probe_travel
from control.robot.sim.mjcf import mujoco_quat

REFERENCE_STEP_S = 1.0e-4  # s: ten times finer than the arm's step (the contact's ω h ≤ 0.01 over the grid)
SETTLE_S = 0.3  # s run after the probe's path ends (or after its stroke, when it holds)
TARGET_BODY = "target"


@dataclass(frozen=True)
class ContactEvent:
    """One contact of the probe with the free target (SI, world axes)."""

    start_s: float
    duration_s: float
    impulse: NDArray[np.float64]  # N·s, on the target
    peak_force: float  # N
    momentum: NDArray[np.float64]  # kg·m/s after the event
    angular_momentum: NDArray[np.float64]  # kg·m²/s about the CoM, after
    restitution: float  # along the approach direction, at the contact point
    energy: float  # J the target gained over the event

    def as_dict(self) -> dict[str, Any]:
        return {"start_s": self.start_s, "duration_s": self.duration_s, "impulse": self.impulse.tolist(),
                "peak_force": self.peak_force, "momentum": self.momentum.tolist(),
                "angular_momentum": self.angular_momentum.tolist(), "restitution": self.restitution,
                "energy": self.energy}


def _model(payload: InertialParams, geometry: ChaserGeometry) -> mujoco.MjModel:
    i = payload.inertia
    full = " ".join(f"{v:.17g}" for v in (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]))
    pos = " ".join(f"{v:.17g}" for v in geometry.origin)
    quat = " ".join(f"{v:.17g}" for v in mujoco_quat(geometry.rotation))
    com = " ".join(f"{v:.17g}" for v in payload.com)
    xml = (f'<mujoco model="contact_reference"><option timestep="{REFERENCE_STEP_S}" gravity="0 0 0" '
           'integrator="Euler"/><worldbody>'
           f'<body name="{TARGET_BODY}" pos="{pos}" quat="{quat}"><freejoint/>'
           f'<inertial pos="{com}" mass="{payload.mass:.17g}" fullinertia="{full}"/>{geometry.plate_geom()}</body>'
           f'{geometry.probe_body()}</worldbody></mujoco>')
    return mujoco.MjModel.from_xml_string(xml)


def _target_state(model: mujoco.MjModel, data: mujoco.MjData, body: int, payload: InertialParams
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """CoM position, CoM velocity, angular velocity (world) and the world inertia about the CoM."""
    rot = data.xmat[body].reshape(3, 3)
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body, vel, 0)  # [ω, v] at the CoM, world
    com = data.xipos[body].copy()
    return com, vel[3:].copy(), vel[:3].copy(), rot @ payload.inertia @ rot.T


def reference_contacts(chaser: ChaserParams, payload: InertialParams, rotation: NDArray[np.float64],
                       origin: NDArray[np.float64]) -> list[ContactEvent]:
    """Every contact event of the chaser with the free mock-up that starts at rest at flange pose ``(R₀, o₀)``."""
    geometry = ChaserGeometry(chaser, np.asarray(rotation, float), np.asarray(origin, float), payload.com)
    model = _model(payload, geometry)
    data = mujoco.MjData(model)
    body = model.body(TARGET_BODY).id
    driver = ProbeDriver(model, data, chaser, body)
    t_end = chaser.touch_s + chaser.stroke_s + (chaser.stroke_s if chaser.then == "retreat" else 0.0) + SETTLE_S
    t0 = max(0.0, chaser.touch_s - 0.02)  # the target is at rest until the touch: start just before it
    data.time = t0
    driver.set_probe(t0)
    mujoco.mj_forward(model, data)
    h = model.opt.timestep
    events: list[ContactEvent] = []
    current: dict[str, Any] | None = None
    n = int(np.ceil((t_end - t0) / h))
    for _ in range(n):
        t = data.time
        driver.before_step(t)  # the force of the state at t, which the step integrates
        force, point = driver.force.copy(), driver.point.copy()
        if np.any(force):
            if current is None:
                mujoco.mj_forward(model, data)  # the velocities of the instant before the first contact step
                com, v, w, _ = _target_state(model, data, body, payload)
                current = {"start": t, "impulse": np.zeros(3), "peak": 0.0, "steps": 0,
                           "energy_before": _kinetic_energy(model, data, body, payload),
                           "u_before": _closing_speed(chaser, t, point, com, v, w), "point": point}
            current["impulse"] += force * h
            current["peak"] = max(current["peak"], float(np.linalg.norm(force)))
            current["steps"] += 1
            current["point"] = point
        elif current is not None:
            mujoco.mj_forward(model, data)
            events.append(_close(chaser, model, data, body, payload, current, h))
            current = None
        mujoco.mj_step(model, data)
    if current is not None:
        mujoco.mj_forward(model, data)
        events.append(_close(chaser, model, data, body, payload, current, h))
    return events


def _kinetic_energy(model: mujoco.MjModel, data: mujoco.MjData, body: int, payload: InertialParams) -> float:
    """``½ m |v_c|² + ½ ωᵀ I_w ω`` (J) of the target."""
    _, v, w, inertia_w = _target_state(model, data, body, payload)
    return float(0.5 * payload.mass * v @ v + 0.5 * w @ inertia_w @ w)


def _closing_speed(chaser: ChaserParams, t: float, point: NDArray[np.float64], com: NDArray[np.float64],
                   v: NDArray[np.float64], w: NDArray[np.float64]) -> float:
    """``u = (v_probe − v_point)·d`` (m/s): positive while the probe closes on the target's contact point."""
    _, speed = probe_travel(chaser, t)
    v_point = v + np.cross(w, point - com)
    return float(speed - v_point @ chaser.direction)


def _close(chaser: ChaserParams, model: mujoco.MjModel, data: mujoco.MjData, body: int, payload: InertialParams,
           current: dict[str, Any], h: float) -> ContactEvent:
    com, v, w, inertia_w = _target_state(model, data, body, payload)
    u_after = _closing_speed(chaser, data.time, current["point"], com, v, w)
    u_before = current["u_before"]
    return ContactEvent(
        start_s=float(current["start"]), duration_s=current["steps"] * h, impulse=current["impulse"].copy(),
        peak_force=float(current["peak"]), momentum=payload.mass * v, angular_momentum=inertia_w @ w,
        restitution=float(-u_after / u_before) if u_before > 0.0 else float("nan"),
        energy=_kinetic_energy(model, data, body, payload) - current["energy_before"])
