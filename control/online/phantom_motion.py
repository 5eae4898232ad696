"""The motion a new payload's weight gave the emulated body before it was identified, which a payload
switch takes back. Pure, plain floats, no I/O.

When a part is grasped the reading gains the part's weight and moment. Until online identification hands the
controller the new body, the conditioner reads them as a push and the body moves: the *phantom* motion. Mass added
to a floating body conserves its momentum, so the switch carries over the body's motion from before the change's
onset — but it must take back only the phantom: a push the operator gives after it is real and is kept.

Per control step the ledger records the law's own velocity increment ``Δv_k = v_k⁺ − v_k⁻`` (m/s, world) and
``Δω_k`` (rad/s, world) — jumps made between steps, such as a switch, are not increments — and whether the law's
input was non-zero (the conditioner passed part of the reading: the filtered force or torque above a tenth of its
deadband). The *onset episode* is the run of such active steps from the change's onset ``t₀`` (robot time, s),
quiet gaps shorter than :data:`QUIET_GAP_S` included: the persistent reading that made the estimator declare the
change. It ends at the first quiet gap of :data:`QUIET_GAP_S`. At a switch (:meth:`PhantomMotion.take_back`)::

    v' = v − Σ Δv_k,   ω' = ω − Σ Δω_k,   k ∈ onset episode, after the previous switch

then :meth:`control.law.body.FloatingBodyModel.change_payload` conserves the momentum of ``(v', ω')``. A first
switch inside the episode thus returns the body to its motion at ``t₀``; a later one removes what the weight the
previous estimate still missed added meanwhile; once the episode has ended nothing more is taken back.

Approximations, said: the decay the pre-onset motion would have had during the episode is taken back with the
phantom (the motion at ``t₀`` is carried, not decayed), and a real push inside the episode (while the part is being
grasped) is taken back with the weight.
"""

from __future__ import annotations

import collections
import math

from control.law.vectors import ZERO3, Vec3

QUIET_GAP_S = 0.25
"""A quiet stretch this long (s) ends the onset episode: the new body's weight no longer passes the conditioner."""
ACTIVE_FRACTION = 0.1
"""A filtered force or torque above this fraction of its deadband counts as input to the law (the EMA's tail in
the improved push phase decays geometrically and is never exactly zero)."""


class PhantomMotion:
    """The ledger of the law's velocity increments since a change's onset (module docstring).

    Args:
        rate_hz: the control rate (Hz): how many steps to keep.
        force_deadband, torque_deadband: the conditioner's (N, N·m), for what counts as input to the law.
        keep_s: how long the record goes back (s); a switch more than this after the onset takes back nothing older.
    """

    __slots__ = ("_steps", "_f2", "_t2", "_onset", "_after", "_ended", "_quiet_since")

    def __init__(self, rate_hz: float, force_deadband: float, torque_deadband: float, keep_s: float = 10.0) -> None:
        self._steps: collections.deque[tuple[float, float, float, float, float, float, float, bool]] = \
            collections.deque(maxlen=max(1, int(keep_s * rate_hz)))
        self._f2 = (ACTIVE_FRACTION * force_deadband) ** 2
        self._t2 = (ACTIVE_FRACTION * torque_deadband) ** 2
        self._onset = math.nan  # the change the episode belongs to
        self._after = -math.inf  # robot time up to which increments are accounted for
        self._ended = False
        self._quiet_since = math.nan  # robot time of the quiet gap's first step, NaN while active

    def record(self, t: float, v_before: Vec3, w_before: Vec3, v_after: Vec3, w_after: Vec3,
               filtered: tuple[float, ...]) -> None:
        """One step at robot time ``t`` (s): the body's ``(v, ω)`` before and after the law's step and the law's
        input ``filtered`` ``[F (N), τ (N·m)]``."""
        fx, fy, fz, tx, ty, tz = filtered
        active = fx * fx + fy * fy + fz * fz > self._f2 or tx * tx + ty * ty + tz * tz > self._t2
        self._steps.append((t, v_after[0] - v_before[0], v_after[1] - v_before[1], v_after[2] - v_before[2],
                            w_after[0] - w_before[0], w_after[1] - w_before[1], w_after[2] - w_before[2], active))

    def take_back(self, onset: float) -> tuple[Vec3, Vec3]:
        """``(Σ Δv, Σ Δω)`` of the onset episode of the change that began at robot time ``onset`` (s) not yet taken
        back (m/s, rad/s, world): what a switch now subtracts from the body's motion."""
        if onset != self._onset:  # a new change: its episode starts at its onset
            self._onset, self._after, self._ended, self._quiet_since = onset, onset, False, math.nan
        if self._ended:
            return ZERO3, ZERO3
        sv = [0.0, 0.0, 0.0]
        sw = [0.0, 0.0, 0.0]
        for t, dvx, dvy, dvz, dwx, dwy, dwz, active in self._steps:
            if t <= self._after:
                continue
            if active:
                self._quiet_since = math.nan
            elif math.isnan(self._quiet_since):
                self._quiet_since = t
            elif t - self._quiet_since >= QUIET_GAP_S:
                self._ended = True
                break
            sv[0] += dvx
            sv[1] += dvy
            sv[2] += dvz
            sw[0] += dwx
            sw[1] += dwy
            sw[2] += dwz
        if self._steps:
            self._after = max(self._after, self._steps[-1][0])
        return (sv[0], sv[1], sv[2]), (sw[0], sw[1], sw[2])
