"""The validation figures (paper Figs. 3–10) as PNG files, drawn with matplotlib's Agg backend.

Each ``fig_*`` function takes the log (:class:`control.logs.LogData`) and the
:class:`control.analysis.validation.ValidationResult`, writes one PNG and returns its path, or returns ``None`` when the log
lacks what the figure needs (the report then says so). Plots are in mm, mm/s, N, N·m, degrees and seconds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from control.analysis.validation import AXES, ValidationResult  # noqa: E402
from control.logs import LogLike, optional_vector  # noqa: E402
from trajectories.frames import rotvec_to_matrix, world_to_tcp  # noqa: E402

ROBOT = dict(color="black", lw=1.4, label="robot (measured)")
MODEL = dict(color="tab:orange", lw=1.2, label="controller model (logged)")
REPLICA = dict(color="tab:blue", lw=1.0, ls="--", label="replica (Sim. A)")
SIM_B = dict(color="tab:green", lw=1.4, ls="--", label="rigid body (Sim. B)")
EQ17 = dict(color="tab:red", lw=1.2, ls=":", label="analytic (Eq. 17)")
DPI = 110


def _legend(ax: Any, **kw: Any) -> None:
    """A legend only when something is labelled."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _mark_coasts(ax: Any, result: ValidationResult, t0: float, label: bool = False) -> None:
    """Shade the coasts and draw a dashed line at each coast entry."""
    for i, c in enumerate(result.coasts):
        start = c.start_s - t0
        ax.axvspan(start, start + c.duration_s, color="tab:green", alpha=0.06, lw=0)
        ax.axvline(start, color="tab:green", ls="--", lw=0.9, label="coast entry" if label and i == 0 else None)


def _rot_rows(poses: NDArray[np.float64]) -> list[NDArray[np.float64] | None]:
    return [rotvec_to_matrix(p[3:]) if np.all(np.isfinite(p[3:])) else None for p in poses]


def _to_tcp(rots: list[NDArray[np.float64] | None], vectors: NDArray[np.float64]) -> NDArray[np.float64]:
    """``x_T(t) = R(t)ᵀ x_W(t)`` row by row (NaN where the orientation is unknown)."""
    out = np.full_like(vectors, np.nan)
    for i, r in enumerate(rots):
        if r is not None:
            out[i] = world_to_tcp(r, vectors[i])
    return out


# ------------------------------------------------------------------------------------------ Fig. 3


def fig_coast_speed(log: LogLike, result: ValidationResult, path: Path) -> Path | None:
    """Fig. 3: per coast, speed decay (robot, Sim. B, Eq. 17) and the per-axis velocity (robot vs Sim. B)."""
    coasts = result.coasts[:6]
    if not coasts:
        return None
    fig, axes = plt.subplots(len(coasts), 4, figsize=(16, 3.4 * len(coasts) + 0.6), squeeze=False)
    for row, c in zip(axes, coasts):
        t = c.t_s
        ax = row[0]
        ax.plot(t, c.robot_speed * 1e3, **ROBOT)
        ax.plot(t, c.sim_b_speed * 1e3, **SIM_B)
        ax.plot(t, c.eq17_speed * 1e3, **EQ17)
        ax.set_title(f"Coast {c.index}: speed ‖v‖  (push axis {c.axis}, v0 = {c.v0_mm_s:.1f} mm/s)\n"
                     f"RMS error {c.speed_rms_mm_s:.2f} mm/s, correlation {c.correlation:.4f}", fontsize=10)
        ax.set_ylabel("speed (mm/s)")
        _legend(ax, fontsize=8)
        for j in range(3):
            ax = row[j + 1]
            ax.plot(t, c.robot_velocity[:, j] * 1e3, **ROBOT)
            ax.plot(t, c.sim_b_velocity[:, j] * 1e3, **SIM_B)
            ax.axhline(0.0, color="grey", lw=0.5)
            ax.set_title(f"Coast {c.index}: velocity v_{AXES[j]} (world)", fontsize=10)
            ax.set_ylabel(f"v_{AXES[j]} (mm/s)")
        for ax in row:
            ax.set_xlabel("time since coast entry (s)")
            ax.grid(alpha=0.3)
    fig.suptitle("Coast-phase speed decay: measured robot vs rigid-body simulation B and the closed form (Eq. 17)")
    fig.tight_layout()
    return _save(fig, path)


# ------------------------------------------------------------------------------------------ Figs. 4–5


def fig_timeline(log: LogLike, result: ValidationResult, path: Path, frame: str = "world") -> Path | None:
    """Figs. 4–5: position, velocity and force per axis over the whole log, world frame or TCP frame.

    In the TCP frame every world vector is projected onto the instantaneous robot TCP basis, ``x_T = R(t)ᵀ x_W``
    (positions as the displacement from the start, ``R(t)ᵀ (p(t) − p(0))``).
    """
    actual = optional_vector(log, "actual_TCP_pose", 6)
    if actual is None:
        return None
    t = log.time
    model = optional_vector(log, "model_pose", 6)
    speed = optional_vector(log, "actual_TCP_speed", 6)
    v_robot = speed[:, :3] if speed is not None else np.gradient(actual[:, :3], log.time, axis=0)
    v_model = optional_vector(log, "model_velocity", 3)
    raw = optional_vector(log, "wrench_unbiased", 6)
    raw_label = "raw, bias-corrected"
    if raw is None:
        raw, raw_label = optional_vector(log, "actual_TCP_force", 6), "raw (actual_TCP_force)"
    filt = optional_vector(log, "wrench_filtered", 6)
    replica = result.replica.poses if result.replica is not None else None
    p0 = actual[0, :3]
    series: dict[str, NDArray[np.float64] | None] = {
        "p_robot": actual[:, :3] - p0, "p_model": None if model is None else model[:, :3] - p0,
        "p_replica": None if replica is None else replica[:, :3] - p0,
        "v_robot": v_robot, "v_model": v_model,
        "f_raw": None if raw is None else raw[:, :3], "f_filt": None if filt is None else filt[:, :3],
    }
    labels = AXES
    if frame == "tcp":
        rots = _rot_rows(actual)
        series = {k: None if v is None else _to_tcp(rots, v) for k, v in series.items()}
        labels = ("x_T", "y_T", "z_T")
    dominant = result.coasts[0].axis if result.coasts and frame == "world" else None
    fig, axes = plt.subplots(3, 3, figsize=(16, 10), sharex=True)
    for j in range(3):
        ax_p, ax_v, ax_f = axes[j]
        ax_p.plot(t, series["p_robot"][:, j] * 1e3, **ROBOT)  # type: ignore[index]
        if series["p_model"] is not None:
            ax_p.plot(t, series["p_model"][:, j] * 1e3, **MODEL)
        if series["p_replica"] is not None:
            ax_p.plot(t, series["p_replica"][:, j] * 1e3, **REPLICA)
        ax_v.plot(t, series["v_robot"][:, j] * 1e3, **ROBOT)  # type: ignore[index]
        if series["v_model"] is not None:
            ax_v.plot(t, series["v_model"][:, j] * 1e3, **MODEL)
        if series["f_raw"] is not None:
            ax_f.plot(t, series["f_raw"][:, j], color="0.6", lw=0.7, label=raw_label)
        if series["f_filt"] is not None:
            ax_f.plot(t, series["f_filt"][:, j], color="tab:purple", lw=1.3, label="filtered (controller input)")
        star = " (push axis)" if dominant == AXES[j] else ""
        ax_p.set_ylabel(f"{labels[j]} displacement (mm)")
        ax_v.set_ylabel(f"v_{labels[j]} (mm/s)")
        ax_f.set_ylabel(f"F_{labels[j]} (N)")
        ax_p.set_title(f"Position {labels[j]}{star}", fontsize=10)
        ax_v.set_title(f"Velocity {labels[j]}{star}", fontsize=10)
        ax_f.set_title(f"Force {labels[j]}{star}", fontsize=10)
        for ax in axes[j]:
            _mark_coasts(ax, result, 0.0, label=(j == 0))
            ax.grid(alpha=0.3)
    for ax in axes[0]:
        _legend(ax, fontsize=8, loc="best")
    for ax in axes[2]:
        ax.set_xlabel("controller time (s), as in the log")
    name = "world frame {W}" if frame == "world" else "TCP frame {T} (projected on the robot's instantaneous TCP axes)"
    fig.suptitle(f"Experiment timeline in the {name}: position, velocity, force")
    fig.tight_layout()
    return _save(fig, path)


# ------------------------------------------------------------------------------------------ Fig. 6


def fig_residuals(log: LogLike, result: ValidationResult, path: Path) -> Path | None:
    """Fig. 6: bias-corrected force and torque during each coast, per axis and magnitude, with the deadbands."""
    coasts = [c for c in result.coasts if c.residual_wrench is not None][:6]
    if not coasts:
        return None
    p = result.params
    fig, axes = plt.subplots(2, len(coasts), figsize=(6.5 * len(coasts) + 1, 7.5), squeeze=False)
    for k, c in enumerate(coasts):
        w = c.residual_wrench  # type: ignore[assignment]
        for row, (sl, unit, db, name) in enumerate(((slice(0, 3), "N", p.force_deadband, "force"),
                                                     (slice(3, 6), "N·m", p.torque_deadband, "torque"))):
            ax = axes[row][k]
            comp = w[:, sl]
            sym = "F" if row == 0 else "τ"
            for j in range(3):
                ax.plot(c.t_s, comp[:, j], lw=0.8, label=f"{sym}_{AXES[j]}")
            ax.plot(c.t_s, np.linalg.norm(comp, axis=1), color="black", lw=1.3, label=f"‖{sym}‖")
            ax.axhline(db, color="tab:red", ls="--", lw=0.9, label=f"deadband ±{db:g} {unit}")
            ax.axhline(-db, color="tab:red", ls="--", lw=0.9)
            mean = c.residual_force_n if row == 0 else c.residual_torque_nm
            ax.set_title(f"Coast {c.index}: residual {name}, mean ‖{sym}‖ = {mean:.3f} {unit}", fontsize=10)
            ax.set_ylabel(f"{name} ({unit})")
            ax.set_xlabel("time since coast entry (s)")
            ax.grid(alpha=0.3)
            _legend(ax, fontsize=8, ncol=3)
    fig.suptitle("Residual sensor wrench during coasts (bias-corrected, world axes, torque about the TCP)")
    fig.tight_layout()
    return _save(fig, path)


# ------------------------------------------------------------------------------------------ Figs. 7–8


def fig_rotation(log: LogLike, result: ValidationResult, path: Path) -> Path | None:
    """Fig. 7: rotation since the start about each world axis, robot vs controller model, and the absolute error."""
    rot = result.rotation
    if rot is None:
        return None
    t = log.time
    fig, axes = plt.subplots(3, 2, figsize=(14, 9), sharex=True)
    for j in range(3):
        ax, ax_e = axes[j]
        ax.plot(t, rot.robot_deg[:, j], **ROBOT)
        ax.plot(t, rot.model_deg[:, j], **MODEL)
        ax.set_ylabel(f"R_{AXES[j]} (°)")
        ax.set_title(f"Rotation about world {AXES[j]} since the start", fontsize=10)
        ax_e.plot(t, rot.error_deg[:, j], color="tab:red", lw=1.2, label=f"|robot − model|, RMS {rot.rms_deg[j]:.3f}°")
        ax_e.set_ylabel(f"|ΔR_{AXES[j]}| (°)")
        ax_e.set_title(f"Absolute rotation error about {AXES[j]}", fontsize=10)
        for a in (ax, ax_e):
            _mark_coasts(a, result, 0.0, label=(j == 0))
            a.grid(alpha=0.3)
            _legend(a, fontsize=8)
    for a in axes[2]:
        a.set_xlabel("controller time (s), as in the log")
    fig.suptitle(f"Per-axis rotation: robot vs controller model (total RMS error {rot.total_rms_deg:.3f}°)")
    fig.tight_layout()
    return _save(fig, path)


def fig_rotation_conventions(log: LogLike, result: ValidationResult, path: Path) -> Path | None:
    """The two rotation errors of one run (control.analysis.paper_convention): per world axis, the paper-convention
    curves (UR rotation-vector change of the robot, integrated model ω) and their error; below, the geodesic angle."""
    conv = None if result.rotation is None else result.rotation.conventions
    if conv is None:
        return None
    t = log.time
    fig, axes = plt.subplots(4, 1, figsize=(12, 11), sharex=True)
    for j in range(3):
        ax = axes[j]
        ax.plot(t, conv.paper_robot_deg[:, j], color="black", lw=1.4, label=f"robot: r_{AXES[j]}(t) − r_{AXES[j]}(0)")
        ax.plot(t, conv.paper_model_deg[:, j], color="tab:orange", lw=1.2, label=f"model: ∫ω_{AXES[j]} dt")
        ax.plot(t, conv.paper_error_deg[:, j], color="tab:red", lw=1.0, ls=":",
                label=f"|robot − model|, RMS {conv.paper_rms_deg[j]:.3f}°")
        ax.set_ylabel(f"about {AXES[j]} (°)")
        ax.set_title(f"Paper convention, world {AXES[j]}: rotation-vector component change vs integrated model ω",
                     fontsize=10)
    axes[3].plot(t, conv.geodesic_deg, color="tab:purple", lw=1.3,
                 label=f"angle of ΔR_robot·ΔR_modelᵀ, RMS {conv.geodesic_rms_deg:.3f}°")
    axes[3].set_ylabel("geodesic (°)")
    axes[3].set_title("Geodesic robot-vs-model rotation error since the start", fontsize=10)
    axes[3].set_xlabel("controller time (s), as in the log")
    for k, a in enumerate(axes):
        _mark_coasts(a, result, 0.0, label=(k == 0))
        a.grid(alpha=0.3)
        _legend(a, fontsize=8)
    fig.suptitle(f"Rotation error, two conventions: paper total RMS {conv.paper_total_rms_deg:.3f}°, "
                 f"geodesic RMS {conv.geodesic_rms_deg:.3f}°")
    fig.tight_layout()
    return _save(fig, path)


def fig_angular_velocity(log: LogLike, result: ValidationResult, path: Path) -> Path | None:
    """Fig. 8: angular velocity per world axis, robot (differentiated, 200 ms moving average) vs controller model."""
    rot = result.rotation
    if rot is None:
        return None
    t = log.time
    fig, axes = plt.subplots(3, 1, figsize=(12, 9), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(t, rot.robot_omega_deg_s[:, j], color="black", lw=1.3,
                label="robot: d/dt of orientation, 200 ms moving average")
        if rot.model_omega_deg_s is not None:
            extra = f", RMS difference {rot.omega_rms_deg_s[j]:.3f} °/s" if rot.omega_rms_deg_s is not None else ""
            ax.plot(t, rot.model_omega_deg_s[:, j], color="tab:orange", lw=1.2, label=f"controller model{extra}")
        ax.set_ylabel(f"ω_{AXES[j]} (°/s)")
        ax.set_title(f"Angular velocity about world {AXES[j]}", fontsize=10)
        _mark_coasts(ax, result, 0.0, label=(j == 0))
        ax.grid(alpha=0.3)
        _legend(ax, fontsize=8)
    axes[-1].set_xlabel("controller time (s), as in the log")
    fig.suptitle("Per-axis angular velocity: robot vs controller model")
    fig.tight_layout()
    return _save(fig, path)


# ------------------------------------------------------------------------------------------ Fig. 9


_CUBE_FACES = (  # vertex indices (4·ix + 2·iy + iz) of the unit cube's faces: +x, −x, +y, −y, +z, −z
    (4, 6, 7, 5), (0, 1, 3, 2), (2, 3, 7, 6), (0, 4, 5, 1), (1, 5, 7, 3), (0, 2, 6, 4))
_CUBE_VERTS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])


def _cube(center: NDArray[np.float64], rotation: NDArray[np.float64], size: float) -> list[NDArray[np.float64]]:
    verts = center + (size * _CUBE_VERTS) @ rotation.T
    return [verts[list(f)] for f in _CUBE_FACES]


def fig_trajectory(log: LogLike, result: ValidationResult, path: Path, interval_s: float = 1.5) -> Path | None:
    """Fig. 9: 3D trajectory and its XY, XZ, YZ projections, coloured by speed, with oriented cubes every 1.5 s.

    The cube's orange face is the body +x face (``{T}`` x axis), so the cubes show how the mock-up turned.
    """
    actual = optional_vector(log, "actual_TCP_pose", 6)
    if actual is None:
        return None
    ok = np.all(np.isfinite(actual), axis=1)
    if ok.sum() < 2:
        return None
    t = log.time[ok]
    pose = actual[ok]
    pos = pose[:, :3] * 1e3
    speed_v = optional_vector(log, "actual_TCP_speed", 6)
    sp = (np.linalg.norm(speed_v[ok, :3], axis=1) if speed_v is not None
          else np.linalg.norm(np.gradient(pose[:, :3], t, axis=0), axis=1)) * 1e3
    extent = float(np.max(np.ptp(pos, axis=0)))
    size = max(0.07 * extent, 10.0)
    picks = [int(np.searchsorted(t, t[0] + k * interval_s)) for k in range(int((t[-1] - t[0]) / interval_s) + 1)]
    picks = sorted({min(i, len(t) - 1) for i in picks})
    norm = plt.Normalize(float(np.nanmin(sp)), float(np.nanmax(sp)) if np.nanmax(sp) > np.nanmin(sp) else float(np.nanmin(sp)) + 1.0)
    cmap = plt.get_cmap("plasma")
    face_colors = ["tab:orange"] + ["lightsteelblue"] * 5

    fig = plt.figure(figsize=(14, 12))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    seg3 = np.stack([pos[:-1], pos[1:]], axis=1)
    lc3 = Line3DCollection(seg3, cmap=cmap, norm=norm, lw=2.0)
    lc3.set_array(0.5 * (sp[:-1] + sp[1:]))
    ax3.add_collection3d(lc3)
    for i in picks:
        rm = rotvec_to_matrix(pose[i, 3:])
        faces = _cube(pos[i], rm, size)
        ax3.add_collection3d(Poly3DCollection(faces, facecolors=face_colors, edgecolors="0.3", linewidths=0.5, alpha=0.8))
        tip = pos[i] + 1.2 * size * rm[:, 0]
        ax3.plot(*np.stack([pos[i], tip], axis=1), color="tab:red", lw=1.5)
    mid = 0.5 * (pos.min(axis=0) + pos.max(axis=0))
    half = 0.5 * extent + size
    for setter, m in zip((ax3.set_xlim, ax3.set_ylim, ax3.set_zlim), mid):
        setter(m - half, m + half)
    ax3.set_xlabel("X (mm)")
    ax3.set_ylabel("Y (mm)")
    ax3.set_zlabel("Z (mm)")
    ax3.set_title("3D view", fontsize=10)

    for k, (a, b) in enumerate(((0, 1), (0, 2), (1, 2))):
        ax = fig.add_subplot(2, 2, k + 2)
        seg = np.stack([pos[:-1][:, [a, b]], pos[1:][:, [a, b]]], axis=1)
        lc = LineCollection(seg, cmap=cmap, norm=norm, lw=2.0)
        lc.set_array(0.5 * (sp[:-1] + sp[1:]))
        ax.add_collection(lc)
        depth_axis = 3 - a - b  # the axis the view looks along
        # Viewer on the side that makes (a, b, viewer) right-handed: +Z for X–Y, −Y for X–Z, +X for Y–Z.
        toward_viewer = 1.0 if (a, b) in ((0, 1), (1, 2)) else -1.0
        for i in picks:
            rm = rotvec_to_matrix(pose[i, 3:])
            faces = _cube(pos[i], rm, size)
            order = np.argsort([toward_viewer * f[:, depth_axis].mean() for f in faces])  # painter's: far faces first
            for fi in order:
                poly = faces[fi][:, [a, b]]
                ax.fill(poly[:, 0], poly[:, 1], facecolor=face_colors[fi], edgecolor="0.3", lw=0.5, alpha=0.85)
            tip = pos[i] + 1.2 * size * rm[:, 0]
            ax.plot([pos[i][a], tip[a]], [pos[i][b], tip[b]], color="tab:red", lw=1.5)
        ax.set_xlim(mid[a] - half, mid[a] + half)
        ax.set_ylim(mid[b] - half, mid[b] + half)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{AXES[a]} (mm)")
        ax.set_ylabel(f"{AXES[b]} (mm)")
        ax.set_title(f"{AXES[a]}–{AXES[b]} projection", fontsize=10)
        ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.07, right=0.97, top=0.92, bottom=0.13, wspace=0.3, hspace=0.25)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    cax = fig.add_axes((0.25, 0.05, 0.5, 0.018))
    fig.colorbar(sm, cax=cax, orientation="horizontal", label="TCP speed (mm/s)")
    fig.suptitle(f"Mock-up trajectory (TCP, world frame): line coloured by speed, cubes every {interval_s:g} s,\n"
                 "orange face and red arrow = body +x axis")
    return _save(fig, path)


# ------------------------------------------------------------------------------------------ Fig. 10


def fig_tracking(log: LogLike, result: ValidationResult, path: Path) -> Path | None:
    """Fig. 10: servo tracking error per world axis over time, position (mm) and rotation (°)."""
    trk = result.tracking
    if trk is None:
        return None
    t = log.time
    fig, axes = plt.subplots(2, 1, figsize=(12, 8), sharex=True)
    for j in range(3):
        axes[0].plot(t, trk.pos_error_mm[:, j], lw=0.9, label=f"Δ{AXES[j]}")
        axes[1].plot(t, trk.rot_error_deg[:, j], lw=0.9, label=f"ΔR_{AXES[j]}")
    axes[0].plot(t, np.linalg.norm(trk.pos_error_mm, axis=1), color="black", lw=1.2, label="‖Δp‖")
    axes[1].plot(t, np.linalg.norm(trk.rot_error_deg, axis=1), color="black", lw=1.2, label="‖Δθ‖")
    axes[0].set_ylabel("position error (mm)")
    axes[1].set_ylabel("rotation error (°)")
    axes[0].set_title(f"Position: commanded − actual, RMS {trk.pos_rms_mm:.3f} mm, peak {trk.pos_peak_mm:.3f} mm", fontsize=10)
    axes[1].set_title(f"Rotation: log(R_cmd·R_actᵀ), RMS {trk.rot_rms_deg:.4f}°, peak {trk.rot_peak_deg:.4f}°", fontsize=10)
    for ax in axes:
        _mark_coasts(ax, result, 0.0, label=(ax is axes[0]))
        ax.grid(alpha=0.3)
        _legend(ax, fontsize=8, ncol=5)
    axes[1].set_xlabel("controller time (s), as in the log")
    fig.suptitle(f"Servo tracking error ({trk.source} vs actual_TCP_pose, world axes)")
    fig.tight_layout()
    return _save(fig, path)


FIGURES = (
    ("fig03_coast_speed.png", "Coast-phase speed decay and per-axis velocity (Fig. 3)", fig_coast_speed, {}),
    ("fig04_timeline_world.png", "Timeline in the world frame (Fig. 4)", fig_timeline, {"frame": "world"}),
    ("fig05_timeline_tcp.png", "Timeline in the TCP frame (Fig. 5)", fig_timeline, {"frame": "tcp"}),
    ("fig06_residuals.png", "Residual force and torque during coasts (Fig. 6)", fig_residuals, {}),
    ("fig07_rotation.png", "Per-axis rotation with error (Fig. 7)", fig_rotation, {}),
    ("fig07b_rotation_conventions.png", "Rotation error in both conventions, geodesic and paper's per-axis",
     fig_rotation_conventions, {}),
    ("fig08_angular_velocity.png", "Angular velocity (Fig. 8)", fig_angular_velocity, {}),
    ("fig09_trajectory.png", "Four-view trajectory with oriented cubes (Fig. 9)", fig_trajectory, {}),
    ("fig10_tracking.png", "Servo tracking error (Fig. 10)", fig_tracking, {}),
)
"""``(file name, caption, function, keyword arguments)`` of every figure in the report, in order."""


def render_all(log: LogLike, result: ValidationResult, out_dir: Path) -> list[tuple[str, str, Path | None]]:
    """Draw every figure into ``out_dir``; ``(file name, caption, path or None when not drawable)`` per figure."""
    out: list[tuple[str, str, Path | None]] = []
    for name, caption, func, kw in FIGURES:
        out.append((name, caption, func(log, result, out_dir / name, **kw)))
    return out
