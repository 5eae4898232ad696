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


def _reference() -> dict:
    j, w, _, energy = _expected()
    return {"chaser_speed": CHASER, "events": [{
        "start_s": T0, "duration_s": T_CONTACT, "impulse": (1.1 * j).tolist(), "peak_force": 30.0,
        "momentum": (1.1 * j).tolist(), "angular_momentum": (0.8 * BODY.inertia @ w).tolist(), "restitution": 0.5,
        "energy": 2.0 * energy}]}


def test_report_figure_draws_the_force_and_both_momenta():
    """The figure's curves against the synthetic contact: the force along n peaks at PEAK, the emulated momentum
    along n ends at |J|, the reference's level is 1.1 |J|, the angular momentum's 0.8 |I ω|."""
    from control.analysis.contact_report import contact_figure

    j, w, _, _ = _expected()
    reference = _reference()
    log = _log(reference)
    fig = contact_figure(log, BODY, contacts_section(log, BODY, log.meta))
    force_ax, momentum_ax, angular_ax = fig.axes
    assert max(force_ax.lines[0].get_ydata()) == pytest.approx(PEAK, rel=0.03)
    emulated, ref_level = momentum_ax.lines[0].get_ydata(), momentum_ax.lines[1].get_ydata()
    assert emulated[0] == pytest.approx(0.0, abs=1e-12) and emulated[-1] == pytest.approx(np.linalg.norm(j), rel=1e-9)
    assert ref_level[0] == pytest.approx(1.1 * np.linalg.norm(j), rel=1e-9)
    assert angular_ax.lines[0].get_ydata()[-1] == pytest.approx(np.linalg.norm(BODY.inertia @ w), rel=1e-9)
    assert angular_ax.lines[1].get_ydata()[0] == pytest.approx(0.8 * np.linalg.norm(BODY.inertia @ w), rel=1e-9)


def test_validate_report_carries_the_contacts(tmp_path, capsys):
    """`control validate --report` on the synthetic log written to disk: report.md's contacts table and figure,
    metrics.json's contacts with the known momentum error; a log without a chaser's reference or speed gets none."""
    import json

    from control.cli import main
    from control.analysis.contacts import chaser_contacts
    from control.logs import LogWriter, read_log

    reference = _reference()
    log = _log(reference)
    names = ("wrench_unbiased", "actual_TCP_force", "actual_TCP_speed", "actual_TCP_pose", "model_velocity",
             "model_angular_velocity", "model_pose")
    arrays = {n: log.vector(n) for n in names}
    payload = {"mass": BODY.mass, "com": BODY.com.tolist(), "inertia": BODY.inertia.tolist()}
    for name, meta in (("chaser", {"ground_truth": {"contact_reference": reference}}), ("hand", {})):
        fields = [("timestamp", 1)] + [(n, arrays[n].shape[1]) for n in names]
        with LogWriter(tmp_path / f"{name}.csv", fields, {"rate_hz": RATE, "config": {"payload": payload}, **meta}) as w:
            for i, t in enumerate(log.time):
                w.write(t, *(arrays[n][i] for n in names))
    assert main(["validate", str(tmp_path / "chaser.csv"), "--report", str(tmp_path / "rep")]) == 0
    md = (tmp_path / "rep" / "report.md").read_text(encoding="utf-8")
    row = next(line for line in md.split("## Contacts")[1].splitlines() if line.startswith("| 1 |"))
    assert f"| {100.0 * 0.1 / 1.1:.1f} | {100.0 * 0.2 / 0.8:.1f} | 0.50 |" in row
    assert "](fig13_contacts.png)" in md and (tmp_path / "rep" / "fig13_contacts.png").stat().st_size > 10_000
    ev = json.loads((tmp_path / "rep" / "metrics.json").read_text(encoding="utf-8"))["contacts"]["events"][0]
    assert ev["momentum_error_pct"] == pytest.approx(100.0 * 0.1 / 1.1, rel=1e-6)
    capsys.readouterr()
    hand = read_log(tmp_path / "hand.csv")
    assert chaser_contacts(hand, BODY, hand.meta) is None  # what write_report is given for a hand's push
    assert chaser_contacts(hand, BODY, hand.meta, chaser_speed=CHASER) is not None  # --chaser-speed: a chaser's test
