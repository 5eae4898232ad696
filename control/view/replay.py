"""A recorded log as the replay view needs it: per-row robot state, the emulated body's path and speed, and the
coasts and pushes the validation found, with Simulation B's predicted path beside each coast. Pure: no I/O (the
caller reads the log, :func:`control.analysis.report.run_validation`).

Works on any log this project writes: a ``control run`` log (model pose, body velocity, filtered wrench, counters)
and an ``ident sweep`` / ``ident excite`` log (commanded pose instead of the model's; no coasts). Units SI, world
frame ``{W}``.

Simulation B's path: :attr:`control.analysis.validation.CoastResult.sim_b_velocity` integrated the way the controller's body
model integrates its pose, ``p_k = p_{k−1} + v_k·Δt_k`` (the new velocity over the sample's interval), from the
robot's actual flange position at coast entry.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from control.logs import LogData, optional_vector
from control.analysis.validation import ValidationResult


@dataclass(frozen=True)
class Interval:
    """A marked stretch of the log: ``kind`` ``coast`` or ``push``, times in s from the log's clock."""

    kind: str
    start_s: float
    end_s: float
    label: str


@dataclass(frozen=True)
class CoastPrediction:
    """Simulation B beside one coast: the robot's flange path and the predicted one over the coast rows (m)."""

    start_row: int
    stop_row: int
    robot_path: NDArray[np.float64]  # (n, 3)
    sim_b_path: NDArray[np.float64]  # (n, 3)
    speed_rms_mm_s: float


@dataclass
class ReplayTrack:
    """The log's rows for the replay view (``time`` from 0 at the first row)."""

    time: NDArray[np.float64]  # (N,) s
    q: NDArray[np.float64]  # (N, 6) rad
    tcp_pose: NDArray[np.float64]  # (N, 6) actual flange pose
    commanded_pose: NDArray[np.float64] | None  # (N, 6) model_pose (control run) or commanded_pose (sweeps)
    speed: NDArray[np.float64]  # (N,) m/s: the body's (model_velocity) or the flange's
    filtered: NDArray[np.float64] | None  # (N, 6) N, N·m
    raw_wrench: NDArray[np.float64] | None  # (N, 6) N, N·m (wrench_unbiased, else actual_TCP_force)
    force_counter: NDArray[np.float64] | None
    brake: NDArray[np.float64] | None
    kind: str  # "controller" or "sweep"
    intervals: list[Interval] = field(default_factory=list)
    predictions: list[CoastPrediction] = field(default_factory=list)

    def row_at(self, t: float) -> int:
        """The last row at or before ``t`` (s from the start), clamped to the log."""
        return int(np.clip(np.searchsorted(self.time, t, side="right") - 1, 0, len(self.time) - 1))

    @property
    def duration_s(self) -> float:
        return float(self.time[-1])


def _contacts(time_s: NDArray[np.float64], counter: NDArray[np.float64], n_conf: int) -> list[Interval]:
    """Stretches with the force channel confirmed (counter saturated): the pushes as the controller saw them."""
    on = counter >= n_conf
    edges = np.flatnonzero(np.diff(on.astype(int)))
    starts = [0] if on[0] else []
    starts += [int(e) + 1 for e in edges if not on[e]]
    out = []
    for k, s in enumerate(starts):
        later = np.flatnonzero(~on[s:])
        e = s + int(later[0]) if later.size else len(on)
        out.append(Interval("push", float(time_s[s]), float(time_s[e - 1]), f"push {k + 1}"))
    return out


def build_track(log: LogData, result: ValidationResult | None) -> ReplayTrack:
    """The replay track of ``log``; ``result`` (the validation of a controller log) adds coasts, pushes and
    Simulation B. Raises :class:`control.logs.LogError` when the log lacks joints or flange pose."""
    t0 = float(log.time[0])
    time_s = np.asarray(log.time, dtype=float) - t0
    q = log.vector("actual_q", 6)
    tcp = log.vector("actual_TCP_pose", 6)
    controller = log.has("model_pose")
    commanded = optional_vector(log, "model_pose", 6) if controller else optional_vector(log, "commanded_pose", 6)
    if log.has("model_velocity"):
        speed = np.linalg.norm(log.vector("model_velocity", 3), axis=1)
    elif log.has("actual_TCP_speed"):
        speed = np.linalg.norm(log.vector("actual_TCP_speed", 6)[:, :3], axis=1)
    else:
        speed = np.zeros(len(time_s))
    raw = optional_vector(log, "wrench_unbiased", 6)
    raw = raw if raw is not None else optional_vector(log, "actual_TCP_force", 6)
    counter = log.scalar("force_counter") if log.has("force_counter") else None
    track = ReplayTrack(time_s, q, tcp, commanded, speed, optional_vector(log, "wrench_filtered", 6), raw, counter,
                        log.scalar("brake_factor") if log.has("brake_factor") else None,
                        "controller" if controller else "sweep")
    if result is None:
        return track
    for c in result.coasts:
        s, e = c.start_row, c.stop_row
        track.intervals.append(Interval("coast", float(time_s[s]), float(time_s[e - 1]),
                                        f"coast {c.index} ({c.axis}, {c.v0_mm_s:.0f} mm/s)"))
        dt = np.diff(time_s[s:e], prepend=time_s[s])
        sim_b = tcp[s, :3] + np.cumsum(c.sim_b_velocity * dt[:, None], axis=0)
        track.predictions.append(CoastPrediction(s, e, tcp[s:e, :3].copy(), sim_b, c.speed_rms_mm_s))
    pushes = (result.push_phase or {}).get("pushes") or []
    if pushes:
        for k, p in enumerate(pushes):
            start = float(p["start_s"]) - t0
            track.intervals.append(Interval("push", start, start + float(p["window_s"]),
                                            f"push {k + 1} ({p['axis']}, {p['peak_force_n']:.1f} N)"))
    elif counter is not None:
        track.intervals += _contacts(time_s, counter, result.params.confirmation_steps)
    track.intervals.sort(key=lambda iv: iv.start_s)
    return track
