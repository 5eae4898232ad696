"""The figures of the how-it-works pages, computed from the project's own models (no measurement, no simulation
run): the paper's translation sweep and the push-phase loop's closed-loop pole against the virtual/physical mass
ratio. Writes PNG files next to this script (I/O: matplotlib, Agg).

    python docs/how-it-works/figures.py
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from control.config import load_mockup  # noqa: E402
from control.law.push_phase.settings import CompensationSettings  # noqa: E402
from control.law.push_phase.stability import LoopChannel, ServoModel, spectral_radius  # noqa: E402
from trajectories.sweeps import TranslationSweep  # noqa: E402
from trajectories.ur10e import HOME_Q, UR10eModel  # noqa: E402

HERE = Path(__file__).resolve().parent


def sweep_figure(path: Path) -> None:
    """``s(t)``, ``ṡ`` and ``s̈`` of the paper's 100 mm, 0.5 Hz, 4-cycle translation along X (analytic)."""
    sweep = TranslationSweep(UR10eModel().fk_pose(HOME_Q), "x")
    t = np.linspace(0.0, sweep.duration, 801)
    s = sweep.sample(t)
    start = s.pose[0, 0]
    fig, axes = plt.subplots(3, 1, figsize=(7, 5), sharex=True)
    for ax, y, label in zip(axes, (1e3 * (s.pose[:, 0] - start), s.twist[:, 0], s.accel[:, 0]),
                            ("x − x_start (mm)", "v_x (m/s)", "a_x (m/s²)")):
        ax.plot(t, y, color="tab:blue")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title("Eq. 1 under the C³ envelope: 4 cycles at 0.5 Hz, the first and last the ramps")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def stability_figure(path: Path) -> None:
    """Largest closed-loop pole of the translation channel against ``r = m_v/m_p`` (Table 1 mock-up, 125 Hz,
    contact EMA), for the paper's loop and the improved mode at a few gains, with the compensator's mass exact and
    30 % too high (the margin ``control run``'s check demands), and the commanded motion source."""
    cfg = load_mockup()
    params = cfg.controller.for_rate(125.0)
    m_p = cfg.payload.mass
    servo = ServoModel.from_params(params)
    base = CompensationSettings.from_params(params)
    ratios = np.geomspace(0.05, 4.0, 60)
    cases = [("paper (g = 0)", dict(gain=0.0), 1.0), ("measured, g = 1", dict(gain=1.0), 1.0),
             ("measured, g = 1, mass 30 % over-estimated", dict(gain=1.0), 1.3),
             ("measured, g = 0.75, mass 30 % over-estimated", dict(gain=0.75), 1.3),
             ("commanded, g = 1", dict(gain=1.0, source="commanded"), 1.0)]
    alpha = min(1.0, base.contact_ema_gain * params.force_ema_alpha)
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, overrides, over in cases:
        settings = CompensationSettings.from_params(params, **overrides)
        radii = [spectral_radius(LoopChannel(r * m_p, m_p, over * m_p, params.translational_damping,
                                             params.translational_decay, alpha), settings, servo, 1.0 / 125.0)
                 for r in ratios]
        ax.semilogx(ratios, radii, label=label)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_ylim(0.9, 1.3)
    ax.set_xlabel("virtual / physical mass r = m_v / m_p")
    ax.set_ylabel("largest |z| of the closed loop")
    ax.set_title("Push-phase loop, one translation channel (stable below 1)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    sweep_figure(HERE / "sweep.png")
    stability_figure(HERE / "stability.png")


if __name__ == "__main__":
    main()
