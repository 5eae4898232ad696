"""What ``control run`` shows while it runs and sums up at the end: the live status line on stderr (I/O: writes to
its stream) and the running figures of the end-of-run summary (speeds in m/s and rad/s, compute times in s, reported
in mm/s and µs).
"""

from __future__ import annotations

import math
import statistics
import sys
from typing import Any, TextIO

from control.law.step import StepResult


class StatusLine:
    """One live line on stderr: time, speed, contact state, brake, overruns."""

    def __init__(self, enabled: bool, stream: TextIO | None) -> None:
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval = 0.25 if self.tty else 2.0
        self.next_t = 0.0

    def update(self, t: float, r: StepResult, overruns: int, extra: str | None = None) -> None:
        if not self.enabled or t < self.next_t:
            return
        self.next_t = t + self.interval
        v = math.sqrt(sum(x * x for x in r.velocity))
        w = math.sqrt(sum(x * x for x in r.angular_velocity))
        state = "CONTACT" if r.force_confirmed else ("coast" if v > 1e-3 else "idle")
        line = (f"t {t:7.2f} s | speed {v * 1e3:6.1f} mm/s | ω {w:5.3f} rad/s | {state:7s} | "
                f"brake {r.brake_factor:4.2f} | overruns {overruns}" + (f" | {extra}" if extra else ""))
        self.stream.write(("\r" + line) if self.tty else (line + "\n"))
        self.stream.flush()

    def end(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


class RunStats:
    """Running figures for the end-of-run summary."""

    def __init__(self) -> None:
        self.max_speed = 0.0
        self.max_angular_speed = 0.0
        self.contacts = 0
        self.spikes = 0
        self.min_brake = 1.0
        self.overruns = 0
        self.caught_up = 0  # periods run on a held sample after late periods
        self.compute: list[float] = []
        self._contact = False

    def add(self, r: StepResult, compute_s: float, overrun: bool, periods: int = 1) -> None:
        self.max_speed = max(self.max_speed, math.sqrt(sum(x * x for x in r.velocity)))
        self.max_angular_speed = max(self.max_angular_speed, math.sqrt(sum(x * x for x in r.angular_velocity)))
        if r.force_confirmed and not self._contact:
            self.contacts += 1
        self._contact = r.force_confirmed
        self.spikes += int(r.spike_rejected)
        self.min_brake = min(self.min_brake, r.brake_factor)
        self.overruns += int(overrun)
        self.caught_up += periods - 1
        self.compute.append(compute_s)

    def as_dict(self, steps: int, duration_s: float) -> dict[str, Any]:
        c = sorted(self.compute) or [0.0]
        return {
            "steps": steps,
            "duration_s": round(duration_s, 6),
            "max_model_speed_mm_s": round(self.max_speed * 1e3, 3),
            "max_model_angular_speed_rad_s": round(self.max_angular_speed, 5),
            "contacts": self.contacts,
            "spikes_rejected": self.spikes,
            "min_brake_factor": round(self.min_brake, 4),
            "overruns": self.overruns,
            "periods_caught_up": self.caught_up,
            "compute_median_us": round(statistics.median(c) * 1e6, 1),
            "compute_max_us": round(c[-1] * 1e6, 1),
        }
