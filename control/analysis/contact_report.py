"""The contacts section of the validation report: its table (markdown) and its figure, the contact force and the
emulated body's momenta over each contact against the free-body reference. Pure (the figure is returned, the caller
saves it); no I/O.

Per event (world axes, SI), along the event's normal ``n = Δp/|Δp|`` (the emulated momentum change):

* the contact force estimated from the reading, ``F̂·n`` (:func:`control.analysis.contacts.contact_force`), and the
  force the emulated body felt, ``m (dv_model/dt)·n``; the reference's peak ``|F|`` as a level;
* the reference's contact duration as a span from the event's onset;
* the emulated linear momentum ``m v_model·n`` and the reference's after the contact, ``p_ref·n``;
* when the reference spins, the emulated angular momentum about its CoM along ``a = L_ref/|L_ref|``,
  ``(R I Rᵀ ω_model)·a``, and ``|L_ref|``.

Windows are the section's events padded by :data:`control.analysis.contacts.PAD_S` either side.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from control.analysis.contacts import PAD_S, contact_force
from control.logs import LogLike, optional_vector
from control.payload import InertialParams

MAX_EVENTS_DRAWN = 4  # the figure's rows; the table lists every event


def _num(x: Any, fmt: str) -> str:
    return "–" if x is None else format(float(x), fmt)


def contacts_markdown(section: dict[str, Any]) -> str:
    """The report's ``## Contacts`` section: one table row per event, the repeated contacts and the chaser's speed."""
    out = ["## Contacts\n"]
    if not section.get("available"):
        out.append(f"Not computed: {section.get('reason')}.\n")
        return "\n".join(out)
    events = section["events"]
    speed = section.get("chaser_speed")
    out.append(f"{len(events)} contact event(s); repeated contacts {section['repeated_contacts']}"
               + (f" (reference {section['reference_repeated_contacts']})" if "reference_repeated_contacts" in section
                  else "")
               + ("; chaser speed unknown, so no restitution" if speed is None
                  else f"; chaser approach speed {1e3 * float(speed):.1f} mm/s") + ".\n")
    if not events:
        return "\n".join(out)
    with_ref = any("reference_restitution" in ev for ev in events)
    head = ["contact", "start (s)", "duration (ms)", "impulse (N·s)", "peak F̂ (N)", "emulated peak (N)", "e"]
    if with_ref:
        head += ["e reference", "momentum error (%)", "angular momentum error (%)", "energy ratio",
                 "reference impulse (N·s)", "reference peak (N)", "reference duration (ms)"]
    out.append("| " + " | ".join(head) + " |")
    out.append("|" + " --- |" * len(head))
    for i, ev in enumerate(events):
        row = [str(i + 1), f"{ev['start_s']:.3f}", f"{1e3 * ev['duration_s']:.0f}", f"{ev['impulse_n_s']:.4f}",
               f"{ev['peak_force']:.1f}", f"{ev['emulated_peak_force']:.1f}", _num(ev.get("restitution"), ".3f")]
        if with_ref:
            dur = ev.get("reference_duration_s")
            row += [_num(ev.get("reference_restitution"), ".3f"), _num(ev.get("momentum_error_pct"), ".1f"),
                    _num(ev.get("angular_momentum_error_pct"), ".1f"), _num(ev.get("energy_ratio"), ".2f"),
                    _num(ev.get("reference_impulse_n_s"), ".4f"), _num(ev.get("reference_peak_force"), ".1f"),
                    "–" if dur is None else f"{1e3 * float(dur):.0f}"]
        out.append("| " + " | ".join(row) + " |")
    out.append("\nF̂ is the contact force estimated from the reading and the mock-up's motion; the emulated peak is the "
               "force the controller's model felt. The reference is the same contact on the free mock-up "
               "(see `docs/how-it-works/contact.md`).\n")
    return "\n".join(out)


def contact_figure(log: LogLike, payload: InertialParams, section: dict[str, Any]) -> Any:
    """A matplotlib figure (or ``None`` without events or the columns): per event, the contact force and the
    emulated vs reference momenta along its normal (see the module docstring)."""
    events = [ev for ev in section.get("events", []) if float(np.linalg.norm(ev["momentum_change"])) > 0.0]
    cols = {name: optional_vector(log, name, size) for name, size in
            (("actual_TCP_speed", 6), ("actual_TCP_pose", 6), ("model_velocity", 3),
             ("model_angular_velocity", 3), ("model_pose", 6))}
    reading = optional_vector(log, "wrench_unbiased", 6)
    if reading is None:
        reading = optional_vector(log, "actual_TCP_force", 6)
    if not events or reading is None or any(v is None for v in cols.values()):
        return None
    import matplotlib.figure

    t = np.asarray(log.time, dtype=float)
    f_hat, _ = contact_force(t, reading[:, :3], cols["actual_TCP_speed"], cols["actual_TCP_pose"][:, 3:], payload)
    v_m, w_m = cols["model_velocity"], cols["model_angular_velocity"]
    drawn = events[:MAX_EVENTS_DRAWN]
    spins = any(ev.get("angular_momentum_error_pct") is not None for ev in drawn)
    fig = matplotlib.figure.Figure(figsize=(12 if spins else 10, 3.4 * len(drawn)), layout="constrained")
    axes = fig.subplots(len(drawn), 3 if spins else 2, squeeze=False)
    for row, ev in enumerate(drawn):
        sel = (t >= ev["start_s"] - PAD_S) & (t <= ev["start_s"] + ev["duration_s"] + PAD_S)
        tt = 1e3 * (t[sel] - ev["start_s"])
        n = np.asarray(ev["momentum_change"], dtype=float)
        n = n / np.linalg.norm(n)
        ax = axes[row, 0]
        ax.plot(tt, f_hat[sel] @ n, color="black", lw=1.3, label="contact force F̂ (reading + m a_c)")
        ax.plot(tt, payload.mass * np.gradient(v_m[sel], t[sel], axis=0) @ n, color="tab:orange", lw=1.1,
                label="felt by the emulated body")
        if ev.get("reference_peak_force") is not None:
            ax.axhline(ev["reference_peak_force"], color="tab:blue", ls="--", lw=1.0, label="reference peak |F|")
        if ev.get("reference_duration_s") is not None:  # aligned at the onset: the durations side by side
            ax.axvspan(0.0, 1e3 * float(ev["reference_duration_s"]), color="tab:blue", alpha=0.12,
                       label="reference's duration")
        ax.set(xlabel="time from contact start (ms)", ylabel="force along n (N)", title=f"contact {row + 1}: force")
        ax.legend(fontsize=8)
        ax = axes[row, 1]
        ax.plot(tt, payload.mass * v_m[sel] @ n, color="tab:orange", lw=1.3, label="emulated body m v·n")
        if ev.get("reference_momentum") is not None:
            ax.axhline(float(np.asarray(ev["reference_momentum"], dtype=float) @ n), color="tab:blue", ls="--",
                       lw=1.1, label="reference after the contact")
        ax.set(xlabel="time from contact start (ms)", ylabel="momentum along n (kg·m/s)",
               title=f"contact {row + 1}: momentum" + (f", error {ev['momentum_error_pct']:.1f} %"
                                                       if ev.get("momentum_error_pct") is not None else ""))
        ax.legend(fontsize=8)
        if spins:
            _angular_panel(axes[row, 2], row, ev, sel, tt, w_m, cols["model_pose"], payload)
    return fig


def _angular_panel(ax: Any, row: int, ev: dict[str, Any], sel: np.ndarray, tt: np.ndarray, w_m: np.ndarray,
                   model_pose: np.ndarray, payload: InertialParams) -> None:
    """The emulated angular momentum about the CoM along the reference's, against the reference's."""
    if ev.get("angular_momentum_error_pct") is None:
        ax.set_axis_off()
        return
    l_ref = np.asarray(ev["reference_angular_momentum"], dtype=float)
    a = l_ref / np.linalg.norm(l_ref)
    l_m = np.array([pin.exp3(r) @ payload.inertia @ pin.exp3(r).T @ w
                    for r, w in zip(model_pose[sel, 3:], w_m[sel])])
    ax.plot(tt, l_m @ a, color="tab:orange", lw=1.3, label="emulated body (R I Rᵀ ω)·a")
    ax.axhline(float(np.linalg.norm(l_ref)), color="tab:blue", ls="--", lw=1.1, label="reference |L| after")
    ax.set(xlabel="time from contact start (ms)", ylabel="angular momentum (kg·m²/s)",
           title=f"contact {row + 1}: angular momentum, error {ev['angular_momentum_error_pct']:.1f} %")
    ax.legend(fontsize=8)
