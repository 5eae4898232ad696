"""The built-in F/T sensor's measured imperfections beyond white noise, bias, random-walk drift and spikes.

Pure (no I/O), engine-agnostic: any engine that knows the true flange wrench in the sensor frame ``{T}``, the joint
speeds ``q̇``, the gravity direction in ``{T}`` and time can add these terms to its reading. Every term is optional
and off by default (:class:`control.config.SensorArtefactParams`); random numbers come from one seeded ``numpy``
Generator, drawn every tick whether or not the reading is taken, so a run depends only on the seed. Units SI: N,
N·m, s, rad/s.

Per tick ``k`` (length ``h``), in ``{T}``, with ``w_k`` the engine's white noise sample (1σ per axis ``σ``)::

    noise_k = a·noise_{k−1} + √(1 − a²)·w_k         a = exp(−2π f_c h) (first-order low pass, cut-off f_c in Hz)
                                                     or a = the AR(1) coefficient; stationary 1σ stays σ
    burst(t) = Σ A·u·exp(−(t − t_b)/τ_b)·sin(2π f_r (t − t_b))   Poisson arrivals t_b at rate λ_r, u a unit pair
    warmup(t) = Δ·(1 − exp(−(t + t_e)/τ_w))          temperature-like settling after power-on (t_e: time since then)
    steps(t) = Σ ±J·e_axis on [t_j, t_j + d_j)       Poisson arrivals at rate λ_j (d_j = 0: the jump stays)
    crosstalk = V·q̇ + C·tanh(q̇/ε)                    joint-speed-correlated error (ε → 0: C·sign(q̇))
    gravity offset = G·ĝ_T                            configuration-dependent offset, ĝ_T the unit gravity direction
    ripple = Σ A·sin(2π n q_j)·e_axis                 joint torque ripple: n periods per radian of joint j, so a
                                                     joint turning at q̇_j rings at n·q̇_j Hz and a still one not

The joint-borne terms (crosstalk, gravity offset, ripple) are read as wrenches of forces acting at the point
``r = lever_arm`` of ``{T}``: their force part ``f`` adds ``r × f`` to the torque, as a force that enters the
flange away from the sensor's origin does. The sensor's own terms (noise, bursts, warm-up, steps) do not.

Quantisation (``resolution``, N and N·m) rounds the sensor's reading in ``{T}`` to its grid; ``raw_offset`` is the
constant offset of ``ft_raw_wrench``, which zeroing does not remove (:func:`quantise` and the engine apply those).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from control.config import SensorArtefactParams

_BLOCK = 2048  # ticks of uniforms drawn at once (the per-call cost of a Generator dominates a tick otherwise)
_BURST_SPAN = 10.0  # a burst is dropped after this many decay times (its envelope is below 5e-5 of its start)


def lowpass_coefficient(cutoff_hz: float, tick_s: float) -> float:
    """``a = exp(−2π f_c h)``: the first-order low pass of cut-off ``f_c`` (Hz), sampled every ``h`` s."""
    return math.exp(-2.0 * math.pi * cutoff_hz * tick_s)


def quantise(wrench_t: NDArray[np.float64], resolution: tuple[float, float]) -> NDArray[np.float64]:
    """Round forces to multiples of ``resolution[0]`` N and torques of ``resolution[1]`` N·m (0: untouched)."""
    out = wrench_t.copy()
    for half, step in ((slice(0, 3), resolution[0]), (slice(3, 6), resolution[1])):
        if step > 0.0:
            out[half] = np.round(out[half] / step) * step
    return out


def unit_pair(rng: np.random.Generator) -> NDArray[np.float64]:
    """Two independent random unit 3-vectors (force half, torque half)."""
    v = rng.standard_normal(6)
    v[:3] /= max(float(np.linalg.norm(v[:3])), 1e-12)
    v[3:] /= max(float(np.linalg.norm(v[3:])), 1e-12)
    return v


class SensorArtefacts:
    """The terms' state over time: call :meth:`advance` once per tick, read :meth:`error` at any instant.

    Args:
        params: which terms and their sizes.
        tick_s: the sensor's sample period ``h`` (s).
        rng: this model's own seeded Generator (an engine spawns it from its seed, apart from its other streams).
    """

    def __init__(self, params: SensorArtefactParams, tick_s: float, rng: np.random.Generator) -> None:
        self.params = params
        self.tick_s = float(tick_s)
        self._rng = rng
        p = params
        if p.noise_ar1 is not None:
            self._a = float(p.noise_ar1)
        elif p.noise_cutoff_hz is not None:
            self._a = lowpass_coefficient(p.noise_cutoff_hz, self.tick_s)
        else:
            self._a = 0.0
        self._b = math.sqrt(1.0 - self._a * self._a)
        self._noise: NDArray[np.float64] | None = None  # the filter's state (None until the first sample)
        h = self.tick_s
        self._p_burst = 1.0 - math.exp(-p.resonance_rate_hz * h)
        self._p_step = 1.0 - math.exp(-p.step_rate_hz * h)
        self._burst_size = np.array([p.resonance_force] * 3 + [p.resonance_torque] * 3)
        self._bursts: list[tuple[float, NDArray[np.float64]]] = []  # (start time, A·u)
        step_axes = ([0, 1, 2] if p.step_force > 0.0 else []) + ([3, 4, 5] if p.step_torque > 0.0 else [])
        self._step_axes = step_axes
        self._steps: list[tuple[float, int, float]] = []  # (start time, axis, signed size)
        self._step_sum = np.zeros(6)  # the jumps that stay
        self._uniforms = np.empty((0, 2))
        self._index = 0
        self._crosstalk = bool(np.any(p.crosstalk_viscous != 0.0) or np.any(p.crosstalk_coulomb != 0.0))
        self._gravity = bool(np.any(p.gravity_offset != 0.0))
        self._warmup = bool(np.any(p.warmup_offset != 0.0))
        self._lever = None if not np.any(p.lever_arm != 0.0) else np.asarray(p.lever_arm, dtype=float)
        self.time = 0.0

    def joint_borne(self, qd: NDArray[np.float64], gravity_dir_t: NDArray[np.float64],
                    q: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Crosstalk + gravity offset + ripple (6, N and N·m in ``{T}``), their forces acting at ``lever_arm``."""
        p = self.params
        e = np.zeros(6)
        if self._crosstalk:
            eps = p.crosstalk_velocity_tolerance
            smooth_sign = np.tanh(qd / eps) if eps > 0.0 else np.sign(qd)
            e += p.crosstalk_viscous @ qd + p.crosstalk_coulomb @ smooth_sign
        if self._gravity:
            e += p.gravity_offset @ gravity_dir_t
        if q is not None:
            for axis, joint, amplitude, per_rad in p.ripple_terms:
                e[axis] += amplitude * math.sin(2.0 * math.pi * per_rad * float(q[joint]))
        if self._lever is not None:
            e[3:] += np.cross(self._lever, e[:3])
        return e

    def advance(self, t: float, white_t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Move the random terms to tick time ``t`` (s); returns this tick's coloured noise from the engine's white
        sample ``w_k`` (6, N and N·m in ``{T}``)."""
        self.time = t
        if self._index >= len(self._uniforms):
            self._uniforms = self._rng.random((_BLOCK, 2))
            self._index = 0
        u_burst, u_step = self._uniforms[self._index]
        self._index += 1
        if u_burst < self._p_burst:
            self._bursts.append((t, self._burst_size * unit_pair(self._rng)))
        if self._bursts and t - self._bursts[0][0] > _BURST_SPAN * self.params.resonance_decay_s:
            self._bursts = [b for b in self._bursts if t - b[0] <= _BURST_SPAN * self.params.resonance_decay_s]
        if u_step < self._p_step and self._step_axes:
            axis = int(self._step_axes[int(self._rng.integers(len(self._step_axes)))])
            size = (self.params.step_force if axis < 3 else self.params.step_torque) * float(self._rng.choice((-1.0, 1.0)))
            if self.params.step_duration_s > 0.0:
                self._steps.append((t, axis, size))
            else:
                self._step_sum[axis] += size
        if self._steps:
            self._steps = [s for s in self._steps if t < s[0] + self.params.step_duration_s]
        if self._a == 0.0:
            return white_t
        prev = self._noise
        # The first sample is the stationary one: the filter has been running since before the engine started.
        self._noise = white_t.copy() if prev is None else self._a * prev + self._b * white_t
        return self._noise

    def error(self, qd: NDArray[np.float64], gravity_dir_t: NDArray[np.float64],
              dynamic: bool = True, q: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """The terms' sum at the last :meth:`advance` time (6, N and N·m in ``{T}``), noise excluded.

        Args:
            qd: joint speeds (rad/s).
            gravity_dir_t: unit gravity direction in ``{T}``.
            dynamic: include the resonance bursts (False for the noise-free reading a zeroing aims at).
            q: joint positions (rad), for the ripple (None: no ripple).
        """
        p = self.params
        e = self._step_sum.copy()
        for start, axis, size in self._steps:
            e[axis] += size
        if self._warmup:
            e += p.warmup_offset * (1.0 - math.exp(-(self.time + p.warmup_elapsed_s) / p.warmup_time_constant_s))
        e += self.joint_borne(qd, gravity_dir_t, q)
        if dynamic:
            for start, amp in self._bursts:
                dt = self.time - start
                e += amp * (math.exp(-dt / p.resonance_decay_s) * math.sin(2.0 * math.pi * p.resonance_frequency_hz * dt))
        return e
