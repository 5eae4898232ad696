"""Bias and wrench conditioning of the admittance law (paper Section 2.3, Eqs. 7–9). Pure, deterministic, no I/O.

1. **Bias** (N, N·m): ``w_u = w − w_bias``; ``w_bias`` is the mean of ``bias_samples`` readings at rest
   (:func:`calibrate_bias`, which refuses when the readings vary: someone is touching the mock-up).
2. **Spike rejection**: a sample with ``‖F_u‖ > 50 N`` or ``‖τ_u‖ > 8 N·m`` (or any non-finite component) is
   rejected whole and replaced by zeros, so it counts as "no contact" in the counters.
3. **Deadband, per axis** (Eq. 7): ``x_dead = x if |x| ≥ x_db else 0``.
4. **Confirmation counters** (Eq. 8): ``c ← min(c + 1, N_conf)`` when any deadbanded component of the channel is
   non-zero, else ``c ← max(c − 2, 0)``; the channel passes when ``c = N_conf`` (torque only while the force counter
   is saturated too).
5. **EMA** (Eq. 9): ``w_filt ← α·w_conf + (1 − α)·w_filt``, ``α`` chosen by the model speed; with
   ``ema_reset_unconfirmed`` an unconfirmed channel outputs zero and restarts from zero.

The full discussion (values, the paper's wording) is in :mod:`control.law.controller`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from control.config import ControllerParams
from control.law.errors import BiasCalibrationError
from control.law.vectors import ZERO3, ZERO6, Vec6


@dataclass(frozen=True)
class BiasEstimate:
    """Result of :func:`calibrate_bias`: the bias (N, N·m) and how the readings varied meanwhile."""

    bias: Vec6
    std: Vec6  # per axis, of the samples used
    samples: int  # samples used
    rejected: int  # samples left out as electrical spikes

    def as_dict(self) -> dict[str, object]:
        return {"wrench": list(self.bias), "std": list(self.std), "samples": self.samples,
                "spikes_rejected": self.rejected}


def calibrate_bias(samples: ArrayLike, params: ControllerParams) -> BiasEstimate:
    """Static bias: the mean of wrench readings taken at rest (N, N·m; Section 2.3: 500 samples, 4 s at 125 Hz).

    Single electrical spikes (a sample farther than ``force_spike`` N / ``torque_spike`` N·m from the median) are
    left out, up to 2 % of the samples. Then, if any force axis has a standard deviation above
    ``bias_max_force_std`` (or torque above ``bias_max_torque_std``), the mock-up was not at rest (someone touching
    it): :class:`BiasCalibrationError` instead of a bias calibrated on a push.
    """
    arr = np.asarray(samples, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 6 or arr.shape[0] < 2:
        raise BiasCalibrationError(f"bias calibration needs N ≥ 2 wrench samples of 6 values, got shape {arr.shape}")
    finite = np.all(np.isfinite(arr), axis=1)
    if not np.all(finite):
        raise BiasCalibrationError(f"bias calibration: {int(np.sum(~finite))} of {len(arr)} wrench samples are not "
                                   "finite (NaN or missing): check the F/T sensor, then restart")
    median = np.median(arr, axis=0)
    dev = arr - median
    spike = (np.linalg.norm(dev[:, :3], axis=1) > params.force_spike) | (
        np.linalg.norm(dev[:, 3:], axis=1) > params.torque_spike)
    n_spike = int(np.sum(spike))
    if n_spike > max(1, int(0.02 * len(arr))):
        raise BiasCalibrationError(f"bias calibration: {n_spike} of {len(arr)} samples are spikes "
                                   f"(> {params.force_spike:g} N or {params.torque_spike:g} N·m from the median): "
                                   "the mock-up was hit or the sensor is faulty; restart with the mock-up at rest")
    used = arr[~spike]
    std = used.std(axis=0)
    f_std, t_std = float(std[:3].max()), float(std[3:].max())
    if f_std > params.bias_max_force_std or t_std > params.bias_max_torque_std:
        raise BiasCalibrationError(
            f"bias calibration refused: the wrench varied at rest (force std {f_std:.3f} N, limit "
            f"{params.bias_max_force_std:g} N; torque std {t_std:.4f} N·m, limit {params.bias_max_torque_std:g} N·m): "
            "someone is touching the mock-up or the arm is moving; let go of it and restart")
    mean = used.mean(axis=0)
    return BiasEstimate(tuple(float(x) for x in mean), tuple(float(x) for x in std),  # type: ignore[arg-type]
                        int(len(used)), n_spike)


class WrenchConditioner:
    """Spike rejection, deadband (Eq. 7), confirmation counters (Eq. 8) and the velocity-dependent EMA (Eq. 9).

    State: the two counters and the filtered wrench. Input: the bias-corrected wrench and the model speed.
    """

    __slots__ = ("params", "force_counter", "torque_counter", "filtered", "_fspike2", "_tspike2", "_fdb", "_tdb",
                 "_n", "_speed_thr", "_af_lo", "_af_hi", "_at_lo", "_at_hi", "_reset")

    def __init__(self, params: ControllerParams) -> None:
        self.params = params
        self._fspike2 = params.force_spike * params.force_spike
        self._tspike2 = params.torque_spike * params.torque_spike
        self._fdb = params.force_deadband
        self._tdb = params.torque_deadband
        self._n = int(params.confirmation_steps)
        self._speed_thr = params.ema_speed_threshold
        self._af_lo = params.ema_low_speed_gain * params.force_ema_alpha
        self._af_hi = params.ema_high_speed_gain * params.force_ema_alpha
        self._at_lo = params.ema_low_speed_gain * params.torque_ema_alpha
        self._at_hi = params.ema_high_speed_gain * params.torque_ema_alpha
        self._reset = bool(params.ema_reset_unconfirmed)
        self.reset()

    def reset(self) -> None:
        """Counters to zero, filtered wrench to zero."""
        self.force_counter = 0
        self.torque_counter = 0
        self.filtered: Vec6 = ZERO6

    def calibrate_bias(self, samples: ArrayLike) -> BiasEstimate:
        """:func:`calibrate_bias` with this conditioner's parameters."""
        return calibrate_bias(samples, self.params)

    def step(self, unbiased: Sequence[float], model_speed: float
             ) -> tuple[bool, Vec6, int, int, Vec6, Vec6, bool, bool]:
        """One sample through the stages 2–5 of the module docstring.

        Args:
            unbiased: ``[Fx, Fy, Fz, τx, τy, τz]`` minus the bias (N, N·m).
            model_speed: ``‖v‖`` of the floating-body model before this step (m/s): selects the EMA coefficient.

        Returns:
            ``(spike_rejected, deadband, force_counter, torque_counter, confirmed, filtered, force_ok, torque_ok)``.
        """
        fx, fy, fz, tx, ty, tz = unbiased
        f2 = fx * fx + fy * fy + fz * fz
        t2 = tx * tx + ty * ty + tz * tz
        # `not (a <= b)` is also True for NaN: a non-finite sample is rejected like a spike.
        rejected = not (f2 <= self._fspike2 and t2 <= self._tspike2)
        if rejected:
            fx = fy = fz = tx = ty = tz = 0.0
        fdb, tdb = self._fdb, self._tdb
        # Eq. 7, per axis.
        fx = fx if abs(fx) >= fdb else 0.0
        fy = fy if abs(fy) >= fdb else 0.0
        fz = fz if abs(fz) >= fdb else 0.0
        tx = tx if abs(tx) >= tdb else 0.0
        ty = ty if abs(ty) >= tdb else 0.0
        tz = tz if abs(tz) >= tdb else 0.0
        # Eq. 8: +1 while the channel has a non-zero component, −2 otherwise, within [0, N_conf].
        n = self._n
        if fx != 0.0 or fy != 0.0 or fz != 0.0:
            cf = self.force_counter + 1
            cf = n if cf > n else cf
        else:
            cf = self.force_counter - 2
            cf = 0 if cf < 0 else cf
        if tx != 0.0 or ty != 0.0 or tz != 0.0:
            ct = self.torque_counter + 1
            ct = n if ct > n else ct
        else:
            ct = self.torque_counter - 2
            ct = 0 if ct < 0 else ct
        self.force_counter, self.torque_counter = cf, ct
        force_ok = cf == n
        torque_ok = force_ok and ct == n
        dead: Vec6 = (fx, fy, fz, tx, ty, tz)
        cfx, cfy, cfz = (fx, fy, fz) if force_ok else ZERO3
        ctx, cty, ctz = (tx, ty, tz) if torque_ok else ZERO3
        # Eq. 9 with the speed-dependent α.
        if model_speed < self._speed_thr:
            af, at = self._af_lo, self._at_lo
        else:
            af, at = self._af_hi, self._at_hi
        bf, bt = 1.0 - af, 1.0 - at
        p0, p1, p2, p3, p4, p5 = self.filtered
        if self._reset:  # an unconfirmed channel outputs zero and restarts from zero
            if not force_ok:
                p0 = p1 = p2 = 0.0
                af = 0.0
            if not torque_ok:
                p3 = p4 = p5 = 0.0
                at = 0.0
        filt: Vec6 = (af * cfx + bf * p0, af * cfy + bf * p1, af * cfz + bf * p2,
                      at * ctx + bt * p3, at * cty + bt * p4, at * ctz + bt * p5)
        self.filtered = filt
        return rejected, dead, cf, ct, (cfx, cfy, cfz, ctx, cty, ctz), filt, force_ok, torque_ok
