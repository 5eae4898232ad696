"""What a payload switch takes back (:mod:`control.online.phantom_motion`): the motion a new body's weight gave
the emulated body while it was read as a push, and nothing an operator's push gave after it.

The ledger is checked on a body whose law is written out here (``v' = v + F·dt/m``, no decay: the increments are
known in closed form)."""

from __future__ import annotations

import pytest

from control.online.phantom_motion import QUIET_GAP_S, PhantomMotion

RATE = 125.0
DT = 1.0 / RATE
MASS = 7.0
DEADBANDS = (2.5, 0.2)


class _Body:
    """A free body in one axis (x), ``v' = v + F·dt/m``, feeding the ledger as ``control run`` does."""

    def __init__(self, ledger: PhantomMotion, v0: float = -0.04) -> None:
        self.ledger, self.v, self.t = ledger, v0, 0.0

    def run(self, seconds: float, force: float) -> float:
        """``force`` (N) for ``seconds``; returns the impulse's velocity change ``F·n·dt/m`` (m/s)."""
        n = int(round(seconds * RATE))
        for _ in range(n):
            self.t += DT
            before = (self.v, 0.0, 0.0)
            self.v += force * DT / MASS
            self.ledger.record(self.t, before, (0.0, 0.0, 0.0), (self.v, 0.0, 0.0), (0.0, 0.0, 0.0),
                               (force, 0.0, 0.0, 0.0, 0.0, 0.0))
        return force * n * DT / MASS

    def switch(self, onset: float) -> float:
        dv, _ = self.ledger.take_back(onset)
        self.v -= dv[0]
        return dv[0]


def test_a_switch_takes_back_the_weight_and_keeps_a_later_push() -> None:
    body = _Body(PhantomMotion(RATE, *DEADBANDS))
    body.run(1.0, 0.0)  # coasting at v0
    v0, onset = body.v, body.t
    body.run(0.8, 6.0)  # the part's weight (less the deadband) read as a push
    body.switch(onset)
    assert body.v == pytest.approx(v0, abs=1e-12)  # back to the motion at the onset
    missed = body.run(0.3, 3.0)  # what the first estimate still missed
    assert body.switch(onset) == pytest.approx(missed, rel=1e-9)
    assert body.v == pytest.approx(v0, abs=1e-12)
    body.run(1.0, 0.0)  # the weight is fully taken: quiet
    push = body.run(0.25, 8.0)  # the operator's push
    v_after_push = body.v
    assert v_after_push == pytest.approx(v0 + push, rel=1e-9)
    assert body.switch(onset) == 0.0  # the onset episode ended in the quiet: the push is kept
    assert body.v == v_after_push


def test_short_gaps_stay_in_the_episode_and_a_new_onset_starts_afresh() -> None:
    body = _Body(PhantomMotion(RATE, *DEADBANDS))
    body.run(0.5, 0.0)
    v0, onset = body.v, body.t
    weight = body.run(0.4, 5.0)
    body.run(0.6 * QUIET_GAP_S, 0.0)  # the estimate's first switch pending: a flicker below the deadband
    weight += body.run(0.4, 5.0)
    assert body.switch(onset) == pytest.approx(weight, rel=1e-9)
    assert body.v == pytest.approx(v0, abs=1e-12)
    body.run(2 * QUIET_GAP_S, 0.0)
    body.run(0.2, 4.0)
    assert body.switch(onset) == 0.0
    second = body.t
    other = body.run(0.3, -6.0)  # another part
    assert body.switch(second) == pytest.approx(other, rel=1e-9)


def test_an_input_below_a_tenth_of_the_deadband_is_quiet() -> None:
    """The improved push phase's EMA tail never reaches zero: a residue that small must not keep the episode open."""
    body = _Body(PhantomMotion(RATE, *DEADBANDS))
    onset = body.t
    weight = body.run(0.5, 5.0)
    residue = body.run(2 * QUIET_GAP_S, 0.09 * DEADBANDS[0]) / 2  # up to the gap's end
    body.run(0.25, 8.0)
    assert body.switch(onset) == pytest.approx(weight + residue, rel=0.01)
