"""``control characterize``'s analysis: per-axis servo fits and the wrench–motion skew from the multisine sweep logs,
the ``servo_response:`` section they make, and its Bode figure (the only I/O here: :func:`bode_figure` writes a PNG).

Inputs per axis: the sweep (:mod:`trajectories.multisine`: its lines, start pose, world axis, analysis window) and
its log (``commanded_pose``, ``actual_TCP_pose``, ``actual_TCP_force``, ``sweep_time``; the controller payload 0 as
:mod:`ident.sweep` sets it). The servo fit is :mod:`control.analysis.servo_response`, the skew
:mod:`control.analysis.wrench_skew` on all the logs together (one sensor, one skew).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control.analysis.servo_response import (
    ServoFit,
    assumed_response,
    axis_summary,
    extra_response,
    fit_extra_response,
    measured_response,
    swept_scalar,
)
from control.analysis.wrench_skew import SkewFit, fit_wrench_skew, skew_segment
from control.logs import LogLike
from control.payload import InertialParams


@dataclass(frozen=True)
class AxisResult:
    axis: str  # x, y, z, rx, ry, rz
    frequencies_hz: NDArray[np.float64]
    measured: NDArray[np.complex128]  # H_k
    assumed: NDArray[np.complex128]  # H_a
    fit: ServoFit


def axis_name(sweep: Any) -> str:
    """``x``… for a translation sweep, ``rx``… for a rotation."""
    return ("r" if "rotation" in sweep.kind else "") + sweep.axis_name


def analyse_axis(sweep: Any, log: LogLike, lookahead_s: float, gain: float, rate_hz: float) -> AxisResult:
    """The measured response of one axis on its analysis window, against the assumed servo."""
    lo, hi = sweep.analysis_window
    st = log.scalar("sweep_time")
    rows = (st >= lo - 1e-9) & (st < hi - 1e-9)
    rotation = "rotation" in sweep.kind
    command = swept_scalar(log.vector("commanded_pose")[rows], sweep.start, sweep.axis, rotation)
    actual = swept_scalar(log.vector("actual_TCP_pose")[rows], sweep.start, sweep.axis, rotation)
    f = sweep.multisine.frequencies
    h = measured_response(log.time[rows], command, actual, f)
    ha = assumed_response(f, lookahead_s, gain, 1.0 / rate_hz)
    return AxisResult(axis_name(sweep), f, h, ha, fit_extra_response(f, h, ha))


def analyse_skew(logs: list[LogLike], payload: InertialParams) -> SkewFit:
    """The skew from every log's ``actual_TCP_force`` against the payload's reaction (controller payload 0)."""
    return fit_wrench_skew([skew_segment(log.time, log.vector("actual_TCP_pose"), log.vector("actual_TCP_force"),
                                         payload) for log in logs])


def servo_response_section(results: list[AxisResult], skew: SkewFit | None, lookahead_s: float, gain: float,
                           rate_hz: float, provenance: dict[str, Any]) -> dict[str, Any]:
    """The ``servo_response:`` mapping (plain YAML): per axis, the worst axis as the summary, the skew."""
    period = 1.0 / rate_hz
    axes = {r.axis: axis_summary(r.fit, lookahead_s, gain, period) for r in results}
    worst = max(results, key=lambda r: r.fit.delay_s + r.fit.time_constant_s)
    out: dict[str, Any] = {
        "model": "controller's servo model (lookahead, gain; docs/how-it-works/simulator.md) × exp(−s·extra_delay) / "
                 "(1 + s·lag_time_constant); summary = the worst axis",
        "extra_delay_s": round(worst.fit.delay_s, 6),
        "extra_delay_std_s": round(worst.fit.delay_std_s, 6),
        "lag_time_constant_s": round(worst.fit.time_constant_s, 6),
        "lag_time_constant_std_s": round(worst.fit.time_constant_std_s, 6),
        "worst_axis": worst.axis,
    }
    if skew is not None:
        out["wrench_skew_s"] = round(skew.skew_s, 7)
        out["wrench_skew_std_s"] = round(skew.skew_std_s, 7)
    out.update(lookahead_s=lookahead_s, gain=gain, rate_hz=rate_hz, axes=axes, provenance=provenance)
    return out


def bode_figure(results: list[AxisResult], lookahead_s: float, gain: float, rate_hz: float, path: Path) -> Path:
    """Gain (dB) and phase (°) per axis: measured lines, the controller's model, the fitted response. Writes PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_g, ax_p) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    grid = np.geomspace(0.1, 30.0, 400)
    model = assumed_response(grid, lookahead_s, gain, 1.0 / rate_hz)
    ax_g.semilogx(grid, 20 * np.log10(np.abs(model)), color="black", lw=1.2, label="controller's model")
    ax_p.semilogx(grid, np.degrees(np.unwrap(np.angle(model))), color="black", lw=1.2)
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
    for r, c in zip(results, colors):
        fitted = model * extra_response(grid, r.fit.delay_s, r.fit.time_constant_s)
        ax_g.semilogx(r.frequencies_hz, 20 * np.log10(np.abs(r.measured)), "o", color=c, ms=4,
                      label=f"{r.axis} measured")
        ax_g.semilogx(grid, 20 * np.log10(np.abs(fitted)), "--", color=c, lw=1.0)
        ax_p.semilogx(r.frequencies_hz, np.degrees(np.unwrap(np.angle(r.measured))), "o", color=c, ms=4)
        ax_p.semilogx(grid, np.degrees(np.unwrap(np.angle(fitted))), "--", color=c, lw=1.0,
                      label=f"{r.axis} fit: +{r.fit.delay_s * 1e3:.1f} ms, τ {r.fit.time_constant_s * 1e3:.1f} ms")
    ax_g.axhline(-3.0, color="grey", lw=0.6, ls=":")
    ax_g.set_ylabel("gain (dB)")
    ax_p.set_ylabel("phase (°)")
    ax_p.set_xlabel("frequency (Hz)")
    ax_g.set_title(f"servoL command → actual pose (lookahead {lookahead_s:g} s, gain {gain:g}, {rate_hz:g} Hz)")
    ax_g.legend(fontsize=7, ncol=2)
    ax_p.legend(fontsize=7)
    for ax in (ax_g, ax_p):
        ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def format_results(results: list[AxisResult], skew: SkewFit | None) -> list[str]:
    """One line per axis and one for the skew, for the terminal."""
    lines = []
    for r in results:
        bw = r.fit.lag_bandwidth_hz
        lag = f"lag {r.fit.time_constant_s * 1e3:.2f} ± {r.fit.time_constant_std_s * 1e3:.2f} ms" + \
            (f" ({bw:.2f} Hz)" if bw is not None else " (none resolved)")
        lines.append(f"  {r.axis:>2}: extra delay {r.fit.delay_s * 1e3:+.2f} ± {r.fit.delay_std_s * 1e3:.2f} ms, {lag}")
    if skew is not None:
        lines.append(f"  wrench–motion skew {skew.skew_s * 1e3:+.3f} ± {skew.skew_std_s * 1e3:.3f} ms "
                     f"({skew.samples} samples)")
    return lines

