"""The ``contacts`` bookkeeping of ``control validate`` on a synthetic log with a known impulse: a half-sine
contact force off the CoM on a mock-up the arm moves slowly meanwhile, the emulated body answering it exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control.analysis.contacts import contacts_section
from control.logs import LogData
from control.payload import InertialParams

BODY = InertialParams(7.148, np.array([0.1228, -0.0145, -0.0142]), np.diag([0.384, 0.505, 0.290]))
RATE, T0, T_CONTACT, PEAK = 125.0, 1.0, 0.1, 20.0  # Hz, s, s, N
NORMAL = np.array([-1.0, 0.0, 0.0])
LEVER = np.array([0.0, 0.05, 0.0])  # m, from the CoM to the line of action
CHASER = 0.05  # m/s


def _log(reference: dict | None = None) -> LogData:
    t = np.arange(0.0, 2.5, 1.0 / RATE)
    phase = np.clip((t - T0) / T_CONTACT, 0.0, 1.0)
    force = PEAK * np.sin(math.pi * phase)[:, None] * NORMAL  # zero outside the contact
    share = 0.5 * (1.0 - np.cos(math.pi * phase))  # ∫F dt so far / J
    impulse = 2.0 * PEAK * T_CONTACT / math.pi * NORMAL
    v_model = share[:, None] * impulse / BODY.mass
    w_model = share[:, None] * np.linalg.solve(BODY.inertia, np.cross(LEVER, impulse))
    # The actual mock-up drifts along y (the arm), 0 → 20 mm/s over 0.8 s from 0.9 s: the sensor reads −m a_c too.
    ramp = np.clip((t - 0.9) / 0.8, 0.0, 1.0)
    v_actual = np.outer(0.02 * (ramp * ramp * (3 - 2 * ramp)), [0.0, 1.0, 0.0])
    a_actual = np.outer(0.02 * 6 * ramp * (1 - ramp) / 0.8, [0.0, 1.0, 0.0])
    sensor = force - BODY.mass * a_actual
    zeros = np.zeros((len(t), 3))
    meta = None if reference is None else {"ground_truth": {"contact_reference": reference}}
    return LogData.from_arrays({
        "timestamp": t, "wrench_unbiased": np.hstack([sensor, zeros]), "actual_TCP_force": np.hstack([sensor, zeros]),
        "actual_TCP_speed": np.hstack([v_actual, zeros]), "actual_TCP_pose": np.hstack([zeros, zeros]),
        "model_velocity": v_model, "model_angular_velocity": w_model, "model_pose": np.hstack([zeros, zeros]),
    }, meta)


def _expected() -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    j = 2.0 * PEAK * T_CONTACT / math.pi * NORMAL
    w = np.linalg.solve(BODY.inertia, np.cross(LEVER, j))
    u_after = (j / BODY.mass + np.cross(w, LEVER)) @ NORMAL  # the line of action's normal speed after
    energy = 0.5 * BODY.mass * (j / BODY.mass) @ (j / BODY.mass) + 0.5 * w @ BODY.inertia @ w
    return j, w, np.array(-(CHASER - u_after) / CHASER), energy


def test_impulse_momenta_and_restitution_from_the_log_alone():
    j, w, e, energy = _expected()
    section = contacts_section(_log(), BODY, None, chaser_speed=CHASER)
    assert section["available"] and len(section["events"]) == 1 and section["repeated_contacts"] == 0
    ev = section["events"][0]
    np.testing.assert_allclose(ev["impulse"], j, rtol=0.01, atol=0.002 * np.linalg.norm(j))  # the arm's drift removed
    np.testing.assert_allclose(ev["momentum_change"], j, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ev["angular_momentum_change"], np.cross(LEVER, j), rtol=1e-9, atol=1e-12)
    assert ev["restitution"] == pytest.approx(float(e), rel=1e-9)
    assert ev["energy_change"] == pytest.approx(energy, rel=1e-9)
    assert ev["peak_force"] == pytest.approx(PEAK, rel=0.03)
    assert ev["duration_s"] == pytest.approx(T_CONTACT, abs=2.5 / RATE)


def test_against_a_reference_with_known_differences():
    j, w, e, energy = _expected()
    reference = {"chaser_speed": CHASER, "events": [{
        "start_s": T0, "duration_s": T_CONTACT, "impulse": (1.1 * j).tolist(), "peak_force": 30.0,
        "momentum": (1.1 * j).tolist(), "angular_momentum": (0.8 * BODY.inertia @ w).tolist(), "restitution": 0.5,
        "energy": 2.0 * energy}]}
    section = contacts_section(_log(reference), BODY, {"ground_truth": {"contact_reference": reference}})
    ev = section["events"][0]
    assert ev["momentum_error_pct"] == pytest.approx(100.0 * 0.1 / 1.1, rel=1e-6)
    assert ev["angular_momentum_error_pct"] == pytest.approx(100.0 * 0.2 / 0.8, rel=1e-6)
    assert ev["energy_ratio"] == pytest.approx(0.5, rel=1e-9)
    assert ev["reference_restitution"] == 0.5
    assert ev["restitution"] == pytest.approx(float(e), rel=1e-9)  # the speed from the sidecar's chaser
    assert section["reference_repeated_contacts"] == 0
