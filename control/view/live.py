"""``control run --view``, what is drawn: the panels, the history kept and the samples taken from the loop's ring
(network I/O through :class:`control.view.server.ViewServer`, in the view's own process:
:mod:`control.view.live_process`; nothing here touches the loop).

Panels: speed ‖v‖ (mm/s) and angular speed ‖ω‖ (deg/s) of the emulated body over the last 20 s (plot and value),
raw (bias-removed) and filtered force ‖F‖ (N), the confirmation counters and contact state, the brake factor β,
loop period and compute time, late periods and samples the view skipped, and the stop reason when the loop stops.
The path drawn is the model's (commanded) flange position over the last 20 s, coloured by body speed.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from numpy.typing import NDArray

from control.view.feed import LiveSample, sample_from_record
from control.view.server import ViewServer

HISTORY_S = 20.0
HISTORY_STEP_S = 0.1
"""Spacing of the samples kept for the path and the plot (s of controller time): 200 points over 20 s."""
TRACE_REDRAW_S = 0.5
"""The path and the plot (the heavy messages: 200 segments, 3 × 200 points) are sent at most this often (s of
controller time); the arm, the mock-up, the arrows and the numbers go out every refresh. At 30 Hz the traces alone
kept a software-rendered browser (headless Chromium on 2 cores) from drawing anything until the run ended."""


class LivePanels:
    """The GUI of the live view: read-only text fields and one plot; :meth:`update` takes the newest sample."""

    def __init__(self, view: ViewServer) -> None:
        import viser.uplot as uplot

        gui = view.gui
        with gui.add_folder("Emulated body"):
            self.speed = gui.add_text("speed (mm/s)", "0.0", disabled=True)
            self.omega = gui.add_text("angular speed (deg/s)", "0.00", disabled=True)
            self.plot = gui.add_uplot(
                (np.zeros(1), np.zeros(1), np.zeros(1)),
                (uplot.Series(label="t (s)"), uplot.Series(label="‖v‖ mm/s", stroke="#e8590c", width=2),
                 uplot.Series(label="‖ω‖ deg/s", stroke="#1971c2", width=2)),
                scales={"x": uplot.Scale(time=False)}, title="last 20 s (s before now)", aspect=1.6)
        with gui.add_folder("Wrench and contact"):
            self.raw = gui.add_text("raw |F| (N)", "0.0", disabled=True)
            self.filtered = gui.add_text("filtered |F| (N)", "0.0", disabled=True)
            self.counters = gui.add_text("counters force / torque", "0 / 0", disabled=True)
            self.contact = gui.add_text("contact", "no", disabled=True)
            self.brake = gui.add_text("brake factor", "1.00", disabled=True)
        with gui.add_folder("Loop"):
            self.period = gui.add_text("loop period (ms)", "–", disabled=True)
            self.compute = gui.add_text("compute (µs)", "–", disabled=True)
            self.late = gui.add_text("late periods", "0", disabled=True)
            self.skipped = gui.add_text("samples not drawn", "0", disabled=True)
            self.stop = gui.add_text("stop", "running", disabled=True)

    def update(self, s: LiveSample, late: int, skipped: int) -> None:
        self.speed.value = f"{math.hypot(*s.velocity) * 1e3:.1f}"
        self.omega.value = f"{math.degrees(math.hypot(*s.angular_velocity)):.2f}"
        self.raw.value = f"{math.hypot(*s.raw_wrench[:3]):.1f}"
        self.filtered.value = f"{math.hypot(*s.filtered[:3]):.1f}"
        self.counters.value = f"{s.force_counter} / {s.torque_counter}"
        self.contact.value = "confirmed" if s.force_confirmed else ("counting" if s.force_counter else "no")
        self.brake.value = f"{s.brake_factor:.2f}"
        self.period.value = f"{s.loop_period_s * 1e3:.2f}"
        self.compute.value = f"{s.compute_s * 1e6:.0f}"
        self.late.value = str(late)
        self.skipped.value = str(skipped)


def kept_samples(records: NDArray[np.float64], last_kept_t: float | None) -> tuple[list[LiveSample], LiveSample | None]:
    """Of the ring's new ``records`` (oldest first), the samples worth drawing: one every :data:`HISTORY_STEP_S`
    after ``last_kept_t`` for the path and the plot, and the newest. Only these are converted, so a refresh costs
    the same however fast the loop runs."""
    kept: list[LiveSample] = []
    for k in range(len(records)):
        t = float(records[k, 0])
        if last_kept_t is None or t - last_kept_t >= HISTORY_STEP_S:
            kept.append(sample_from_record(records[k]))
            last_kept_t = t
    return kept, (sample_from_record(records[-1]) if len(records) else None)


class LiveDrawer:
    """Draws forwarded samples into a :class:`ViewServer`: the 20 s history, the scene and the panels."""

    def __init__(self, view: ViewServer) -> None:
        self.view = view
        self.panels = LivePanels(view)
        self.history: collections.deque[LiveSample] = collections.deque()
        self.drawn = 0
        self._traces_t: float | None = None  # controller time the path and plot were last sent

    def draw(self, kept: list[LiveSample], newest: LiveSample, late: int, skipped: int) -> None:
        self.history.extend(kept)
        while self.history and newest.t - self.history[0].t > HISTORY_S:
            self.history.popleft()
        view, s = self.view, newest
        h = list(self.history) + [s]
        with view.server.atomic():
            view.show_robot(s.q, s.tcp_pose)
            view.show_model_pose(s.model_pose)
            view.show_wrench(s.tcp_pose, s.filtered if s.force_confirmed else None)
            self.panels.update(s, late, skipped)
            if self._traces_t is None or s.t - self._traces_t >= TRACE_REDRAW_S or s.t < self._traces_t:
                self._traces_t = s.t
                speeds = np.array([math.hypot(*x.velocity) for x in h])
                view.show_path([x.model_pose[:3] for x in h], speeds)
                t = np.array([x.t for x in h])
                self.panels.plot.data = (t - t[-1], speeds * 1e3,
                                         np.array([math.degrees(math.hypot(*x.angular_velocity)) for x in h]))
        self.drawn += 1

    def show_stop(self, message: str) -> None:
        self.panels.stop.value = message
