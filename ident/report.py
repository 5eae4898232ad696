"""``ident fit --report DIR``: measured vs predicted wrench per channel, residuals, parameters with 95 % intervals,
and a short markdown summary. Plots use mm and g where they read better; everything else stays SI."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ident.covariance import autocorrelation
from ident.fit import RESIDUAL_FIGURE, FitResult, validation_figure
from ident.validation import HeldOutScore
from ident.regressor import CHANNELS, N_PARAMS, wrench_regressor

MAX_POINTS = 4000
ACF_SECONDS = 1.0
"""Lags shown in the residual autocorrelation panels (s)."""


def residual_figure(out: Path, result: FitResult) -> None:
    """``residual_diagnostics.png``: per channel the unfiltered residual in ``{T}`` over time (logs one after the
    other) and its autocorrelation up to :data:`ACF_SECONDS`, with the white-noise 95 % band ``±1.96/√n``; a
    channel flagged for structure the model lacks is titled so."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(6, 2, figsize=(12, 12), gridspec_kw={"width_ratios": [3, 1]})
    diags = {d.channel: d for d in result.diagnostics}
    offset = 0.0
    for log, e in zip(result.logs, result.residuals):
        if log.motion is None or log.valid is None or len(e) == 0:
            continue
        t = log.motion.time[log.valid] - log.motion.time[0] + offset
        step = max(1, len(t) // MAX_POINTS)
        lags = max(1, min(len(e) - 1, int(ACF_SECONDS * log.rate_hz)))
        for j in range(6):
            axes[j, 0].plot(t[::step], e[::step, j], lw=0.4, label=log.path.name)
            axes[j, 1].plot(np.arange(lags + 1) / log.rate_hz, autocorrelation(e[:, j], lags), lw=0.8)
        offset = float(t[-1]) + 1.0
    n = max(sum(len(e) for e in result.residuals), 1)
    for j, name in enumerate(CHANNELS):
        d = diags.get(name)
        unit = "N" if j < 3 else "N·m"
        axes[j, 0].set_ylabel(f"{name} ({unit})")
        title = f"{name}: RMS {d.rms:.3g} {unit}, white floor {d.white_floor:.3g}, ρ₁ {d.lag1:+.2f}" if d else name
        if d is not None and d.misfit:
            title += f" — STRUCTURE THE MODEL LACKS ({d.structure_rms:.3g} {unit}, like '{d.likely}')"
        axes[j, 0].set_title(title, fontsize=8, color="red" if d is not None and d.misfit else "black")
        axes[j, 1].axhline(1.96 / np.sqrt(n), color="grey", lw=0.6, ls="--")
        axes[j, 1].axhline(-1.96 / np.sqrt(n), color="grey", lw=0.6, ls="--")
        axes[j, 1].set_ylim(-0.3, 1.05)
    axes[0, 0].legend(fontsize=6, loc="upper right")
    axes[-1, 0].set_xlabel("time (s), logs one after the other")
    axes[-1, 1].set_xlabel("lag (s)")
    axes[0, 1].set_title("autocorrelation", fontsize=8)
    fig.suptitle("residuals of the unfiltered wrench against the fit, sensor frame {T}")
    fig.tight_layout()
    fig.savefig(out / RESIDUAL_FIGURE, dpi=90)
    plt.close(fig)


def _theta(result: FitResult, log: object = None) -> np.ndarray:
    """The fitted parameters with the bias of ``log`` when each log has its own (``--bias per-log``)."""
    bias = getattr(log, "bias", None)
    bias = result.bias if bias is None else bias
    return np.concatenate([result.params.to_vector(), np.nan_to_num(bias)])[:N_PARAMS]


def held_out_figure(out: Path, score: HeldOutScore) -> None:
    """``validation_<log>.png``: per channel the held-out log's measured (filtered) wrench against the prediction
    from the fit, ``{T}`` axes, with the identity line, NRMSE and R²; and both over time."""
    import matplotlib.pyplot as plt

    if score.measured is None:
        return
    step = max(1, len(score.measured) // MAX_POINTS)
    meas, pred, t = score.measured[::step], score.predicted[::step], score.time[::step]
    fig, axes = plt.subplots(4, 3, figsize=(12, 11), gridspec_kw={"height_ratios": [3, 1.3, 3, 1.3]})
    for j, name in enumerate(CHANNELS):
        unit = "N" if j < 3 else "N·m"
        row, col = 2 * (j // 3), j % 3
        ax = axes[row, col]
        ax.plot(pred[:, j], meas[:, j], ".", ms=1.5, alpha=0.5)
        lo, hi = float(min(pred[:, j].min(), meas[:, j].min())), float(max(pred[:, j].max(), meas[:, j].max()))
        ax.plot([lo, hi], [lo, hi], "k--", lw=0.7)
        bad = score.signal[j] and score.r2[j] < 0
        ax.set_title(f"{name}: NRMSE {score.nrmse[j]:.3f}, R² {score.r2[j]:.3f}"
                     + ("" if score.signal[j] else " (no signal)") + (" — WORSE THAN A CONSTANT" if bad else ""),
                     fontsize=8, color="red" if bad else "black")
        ax.set_xlabel(f"predicted ({unit})", fontsize=8)
        ax.set_ylabel(f"measured ({unit})", fontsize=8)
        axt = axes[row + 1, col]
        axt.plot(t, meas[:, j], lw=0.6, label="measured")
        axt.plot(t, pred[:, j], lw=0.6, ls="--", label="predicted")
        axt.set_xlabel("time (s)", fontsize=8)
    axes[1, 0].legend(fontsize=7)
    fig.suptitle(f"held out {score.name}: predicted from the fit (its own bias) vs measured, sensor frame {{T}}")
    fig.tight_layout()
    fig.savefig(out / validation_figure(Path(score.name)), dpi=90)
    plt.close(fig)


def write_report(directory: str | Path, result: FitResult) -> Path:
    """Write ``wrench_<log>.png``, ``residuals.png``, ``parameters.png`` and ``summary.md``; returns the summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    rms_rows = []
    fig_r, axes_r = plt.subplots(6, 1, figsize=(10, 11), sharex=False)
    for log in result.logs:
        m = log.motion
        if m is None or log.valid is None:
            continue
        idx = np.flatnonzero(log.valid)
        step = max(1, len(idx) // MAX_POINTS)
        k = idx[::step]
        pred = np.einsum("nkp,p->nk", wrench_regressor(m.rotation[k], m.accel[k], m.omega[k], m.alpha[k]),
                         _theta(result, log))
        meas = log.wrench_filtered[k]
        t = m.time[k] - m.time[0]
        fig, axes = plt.subplots(6, 1, figsize=(10, 11), sharex=True)
        for j in range(6):
            axes[j].plot(t, meas[:, j], lw=0.8, label="measured (filtered)")
            axes[j].plot(t, pred[:, j], lw=0.8, ls="--", label="predicted")
            axes[j].set_ylabel(CHANNELS[j] + (" (N)" if j < 3 else " (N·m)"))
            axes_r[j].plot(t, meas[:, j] - pred[:, j], lw=0.5, label=log.path.name)
            axes_r[j].set_ylabel(CHANNELS[j])
        axes[0].legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("time (s)")
        fig.suptitle(f"{log.path.name}: measured vs predicted wrench (world axes, about the TCP)")
        fig.tight_layout()
        fig.savefig(out / f"wrench_{log.path.stem}.png", dpi=90)
        plt.close(fig)
        rms_rows.append((log.path.name, np.sqrt(np.mean((meas - pred) ** 2, axis=0))))
    axes_r[0].legend(fontsize=7, loc="upper right")
    axes_r[-1].set_xlabel("time (s)")
    fig_r.suptitle("residuals: filtered measurement − prediction (N, N·m)")
    fig_r.tight_layout()
    fig_r.savefig(out / "residuals.png", dpi=90)
    plt.close(fig_r)
    if result.diagnostics:
        residual_figure(out, result)
    for score in result.validation:
        held_out_figure(out, score)

    p, u = result.params, result.uncertainty
    labels = ["m (kg)", "cx (mm)", "cy (mm)", "cz (mm)"]
    values = [p.mass, *(1000 * p.com)]
    errs = [u.mass_std, *(1000 * u.com_std)]
    if result.inertia_identified:
        for (i, j) in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)):
            labels.append(f"I{'xyz'[i]}{'xyz'[j]} (g·m²)")
            values.append(1000 * p.inertia[i, j])
            errs.append(1000 * u.inertia_std[i, j])
    fig, axes = plt.subplots(1, len(labels), figsize=(1.6 * len(labels), 3))
    for ax, lab, v, e in zip(np.atleast_1d(axes), labels, values, errs):
        e = float(e) if np.isfinite(e) else 0.0
        ax.errorbar([0], [v], yerr=[1.96 * e], fmt="o", capsize=6)
        ax.set_xticks([])
        ax.set_title(lab, fontsize=8)
        ax.ticklabel_format(useOffset=False, axis="y")
    fig.suptitle(f"parameters with 95 % intervals ({result.method})")
    fig.tight_layout()
    fig.savefig(out / "parameters.png", dpi=90)
    plt.close(fig)

    from ident.config_out import text_summary

    md = [f"# ident fit: {result.method}", "", "```", text_summary(result), "```", "",
          "| log | " + " | ".join(f"RMS {c}" for c in CHANNELS) + " |", "|---" * 7 + "|"]
    for name, rms in rms_rows:
        md.append(f"| {name} | " + " | ".join(f"{r:.3g}" for r in rms) + " |")
    md += ["", "Residual RMS of the filtered wrench (N, N·m).", "",
           "![parameters](parameters.png)", "", "![residuals](residuals.png)", ""]
    if result.diagnostics:
        md += [f"![residual diagnostics]({RESIDUAL_FIGURE})", ""] + [f"**{w}**" for w in result.warnings] + [""]
    md += [f"![{log.path.stem}](wrench_{log.path.stem}.png)" for log in result.logs if log.motion is not None]
    for score in result.validation:
        md += ["", f"Held out {score.name}" + (" (**predicted worse than a constant**)" if score.flagged else ""),
               "", f"![{score.name}]({validation_figure(Path(score.name))})"]
    summary = out / "summary.md"
    summary.write_text("\n".join(md) + "\n", encoding="utf-8")
    return summary
