"""``control view LOG``'s player: a time slider, play / pause and 0.25–4× speed over a :class:`ReplayTrack`, drawn
into a :class:`control.view.server.ViewServer` (network I/O; a daemon thread advances the slider while playing).

Beside the scene of the live view it draws the whole commanded path coloured by speed, each coast's actual flange
path (black) and Simulation B's prediction from the same entry state (yellow), and lists the coasts and pushes the
validation found; the phase field says which one the slider is in.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np

from control import interrupts
from control.view.replay import ReplayTrack
from control.view.server import ViewServer

SPEEDS = ("0.25", "0.5", "1", "2", "4")
"""Playback speeds offered (× real time)."""
REFRESH_HZ = 30.0
COAST_COLOUR = (20, 20, 20)
SIM_B_COLOUR = (240, 200, 0)


class ReplayPlayer:
    """The replay GUI and its play thread. ``time`` on the slider is seconds from the log's first row."""

    def __init__(self, view: ViewServer, track: ReplayTrack, title: str) -> None:
        self.view = view
        self.track = track
        gui = view.gui
        dt = float(np.median(np.diff(track.time))) if len(track.time) > 1 else 0.01
        gui.add_markdown(f"**{title}** — {track.kind} log, {track.duration_s:.2f} s, {len(track.time)} rows")
        self.slider = gui.add_slider("time (s)", 0.0, max(track.duration_s, dt), round(dt, 6), 0.0)
        self.play = gui.add_button("play")
        self.pause = gui.add_button("pause")
        self.speed_choice = gui.add_dropdown("speed (×)", SPEEDS, initial_value="1")
        self.phase = gui.add_text("phase", "–", disabled=True)
        self.speed = gui.add_text("speed (mm/s)", "0.0", disabled=True)
        self.com = gui.add_text("mock-up CoM (m)", "", disabled=True)
        lines = [f"- {iv.label}: {iv.start_s:.2f}–{iv.end_s:.2f} s" for iv in track.intervals]
        lines += [f"- Simulation B, coast {i + 1}: speed RMS {p.speed_rms_mm_s:.1f} mm/s"
                  for i, p in enumerate(track.predictions)]
        gui.add_markdown("**Found by validation**\n\n" + ("\n".join(lines) if lines else "no coasts or pushes"))
        self.playing = False
        self._done = threading.Event()
        self._draw_static()
        self.slider.on_update(lambda _event: self.show(float(self.slider.value)))
        self.play.on_click(lambda _event: self._set_playing(True))
        self.pause.on_click(lambda _event: self._set_playing(False))
        self.show(0.0)
        self._thread = threading.Thread(target=self._run, name="control-view-player", daemon=True)
        self._thread.start()

    def _draw_static(self) -> None:
        tr = self.track
        path = tr.commanded_pose[:, :3] if tr.commanded_pose is not None else tr.tcp_pose[:, :3]
        step = max(1, len(path) // 4000)
        self.view.show_path(path[::step], tr.speed[::step])
        for i, p in enumerate(tr.predictions):
            self.view.show_line(f"/coast{i + 1}/robot", p.robot_path, COAST_COLOUR, width=2.0)
            self.view.show_line(f"/coast{i + 1}/sim_b", p.sim_b_path, SIM_B_COLOUR, width=4.0)

    def _set_playing(self, on: bool) -> None:
        if on and float(self.slider.value) >= self.track.duration_s:
            self.slider.value = 0.0
        self.playing = on

    def show(self, t: float) -> int:
        """Draw the log at ``t`` (s from its start); returns the row shown."""
        tr = self.track
        k = tr.row_at(t)
        with self.view.server.atomic():
            self.view.show_robot(tr.q[k], tr.tcp_pose[k])
            self.view.show_model_pose(tr.commanded_pose[k] if tr.commanded_pose is not None else None)
            confirmed = tr.force_counter is not None and tr.filtered is not None and \
                np.any(tr.filtered[k, :3] != 0.0)
            self.view.show_wrench(tr.tcp_pose[k], tr.filtered[k] if confirmed else None)
            phase = [iv.label for iv in tr.intervals if iv.start_s <= tr.time[k] <= iv.end_s]
            self.phase.value = ", ".join(phase) if phase else "–"
            self.speed.value = f"{tr.speed[k] * 1e3:.1f}"
            self.com.value = ", ".join(f"{x:.4f}" for x in self.view.mockup_centre())
        return k

    def _run(self) -> None:
        period = 1.0 / REFRESH_HZ
        last = time.monotonic()
        while not self._done.wait(period):
            now = time.monotonic()
            if self.playing:
                t = float(self.slider.value) + (now - last) * float(self.speed_choice.value)
                if t >= self.track.duration_s:
                    t, self.playing = self.track.duration_s, False
                self.slider.value = round(t, 6)  # on_update draws it
            last = now

    def close(self) -> None:
        self._done.set()
        self._thread.join(timeout=2.0)


def serve_forever(seconds: float | None) -> None:
    """Block the command while the page is served: ``seconds``, or until Ctrl-C (``None``)."""
    try:
        if seconds is None:
            while True:
                time.sleep(3600.0)
        time.sleep(seconds if math.isfinite(seconds) else 0.0)
    except KeyboardInterrupt:
        interrupts.acknowledge()  # Ctrl-C is how this command ends
