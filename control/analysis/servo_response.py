"""The servo's command-to-actual response from a multisine sweep, fitted as the controller's servo model times an
extra delay and a first-order lag, with 1σ. Pure math, no I/O (``control characterize``).

**Measured response.** On the analysis window (whole periods at full amplitude), the command ``c(t)`` and the
actual motion ``x(t)`` of the swept axis (displacement along, or angle about, the world axis) are each fitted by
least squares with the lines of the multisine, ``Σ (a_k sin ω_k t + b_k cos ω_k t) + const``, at the samples' own
times; ``H_k = X_k / C_k`` with ``X = a + jb``.

**Assumed response**: the UR servo as the controller models it (docs/how-it-works/simulator.md, "servoL / servoJ"; the
stability check's ``ServoModel`` is its continuous form), written out here from the documented equations on purpose
— characterize compares the robot with the model, so it must not read the simulator's code. The streamed target
reaches the servo over servoL's ``time`` = the period ``T`` (a delay ``T``), then per 2 ms tick ``h`` a critically
damped set-point ``ẍ_s = ω_s²(c − x_s) − 2ω_s ẋ_s`` (``ω_s = 2/lookahead``) and joints
``ẍ = K_p(x_s⁺ − x) + K_d(ẋ_s⁺ − ẋ)``, each with its tick's constant acceleration::

    H_a(jω) = e^{−jωT} · G(e^{jωh}) · [sinc(fT)/sinc(fh)]²,      G(z) = C (zI − A)⁻¹ B

(state ``[x_s, ẋ_s, x, ẋ]``, input ``c``; the last factor is the linear interpolation between commands seen at the
command instants, 1 at 500 Hz.)

**Fit.** ``R_k = H_k / H_ref,k`` (``H_ref`` = ``H_a``, or any reference response) against
``e^{−jω d}/(1 + jω τ)``: Gauss–Newton on the real and imaginary parts, ``τ ≥ 0``; 1σ from the residual scatter,
``σ² = RSS/(2K − 2)·(JᵀJ)⁻¹`` (the model's misfit counts as noise). The lag's bandwidth is ``f_b = 1/(2πτ)``
(``σ_f = σ_τ/(2πτ²)``; none when τ is not 2σ from zero or ``f_b`` is beyond 10× the band); the response's own −3 dB bandwidth is read off
``|H_a(jω) e^{−jωd}/(1 + jωτ)|``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from control.config import TICK_S
from trajectories.frames import rotvec_to_matrix, rotvec_to_matrix_batch, small_rotation_log


def line_phasors(t: ArrayLike, y: ArrayLike, frequencies: ArrayLike) -> NDArray[np.complex128]:
    """Complex amplitudes ``a_k + j b_k`` of ``y ≈ Σ a_k sin ω_k t + b_k cos ω_k t + c`` (least squares)."""
    tt = np.asarray(t, dtype=float)
    w = 2.0 * math.pi * np.asarray(frequencies, dtype=float)
    arg = np.outer(tt, w)
    basis = np.hstack([np.sin(arg), np.cos(arg), np.ones((len(tt), 1))])
    coef = np.linalg.lstsq(basis, np.asarray(y, dtype=float), rcond=None)[0]
    k = len(w)
    return coef[:k] + 1j * coef[k:2 * k]


def _servo_tick_matrices(lookahead_s: float, gain: float, tick_s: float
                         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(A, B)`` of the two-stage servo per tick, state ``[x_s, ẋ_s, x, ẋ]``, input the target ``c`` of the tick."""
    h, w = tick_s, 2.0 / lookahead_s
    kp, kd = float(gain), 2.0 * math.sqrt(float(gain))
    # set-point: a_s = w²(c − x_s) − 2w ẋ_s, integrated with the tick's constant a_s
    sa = np.array([[1.0 - 0.5 * h * h * w * w, h - h * h * w, 0.0, 0.0],
                   [-h * w * w, 1.0 - 2.0 * h * w, 0.0, 0.0]])
    sb = np.array([0.5 * h * h * w * w, h * w * w])
    # joints: a = K_p(x_s⁺ − x) + K_d(ẋ_s⁺ − ẋ), with the set-point at the tick's end
    acc_a = kp * sa[0] + kd * sa[1] + np.array([0.0, 0.0, -kp, -kd])
    acc_b = kp * sb[0] + kd * sb[1]
    a = np.vstack([sa, np.array([0.0, 0.0, 1.0, h]) + 0.5 * h * h * acc_a, np.array([0.0, 0.0, 0.0, 1.0]) + h * acc_a])
    b = np.concatenate([sb, [0.5 * h * h * acc_b, h * acc_b]])
    return a, b


def assumed_response(frequencies: ArrayLike, lookahead_s: float, gain: float, period_s: float,
                     tick_s: float = TICK_S) -> NDArray[np.complex128]:
    """``H_a(jω)`` of the module docstring at ``frequencies`` (Hz) for servoL's lookahead (s), gain (1/s²) and the
    stream's period (s): ``e^{−jωT}·G(e^{jωh})``, ``G = C (zI − A)⁻¹ B`` the servo per tick."""
    f = np.asarray(frequencies, dtype=float)
    a, b = _servo_tick_matrices(lookahead_s, gain, tick_s)
    eye = np.eye(4)
    out = np.empty(len(f), dtype=complex)
    for i, fk in enumerate(f):
        z = np.exp(1j * 2.0 * math.pi * fk * tick_s)
        out[i] = np.linalg.solve(z * eye - a, b)[2] * np.exp(-1j * 2.0 * math.pi * fk * period_s)
    # The linear interpolation from one command to the next over the period, seen at the command instants
    # (at 500 Hz, one command per tick, it is the identity).
    return out * (np.sinc(f * period_s) / np.sinc(f * tick_s)) ** 2


def extra_response(frequencies: ArrayLike, delay_s: float, time_constant_s: float) -> NDArray[np.complex128]:
    """``e^{−jωd}/(1 + jωτ)`` at ``frequencies`` (Hz)."""
    w = 2.0 * math.pi * np.asarray(frequencies, dtype=float)
    return np.exp(-1j * w * delay_s) / (1.0 + 1j * w * time_constant_s)


@dataclass(frozen=True)
class ServoFit:
    """Extra delay and first-order lag of one axis against a reference response, with 1σ."""

    delay_s: float
    delay_std_s: float
    time_constant_s: float
    time_constant_std_s: float
    residual_rms: float  # RMS of |R_k − model| (relative to the response)
    frequencies_hz: NDArray[np.float64]
    ratio: NDArray[np.complex128]  # R_k = H_k / H_ref,k

    @property
    def lag_bandwidth_hz(self) -> float | None:
        """``1/(2πτ)``; None when no lag is resolved: τ within 2σ of zero, or a bandwidth beyond 10× the band's top."""
        if self.time_constant_s <= 2.0 * self.time_constant_std_s or self.time_constant_s <= 0.0:
            return None
        bandwidth = 1.0 / (2.0 * math.pi * self.time_constant_s)
        return None if bandwidth > 10.0 * float(np.max(self.frequencies_hz)) else bandwidth

    @property
    def lag_bandwidth_std_hz(self) -> float | None:
        if self.lag_bandwidth_hz is None:
            return None
        return self.time_constant_std_s / (2.0 * math.pi * self.time_constant_s**2)


def fit_extra_response(frequencies: ArrayLike, measured: ArrayLike, reference: ArrayLike) -> ServoFit:
    """Fit ``measured/reference`` (complex, per line) with ``e^{−jωd}/(1 + jωτ)`` (module docstring)."""
    f = np.asarray(frequencies, dtype=float)
    ratio = np.asarray(measured, dtype=complex) / np.asarray(reference, dtype=complex)
    w = 2.0 * math.pi * f
    # Start from the closed forms: the lag's gain 1/|R|² − 1 = ω²τ² (least squares in τ²), then the delay from the
    # phase left after the lag's, −∠R − atan(ωτ) = ωd.
    tau2 = float(np.sum(w**2 * (1.0 / np.abs(ratio) ** 2 - 1.0)) / np.sum(w**4))
    tau0 = math.sqrt(max(tau2, 0.0))
    phase = -np.unwrap(np.angle(ratio)) - np.arctan(w * tau0)
    d0 = float(np.sum(w * phase) / np.sum(w * w))
    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        r = ratio - extra_response(f, x[0], x[1])
        return np.concatenate([r.real, r.imag])

    def jacobian(x: NDArray[np.float64]) -> NDArray[np.float64]:
        model = extra_response(f, x[0], x[1])
        d_delay = 1j * w * model  # ∂(R − M)/∂d = jω M
        d_tau = 1j * w * model / (1.0 + 1j * w * x[1])  # ∂(R − M)/∂τ = jω M/(1 + jωτ)
        return np.column_stack([np.concatenate([d_delay.real, d_delay.imag]),
                                np.concatenate([d_tau.real, d_tau.imag])])

    sol = least_squares(residual, [min(max(d0, -0.19), 0.49), min(tau0, 0.99)], jac=jacobian, bounds=([-0.2, 0.0], [0.5, 1.0]), x_scale=[0.01, 0.01])
    res = residual(sol.x)
    dof = max(1, len(res) - 2)
    s2 = float(res @ res) / dof
    jac = jacobian(sol.x)
    try:
        cov = s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.inf)
    return ServoFit(float(sol.x[0]), float(math.sqrt(max(cov[0, 0], 0.0))), float(sol.x[1]),
                    float(math.sqrt(max(cov[1, 1], 0.0))), float(math.sqrt(float(res @ res) / len(f))), f, ratio)


def response_bandwidth_hz(lookahead_s: float, gain: float, period_s: float, fit: ServoFit,
                          tick_s: float = TICK_S) -> float:
    """−3 dB frequency (Hz) of ``|H_a · e^{−jωd}/(1 + jωτ)|``, searched from 0.05 to 200 Hz."""
    grid = np.geomspace(0.05, 200.0, 4000)
    gain_db = np.abs(assumed_response(grid, lookahead_s, gain, period_s, tick_s)
                     * extra_response(grid, fit.delay_s, fit.time_constant_s))
    below = np.nonzero(gain_db < 1.0 / math.sqrt(2.0))[0]
    return float(grid[below[0]]) if len(below) else math.inf


def swept_scalar(pose: ArrayLike, start_pose: ArrayLike, axis: ArrayLike, rotation: bool) -> NDArray[np.float64]:
    """The swept coordinate of each pose: ``(p − p₀)·n`` (m), or ``log(R R₀ᵀ)·n`` (rad) for a rotation about ``n``."""
    p = np.asarray(pose, dtype=float).reshape(-1, 6)
    n = np.asarray(axis, dtype=float)
    p0 = np.asarray(start_pose, dtype=float)
    if not rotation:
        return (p[:, :3] - p0[:3]) @ n
    return small_rotation_log(rotvec_to_matrix_batch(p[:, 3:]) @ rotvec_to_matrix(p0[3:]).T) @ n


def measured_response(t: ArrayLike, command: ArrayLike, actual: ArrayLike,
                      frequencies: ArrayLike) -> NDArray[np.complex128]:
    """``H_k = X_k / C_k`` of the swept scalar at the multisine's lines."""
    return line_phasors(t, actual, frequencies) / line_phasors(t, command, frequencies)


def axis_summary(fit: ServoFit, lookahead_s: float, gain: float, period_s: float) -> dict[str, Any]:
    """Plain numbers for the config's ``servo_response.axes.<axis>``."""
    bw = fit.lag_bandwidth_hz
    return {
        "extra_delay_s": round(fit.delay_s, 6),
        "extra_delay_std_s": round(fit.delay_std_s, 6),
        "lag_time_constant_s": round(fit.time_constant_s, 6),
        "lag_time_constant_std_s": round(fit.time_constant_std_s, 6),
        "lag_bandwidth_hz": None if bw is None else round(bw, 4),
        "lag_bandwidth_std_hz": None if bw is None else round(float(fit.lag_bandwidth_std_hz or 0.0), 4),
        "response_bandwidth_hz": round(response_bandwidth_hz(lookahead_s, gain, period_s, fit), 4),
        "fit_residual_rms": round(fit.residual_rms, 6),
    }
