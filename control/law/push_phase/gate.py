"""The impulse gate of the push phase: what Eq. 8's confirmation and Eq. 7's deadband cut out of a confirmed
contact, released once the contact is confirmed. Pure, no I/O."""

from __future__ import annotations

from collections import deque
from typing import Sequence


class ImpulseGate:
    """Eq. 8's gate without its impulse losses: what the confirmation and the deadband cut out of a real contact
    is given back, and a transient that never confirms still passes nothing.

    Per channel (force; torque, which as in Section 2.3 only passes while the force does):

    * while the counter climbs (``0 < c < N_conf``) the *un-deadbanded* samples are held, starting with the
      ``lookback`` samples before the counter left 0 (the rise below the deadband);
    * on the first confirmed step the held sum is released into the EMA with that step's sample; while confirmed,
      samples pass whole on the axes that rose above the deadband during the contact (the deadband decided that
      there is contact; it does not clip the contact's force), the other axes stay 0 as in the paper;
    * when the counter returns to 0 without having confirmed (a spike, Eq. 8's 3-step test), the held sum is dropped.

    Eq. 8 as written drops the first ``N_conf`` steps of every push (64 ms: 26 % of a 0.25 s constant shove, 11 % of
    a 0.3 s half-sine) and the deadband clips 2.5 N off every sample. What is not given back: the fall below the
    deadband after the last confirmed step (passing it would also pass the residuals that follow a contact).
    """

    __slots__ = ("_held", "_passing", "_prev_counter", "_history", "_lookback", "_active")

    def __init__(self, lookback: int) -> None:
        self._lookback = max(0, int(lookback))
        self.reset()

    def reset(self) -> None:
        self._held = [0.0] * 6
        self._passing = [False, False]
        self._prev_counter = [0, 0]
        self._active = [False] * 6
        self._history: deque[tuple[float, ...]] = deque(maxlen=self._lookback or 1)

    def update(self, sample: Sequence[float], force_counter: int, torque_counter: int, force_ok: bool,
               torque_ok: bool, deadband: Sequence[float] | None = None) -> tuple[float, ...]:
        """The wrench to feed the EMA this step, from the (compensated, spike-checked, un-deadbanded) sample.

        With ``deadband`` (Eq. 7's output) only the axes that rose above the deadband during this contact pass,
        so the sensor noise on the other axes stays out as in the paper.
        """
        out = [0.0] * 6
        held = self._held
        act = self._active
        if deadband is None:
            act[:] = [True] * 6
        for ch, (i, counter, ok) in enumerate(((0, force_counter, force_ok), (3, torque_counter, torque_ok))):
            if counter == 0 and not ok:
                act[i] = act[i + 1] = act[i + 2] = deadband is None
            elif deadband is not None:
                for j in range(i, i + 3):
                    if deadband[j] != 0.0:
                        act[j] = True
            if ok:
                for j in range(i, i + 3):
                    out[j] = (float(sample[j]) + held[j]) if act[j] else 0.0
                    held[j] = 0.0
                self._passing[ch] = True
            else:
                self._passing[ch] = False
                if counter == 0:
                    held[i] = held[i + 1] = held[i + 2] = 0.0
                else:
                    if self._prev_counter[ch] == 0 and self._lookback:
                        for past in self._history:
                            for j in range(i, i + 3):
                                held[j] += past[j]
                    for j in range(i, i + 3):
                        held[j] += float(sample[j])
            self._prev_counter[ch] = counter
        if self._lookback:
            self._history.append(tuple(float(x) for x in sample))
        return tuple(out)
