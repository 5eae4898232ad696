"""The ``contacts`` section of ``control validate``: one entry per contact event of a chaser on the emulated target.
Pure (arrays and the sidecar's mapping in, a plain mapping out); no I/O.

From the target's own log (world axes, SI; ``m``, ``I`` the configured mock-up, ``c_w = R c`` its CoM):

* the contact force estimated from the reading: ``F̂ = F_s + m a_c`` (the sensor reads the contact minus the
  mock-up's inertial reaction; ``a_c`` the actual CoM's acceleration from the logged TCP twist, ``v_c = v + ω × c_w``);
* an event: samples with ``|F̂| > threshold`` (gaps under :data:`MERGE_GAP_S` joined), its window padded by
  :data:`PAD_S` either side;
* the impulse ``J = Σ F_s Δt + m (v_c(t₁) − v_c(t₀))`` over the window (exact for any window holding the event: the
  inertial part of the reading integrates to ``−m Δv_c``); the peak ``|F̂|`` and the duration above the threshold;
* the peak force the emulated body felt, ``max m |Δv_model|/Δt`` (``emulated_peak_force``);
* the emulated body's momentum change ``Δp = m Δv_model`` and ``ΔL = I_w Δω_model`` (about its CoM);
* the line of action from the emulated momenta, ``r⊥ = (Δp × ΔL)/|Δp|²``, and the normal ``n = Δp/|Δp|``; the
  normal speed of the body on that line is ``u_b = (v + ω × r⊥)·n`` (the same at every point of the line);
* the apparent restitution, given the chaser's approach speed ``v_ch`` along ``n``:
  ``e = −(v_ch − u_b⁺)/(v_ch − u_b⁻)``;
* the emulated energy change ``ΔE = ΔE(½ m |v|² + ½ ωᵀ I_w ω)``.

With the simulator's reference in the sidecar (``ground_truth.contact_reference``: the same contact on the free
mock-up), each event also gives ``reference_restitution``, ``momentum_error_pct = 100 |p_e − p_ref|/|p_ref|`` with
``p_e`` the emulated body's momentum after the event (and the same for ``L`` when the reference spins),
``energy_ratio = ΔE_e/ΔE_ref`` and the reference's momenta after the event, peak force and duration. Events pair by order.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from control.logs import LogLike
from control.payload import InertialParams

CONTACT_THRESHOLD_N = 1.5  # N: |F̂| above this is contact (5σ of the paper's 0.3 N per-axis noise)
MERGE_GAP_S = 0.03  # s: dips shorter than this inside one contact do not split it
PAD_S = 0.1  # s of window either side of the samples above the threshold


def _events(t: NDArray[np.float64], force: NDArray[np.float64], threshold: float) -> list[tuple[int, int]]:
    """Index spans ``[i0, i1]`` of ``|force| > threshold`` with short gaps joined."""
    above = np.flatnonzero(np.linalg.norm(force, axis=1) > threshold)
    spans: list[tuple[int, int]] = []
    for i in above:
        if spans and t[i] - t[spans[-1][1]] <= MERGE_GAP_S:
            spans[-1] = (spans[-1][0], int(i))
        else:
            spans.append((int(i), int(i)))
    return spans


def contact_force(t: NDArray[np.float64], sensor_force: NDArray[np.float64], tcp_twist: Any, tcp_rotvec: Any,
                  payload: InertialParams) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The contact force ``F̂ = F_s + m a_c`` (N, world) and the actual CoM's velocity ``v_c`` (m/s, world)."""
    twist = np.asarray(tcp_twist, dtype=float)
    rot_tcp = [pin.exp3(np.asarray(r, dtype=float)) for r in np.asarray(tcp_rotvec, dtype=float)]
    com_w = np.array([r @ payload.com for r in rot_tcp])
    v_c = twist[:, :3] + np.cross(twist[:, 3:], com_w)
    return sensor_force + payload.mass * np.gradient(v_c, t, axis=0), v_c


def contact_events(t: Any, sensor_force: Any, tcp_twist: Any, tcp_rotvec: Any, model_velocity: Any,
                   model_angular_velocity: Any, model_rotvec: Any, payload: InertialParams,
                   chaser_speed: float | None = None, threshold: float = CONTACT_THRESHOLD_N) -> list[dict[str, Any]]:
    """Every contact event in the arrays (``(N, 3)`` world vectors, ``t`` in s; see the module docstring)."""
    t = np.asarray(t, dtype=float)
    fs = np.asarray(sensor_force, dtype=float)
    f_hat, v_c = contact_force(t, fs, tcp_twist, tcp_rotvec, payload)
    v_m = np.asarray(model_velocity, dtype=float)
    w_m = np.asarray(model_angular_velocity, dtype=float)
    rot_m = [pin.exp3(np.asarray(r, dtype=float)) for r in np.asarray(model_rotvec, dtype=float)]
    pad = max(1, int(round(PAD_S / float(np.median(np.diff(t))))))
    out = []
    for i0, i1 in _events(t, f_hat, threshold):
        a, b = max(0, i0 - pad), min(len(t) - 1, i1 + pad)
        dt = np.diff(t[a:b + 1])
        impulse = (fs[a:b] * dt[:, None]).sum(axis=0) + payload.mass * (v_c[b] - v_c[a])
        inertia_a = rot_m[a] @ payload.inertia @ rot_m[a].T
        inertia_b = rot_m[b] @ payload.inertia @ rot_m[b].T
        dp = payload.mass * (v_m[b] - v_m[a])
        dl = inertia_b @ w_m[b] - inertia_a @ w_m[a]
        energy = (0.5 * payload.mass * (v_m[b] @ v_m[b] - v_m[a] @ v_m[a])
                  + 0.5 * (w_m[b] @ inertia_b @ w_m[b] - w_m[a] @ inertia_a @ w_m[a]))
        ev: dict[str, Any] = {
            "start_s": float(t[i0]), "duration_s": float(t[i1] - t[i0] + np.median(dt)),
            "impulse": impulse.tolist(), "impulse_n_s": float(np.linalg.norm(impulse)),
            "peak_force": float(np.linalg.norm(f_hat[i0:i1 + 1], axis=1).max()),
            "emulated_peak_force": float((payload.mass * np.linalg.norm(np.diff(v_m[a:b + 1], axis=0), axis=1)
                                          / dt).max()),
            "momentum_change": dp.tolist(), "angular_momentum_change": dl.tolist(),
            "momentum": (payload.mass * v_m[b]).tolist(), "angular_momentum": (inertia_b @ w_m[b]).tolist(),
            "energy_change": float(energy), "restitution": None,
        }
        if chaser_speed is not None and float(dp @ dp) > 0.0:
            n = dp / np.linalg.norm(dp)
            lever = np.cross(dp, dl) / float(dp @ dp)
            u_before = float((v_m[a] + np.cross(w_m[a], lever)) @ n)
            u_after = float((v_m[b] + np.cross(w_m[b], lever)) @ n)
            closing = chaser_speed - u_before
            ev["restitution"] = float(-(chaser_speed - u_after) / closing) if closing > 0.0 else None
        out.append(ev)
    return out


def _pct(a: NDArray[np.float64], ref: NDArray[np.float64]) -> float | None:
    size = float(np.linalg.norm(ref))
    return None if size == 0.0 else float(100.0 * np.linalg.norm(a - ref) / size)


def with_reference(events: list[dict[str, Any]], reference: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each event beside the reference event of the same order (the reference's own extra events are counted)."""
    out = []
    for ev, ref in zip(events, reference):
        p_ref = np.asarray(ref["momentum"], dtype=float)
        l_ref = np.asarray(ref["angular_momentum"], dtype=float)
        spins = float(np.linalg.norm(l_ref)) > 1e-3 * max(float(np.linalg.norm(p_ref)), 1e-12)
        e_ref = float(ref["energy"])
        out.append({**ev, "reference_restitution": float(ref["restitution"]),
                    "momentum_error_pct": _pct(np.asarray(ev["momentum"]), p_ref),
                    "angular_momentum_error_pct": _pct(np.asarray(ev["angular_momentum"]), l_ref) if spins else None,
                    "energy_ratio": float(ev["energy_change"] / e_ref) if e_ref > 0.0 else None,
                    "reference_momentum": p_ref.tolist(), "reference_angular_momentum": l_ref.tolist(),
                    "reference_impulse_n_s": float(np.linalg.norm(ref["impulse"])),
                    "reference_peak_force": float(ref["peak_force"]),
                    "reference_duration_s": float(ref["duration_s"])})
    out.extend(events[len(reference):])
    return out


def contacts_section(log: LogLike, payload: InertialParams, meta: dict[str, Any] | None,
                     chaser_speed: float | None = None) -> dict[str, Any]:
    """The ``contacts`` section of a log: its events, with the sidecar's reference where it has one; the chaser's
    speed from ``chaser_speed`` (m/s, e.g. ``--chaser-speed``) or else the reference's."""
    needed = ("actual_TCP_force", "actual_TCP_speed", "actual_TCP_pose", "model_velocity", "model_angular_velocity",
              "model_pose")
    missing = [n for n in needed if not log.has(n)]
    if missing:
        return {"available": False, "reason": f"the log has no {missing[0]} column", "events": []}
    truth = (meta or {}).get("ground_truth") or {}
    reference = truth.get("contact_reference")
    speed = chaser_speed if chaser_speed is not None else (reference or {}).get("chaser_speed")
    wrench = log.vector("wrench_unbiased", 6) if log.has("wrench_unbiased") else log.vector("actual_TCP_force", 6)
    pose = log.vector("actual_TCP_pose", 6)
    model_pose = log.vector("model_pose", 6)
    events = contact_events(log.time, wrench[:, :3], log.vector("actual_TCP_speed", 6), pose[:, 3:],
                            log.vector("model_velocity", 3), log.vector("model_angular_velocity", 3),
                            model_pose[:, 3:], payload, None if speed is None else float(speed))
    out: dict[str, Any] = {"available": True, "chaser_speed": speed, "repeated_contacts": max(0, len(events) - 1)}
    if reference is not None:
        ref_events = list(reference.get("events", []))
        events = with_reference(events, ref_events)
        out["reference_repeated_contacts"] = max(0, len(ref_events) - 1)
    out["events"] = events
    return out


def chaser_contacts(log: LogLike, payload: InertialParams, meta: dict[str, Any] | None,
                    chaser_speed: float | None = None) -> dict[str, Any] | None:
    """The ``contacts`` section for a chaser's test (the sidecar carries the chaser's reference, or the user gave its
    speed), else ``None``: a hand's push is no contact."""
    section = contacts_section(log, payload, meta, chaser_speed)
    return section if ("reference_repeated_contacts" in section or chaser_speed is not None) else None


def contacts_summary(section: dict[str, Any]) -> str:
    """Lines for the text summary: one per event."""
    lines = [f"contacts: {len(section['events'])} (repeated {section['repeated_contacts']}"
             + (f", reference {section['reference_repeated_contacts']})" if "reference_repeated_contacts" in section
                else ")")]
    for i, ev in enumerate(section["events"]):
        line = (f"  contact {i + 1} at {ev['start_s']:.3f} s: impulse {ev['impulse_n_s']:.4f} N·s, peak "
                f"{ev['peak_force']:.1f} N, {1e3 * ev['duration_s']:.0f} ms")
        if ev.get("restitution") is not None:
            line += f", e {ev['restitution']:.3f}"
        if "reference_restitution" in ev:
            err = ev["momentum_error_pct"]
            line += (f" (reference {ev['reference_restitution']:.3f}), momentum error "
                     + ("n/a" if err is None else f"{err:.1f} %"))
            if ev.get("energy_ratio") is not None:
                line += f", energy ratio {ev['energy_ratio']:.2f}"
        lines.append(line)
    return "\n".join(lines)
