"""Synthetic identification sweeps with a known payload, for tests and benchmarks.

The wrench comes from the project's forward model :func:`control.payload.sensor_wrench` (independent of the
regressor) along analytic motions: the paper's protocol (Eqs. 1 and 4) of sinusoidal translations along world
axes and sinusoidal rotations about world axes through the flange origin, composed as true rotations
``R(t) = R_world(θ(t))·R_0``. Noise is white (per channel, N and N·m), plus a constant bias in the sensor frame.

:func:`sweep_columns` is pure; :func:`write_sweep_log` writes a log in the ur_rtde column convention.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control.payload import PAPER_NOISE_STD, InertialParams, gravity_wrench, sensor_wrench
from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix

HOME_ROTATION = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""Flange orientation at the UR10e home pose (tool pointing down)."""
HOME_POSITION = np.array([-0.493, -0.174, 0.644])


@dataclass(frozen=True)
class SweepSpec:
    """One sweep: ``kind`` 'translation' (amplitude m) or 'rotation' (amplitude rad) along/about world ``axis``."""

    kind: str
    axis: int
    amplitude: float
    frequency_hz: float
    duration_s: float


def paper_protocol(cycles: int = 4, rotation_s: float = 12.0) -> list[SweepSpec]:
    """Section 2.2: X/Y translations 100 mm, Z 40 mm, at 0.5 Hz for ``cycles`` periods; rotations 12° at 0.5 Hz."""
    out = [SweepSpec("translation", i, a, 0.5, cycles / 0.5) for i, a in ((0, 0.1), (1, 0.1), (2, 0.04))]
    out += [SweepSpec("rotation", i, math.radians(12.0), 0.5, rotation_s) for i in range(3)]
    return out


def sweep_columns(spec: SweepSpec, params: InertialParams, rate_hz: float = 500.0,
                  noise_std: NDArray[np.float64] | None = PAPER_NOISE_STD,
                  bias_tcp: NDArray[np.float64] | None = None, rng: np.random.Generator | None = None,
                  controller_payload: tuple[float, NDArray[np.float64]] | None = None,
                  rotation0: NDArray[np.float64] = HOME_ROTATION, t0: float = 0.0) -> dict[str, NDArray[np.float64]]:
    """Log columns of one sweep: ``timestamp``, ``actual_TCP_pose``, ``actual_TCP_speed``, ``target_TCP_pose``,
    ``ft_raw_wrench`` and ``actual_TCP_force`` (raw minus the gravity of ``controller_payload = (m, c)``)."""
    rng = rng or np.random.default_rng(0)
    n = int(round(spec.duration_s * rate_hz))
    t = t0 + np.arange(n) / rate_hz
    w = 2.0 * math.pi * spec.frequency_hz
    s, c = np.sin(w * (t - t0)), np.cos(w * (t - t0))
    e = np.eye(3)[spec.axis]
    pose = np.zeros((n, 6))
    speed = np.zeros((n, 6))
    raw = np.zeros((n, 6))
    bias = np.zeros(6) if bias_tcp is None else np.asarray(bias_tcp, dtype=float)
    for k in range(n):
        if spec.kind == "translation":
            rot = rotation0
            pos = HOME_POSITION + e * spec.amplitude * s[k]
            vel = e * spec.amplitude * w * c[k]
            acc = -e * spec.amplitude * w * w * s[k]
            om = np.zeros(3)
            al = np.zeros(3)
        else:
            theta = spec.amplitude * s[k]
            rot = rotvec_to_matrix(e * theta) @ rotation0
            pos, vel, acc = HOME_POSITION, np.zeros(3), np.zeros(3)
            om = e * spec.amplitude * w * c[k]
            al = -e * spec.amplitude * w * w * s[k]
        pose[k, :3], pose[k, 3:] = pos, matrix_to_rotvec(rot)
        speed[k, :3], speed[k, 3:] = vel, om
        raw[k] = sensor_wrench(params, rot, acc, om, al) + np.concatenate([rot @ bias[:3], rot @ bias[3:]])
    if noise_std is not None:
        raw = raw + rng.normal(size=(n, 6)) * np.asarray(noise_std)[None, :]
    force = raw.copy()
    if controller_payload is not None:
        for k in range(n):
            force[k] -= gravity_wrench(controller_payload[0], controller_payload[1], rotvec_to_matrix(pose[k, 3:]))
    return {"timestamp": t, "actual_TCP_pose": pose, "actual_TCP_speed": speed, "target_TCP_pose": pose.copy(),
            "ft_raw_wrench": raw, "actual_TCP_force": force}


def write_columns_csv(path: str | Path, columns: dict[str, NDArray[np.float64]], names: list[str] | None = None) -> Path:
    """Write columns as a ur_rtde-style CSV (vectors as ``name_0 … name_5``), full precision."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    names = names or list(columns)
    header: list[str] = []
    blocks = []
    for name in names:
        arr = np.asarray(columns[name], dtype=float)
        if arr.ndim == 1:
            header.append(name)
            blocks.append(arr[:, None])
        else:
            header += [f"{name}_{i}" for i in range(arr.shape[1])]
            blocks.append(arr)
    data = np.hstack(blocks)
    np.savetxt(p, data, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    return p


def write_sweep_log(path: str | Path, columns: dict[str, NDArray[np.float64]], meta: dict[str, Any] | None = None,
                    names: list[str] | None = None) -> Path:
    """CSV plus (when ``meta`` is given) a ``NAME.meta.yaml`` sidecar."""
    from control.logs import meta_path, write_meta

    p = write_columns_csv(path, columns, names)
    if meta is not None:
        write_meta(meta_path(p), meta)
    return p


NOISE_KINDS = ("white", "ar1", "hardware")
"""Sensor noise of :func:`sensor_noise`: white; AR(1) 0.95 per sample (a ≈ 4 Hz low-pass at 500 Hz);
``hardware``: the ur10e_paper_hardware preset's noise as far as it is noise — a first-order 60 Hz low-pass of the
white noise plus a random-walk drift of 0.004 N/√s and 0.0002 N·m/√s (configs/scenarios/ur10e_paper_hardware.yaml)."""


def _ar1(n: int, rho: float, rng: np.random.Generator) -> NDArray[np.float64]:
    """Unit-variance stationary AR(1) series ``x_k = ρ x_{k−1} + √(1 − ρ²) ε_k``, ``(n, 6)``."""
    from scipy.signal import lfilter

    eps = rng.normal(size=(n, 6))
    eps[0] /= math.sqrt(1.0 - rho * rho)  # start in the stationary distribution
    return lfilter([math.sqrt(1.0 - rho * rho)], [1.0, -rho], eps, axis=0)


def sensor_noise(n: int, rate_hz: float, kind: str, rng: np.random.Generator,
                 std: NDArray[np.float64] = PAPER_NOISE_STD) -> NDArray[np.float64]:
    """``(n, 6)`` sensor noise (N, N·m, {T}) of one of :data:`NOISE_KINDS` with per-channel 1σ ``std``."""
    s = np.asarray(std, dtype=float)[None, :]
    if kind == "white":
        return rng.normal(size=(n, 6)) * s
    if kind == "ar1":
        return _ar1(n, 0.95, rng) * s
    if kind == "hardware":
        coloured = _ar1(n, math.exp(-2.0 * math.pi * 60.0 / rate_hz), rng) * s
        drift = np.cumsum(rng.normal(size=(n, 6)), axis=0) * math.sqrt(1.0 / rate_hz)
        return coloured + drift * np.array([0.004] * 3 + [0.0002] * 3)[None, :]
    raise ValueError(f"unknown noise kind {kind!r} (one of {', '.join(NOISE_KINDS)})")


MISFITS = ("delay", "base bias", "crosstalk", "gain", "drag")
"""Model misfits :func:`with_misfit` adds to a sweep's wrench (what the residual diagnostics must catch)."""
MISFIT_BASE_BIAS = np.array([0.8, -0.5, 1.0, 0.03, 0.02, -0.03])
"""'base bias': constant in base (world) axes, N and N·m: a typical sensor bias size."""


def joint_velocities(columns: dict[str, NDArray[np.float64]], q_seed: NDArray[np.float64] | None = None
                     ) -> NDArray[np.float64]:
    """Joint speeds (rad/s) of a sweep's flange poses: the UR10e's inverse kinematics from ``q_seed`` (default
    ``HOME_Q``), differentiated; independent of the TCP twist the residual diagnostics probe with."""
    from trajectories.ur10e import HOME_Q, UR10eModel

    model = UR10eModel()
    q = np.array(HOME_Q if q_seed is None else q_seed, dtype=float)
    qs = []
    for pose in columns["actual_TCP_pose"]:
        q = model.ik(pose, q)
        qs.append(q)
    return np.gradient(np.array(qs), columns["timestamp"], axis=0)


def with_misfit(columns: dict[str, NDArray[np.float64]], kind: str,
                qd: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """The sweep's ``ft_raw_wrench`` (world axes) with one misfit of :data:`MISFITS` the sensor model lacks:
    'delay' the wrench 10 ms late; 'base bias' :data:`MISFIT_BASE_BIAS`; 'crosstalk' 0.5 N per rad/s of joints 4
    and 5 into sensor Fy, Fz and 0.05 N·m per rad/s of joint 6 into sensor τx (``qd`` from :func:`joint_velocities`);
    'gain' sensor Fz 3 % high; 'drag' −3 N·s/m times the flange velocity (world)."""
    t, w = columns["timestamp"], np.array(columns["ft_raw_wrench"], dtype=float)
    if kind == "delay":
        return np.column_stack([np.interp(t - 0.010, t, w[:, j]) for j in range(6)])
    if kind == "base bias":
        return w + MISFIT_BASE_BIAS
    if kind == "drag":
        return w - np.hstack([3.0 * columns["actual_TCP_speed"][:, :3], np.zeros((len(t), 3))])
    if kind not in ("crosstalk", "gain"):
        raise ValueError(f"unknown misfit {kind!r} (one of {', '.join(MISFITS)})")
    rot = np.array([rotvec_to_matrix(r) for r in columns["actual_TCP_pose"][:, 3:]])
    w_t = np.hstack([np.einsum("nji,nj->ni", rot, w[:, :3]), np.einsum("nji,nj->ni", rot, w[:, 3:])])
    if kind == "crosstalk":
        k = np.zeros((6, 6))
        k[1, 3], k[2, 4], k[3, 5] = 0.5, 0.5, 0.05
        w_t += (joint_velocities(columns) if qd is None else qd) @ k.T
    else:
        w_t[:, 2] *= 1.03
    return np.hstack([np.einsum("nij,nj->ni", rot, w_t[:, :3]), np.einsum("nij,nj->ni", rot, w_t[:, 3:])])
