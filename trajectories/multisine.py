"""Small multisine sweeps for measuring the servo's response (``control characterize``). No I/O.

One scalar ``s(t)`` along or about one world axis (as the sweeps of :mod:`trajectories.sweeps`), a sum of sines on
the harmonics of one period ``T`` under the same C³ envelope::

    m(t) = Σ_k A_k sin(ω_k t + φ_k),    ω_k = 2π n_k / T,    s(t) = e(t)·m(t)
    ṡ = ė m + e ṁ,    s̈ = ë m + 2 ė ṁ + e m̈

The lines are log-spaced over the band (default 0.2–15 Hz), one per harmonic number ``n_k``; Schroeder's phases
``φ_k = −π k(k − 1)/K`` keep the crest factor low. The amplitude of a line is the displacement cap ``A_max`` at low
frequencies and the acceleration cap ``a_max/ω_k²`` above ``√(a_max/A_max)``, so the sum stays a few mm (tenths of a
degree) and the acceleration inside the robot's limits. Between the ramps the envelope is 1 and ``m`` repeats every
``T``: the analysis window is a whole number of periods starting ``lead`` after the ramp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.sweeps import RotationSweep, TranslationSweep, envelope

BAND_HZ = (0.2, 15.0)
"""Default band of the lines (Hz): the issue's 0.2–15 Hz."""
PERIOD_S = 5.0
"""Default period ``T`` (s): lines on the harmonics of 0.2 Hz."""
LINES = 14
"""Default number of lines in the band (log-spaced, one per harmonic)."""
TRANSLATION_CAPS = (0.0006, 0.3)
"""Per-line displacement (m) and acceleration (m/s²) caps of a translation: ≈ 3 mm peak, ≤ 2.5 m/s²."""
ROTATION_CAPS = (math.radians(0.06), 0.45)
"""Per-line angle (rad) and angular acceleration (rad/s²) caps of a rotation: ≈ 0.3° peak, ≤ 5 rad/s²."""
RAMP_S = 1.0
"""Envelope ramp at each end (s)."""
LEAD_S = 1.0
"""Full-amplitude time before the analysis window (s): the servo's transient after the ramp dies out."""


@dataclass(frozen=True)
class Multisine:
    """``m(t) = Σ A_k sin(ω_k t + φ_k)``: frequencies (Hz), amplitudes (m or rad), phases (rad)."""

    frequencies: NDArray[np.float64]
    amplitudes: NDArray[np.float64]
    phases: NDArray[np.float64]
    period: float

    def __call__(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``m, ṁ, m̈`` at times ``t`` (s)."""
        tt = np.asarray(t, dtype=float).reshape(-1, 1)
        w = 2.0 * math.pi * self.frequencies
        arg = tt * w + self.phases
        sn, cs = np.sin(arg), np.cos(arg)
        a = self.amplitudes
        return (sn @ a, cs @ (a * w), -(sn @ (a * w * w)))


def design_multisine(displacement_cap: float, acceleration_cap: float, band_hz: tuple[float, float] = BAND_HZ,
                     period: float = PERIOD_S, lines: int = LINES) -> Multisine:
    """The module docstring's lines: log-spaced harmonics of ``1/period`` over ``band_hz``, capped amplitudes,
    Schroeder phases."""
    lo, hi = band_hz
    if not 0.0 < lo < hi:
        raise ValueError(f"band must be 0 < low < high Hz, got {band_hz}")
    base = 1.0 / period
    harmonics = np.unique(np.clip(np.round(np.geomspace(lo, hi, lines) / base), 1, None).astype(int))
    freqs = harmonics * base
    w = 2.0 * math.pi * freqs
    amps = np.minimum(displacement_cap, acceleration_cap / w**2)
    k = np.arange(1, len(freqs) + 1)
    phases = -math.pi * k * (k - 1) / len(freqs)
    return Multisine(freqs, amps, phases, float(period))


class _MultisineProfile:
    """The multisine under the envelope, as the profile of a sweep (mixed into the two sweep kinds)."""

    multisine: Multisine
    ramp: float
    _duration: float

    def _setup(self, multisine: Multisine, periods: int) -> None:
        self.multisine = multisine
        self.periods = int(periods)
        self.ramp = RAMP_S
        self.lead = LEAD_S
        self._duration = 2.0 * RAMP_S + LEAD_S + periods * multisine.period

    @property
    def analysis_window(self) -> tuple[float, float]:
        """``[start, end)`` (s of sweep time) of the whole periods at full amplitude after the lead."""
        start = self.ramp + self.lead
        return start, start + self.periods * self.multisine.period

    def profile(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        tt = np.asarray(t, dtype=float).reshape(-1)
        e, de, dde = envelope(tt, self._duration, self.ramp)
        m, dm, ddm = self.multisine(tt)
        return e * m, de * m + e * dm, dde * m + 2.0 * de * dm + e * ddm

    def describe(self) -> dict[str, Any]:
        out = super().describe()  # type: ignore[misc]
        ms = self.multisine
        out.update(kind=f"multisine_{self.kind}", frequency_hz=None, cycles=None,  # type: ignore[attr-defined]
                   lines_hz=ms.frequencies.tolist(), line_amplitudes=ms.amplitudes.tolist(),
                   line_phases_rad=ms.phases.tolist(), period_s=ms.period, periods=self.periods,
                   lead_s=self.lead, analysis_window_s=list(self.analysis_window))
        return out


class MultisineTranslation(_MultisineProfile, TranslationSweep):
    """A multisine displacement along a world axis (m), orientation fixed."""

    def __init__(self, start_pose: ArrayLike, axis: str, multisine: Multisine, periods: int = 2) -> None:
        self._setup(multisine, periods)
        TranslationSweep.__init__(self, start_pose, axis, float(np.sum(multisine.amplitudes)),
                                  float(multisine.frequencies[0]), duration=self._duration)
        self.ramp = RAMP_S


class MultisineRotation(_MultisineProfile, RotationSweep):
    """A multisine angle about a world axis through the TCP (rad), the flange origin fixed."""

    def __init__(self, start_pose: ArrayLike, axis: str, multisine: Multisine, periods: int = 2) -> None:
        self._setup(multisine, periods)
        RotationSweep.__init__(self, start_pose, axis, float(np.sum(multisine.amplitudes)),
                               float(multisine.frequencies[0]), duration=self._duration)
        self.ramp = RAMP_S


def characterization_sweep(start_pose: ArrayLike, axis: str, periods: int = 2,
                           band_hz: tuple[float, float] = BAND_HZ) -> TranslationSweep | RotationSweep:
    """The sweep of one axis name: ``x``, ``y``, ``z`` (translation) or ``rx``, ``ry``, ``rz`` (rotation)."""
    if axis in ("x", "y", "z"):
        return MultisineTranslation(start_pose, axis, design_multisine(*TRANSLATION_CAPS, band_hz), periods)
    if axis in ("rx", "ry", "rz"):
        return MultisineRotation(start_pose, axis[1], design_multisine(*ROTATION_CAPS, band_hz), periods)
    raise ValueError(f"axis must be one of x, y, z, rx, ry, rz, got {axis!r}")
