"""The scenario's faults on the simulated UR10e: when each is active and what it does. Pure computation, no I/O.

Kinds (``control.config.Fault``; times in s of simulated time, compared with a 1 ns slack so "0.3 s" is tick 150):

* ``protective_stop`` at ``start_s``: one protective stop;
* ``disconnect`` at ``start_s``: the link drops (readouts freeze, the robot stops); with ``duration_s > 0`` it comes
  back after that long (readouts live again; the stopped motion does not resume);
* ``nan_wrench`` / ``missing_wrench`` over ``[start_s, start_s + duration_s)``: the wrench reads NaN / repeats the
  last sample (the sensor stops delivering: stale, not NaN);
* ``spike_burst`` over the window: a spike of ``magnitude`` N (torque scaled like the sensor's spikes) every tick;
* ``late_cycles`` over the window: every control period takes ``magnitude`` s longer.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from control.config import Fault
from control.robot.sim.sensor_artefacts import unit_pair

TIME_EPS = 1e-9  # s: scenario times are compared with this slack

PROTECTIVE_STOP = "protective_stop"
DISCONNECT = "disconnect"
RECONNECT = "reconnect"


class FaultSchedule:
    """The faults of one scenario, with what has fired so far.

    Args:
        faults: the scenario's faults.
        rng: the stream that draws spike-burst directions.
    """

    def __init__(self, faults: Sequence[Fault], rng: np.random.Generator) -> None:
        self._faults: tuple[Fault, ...] = tuple(faults)
        self._rng = rng
        self._by_type: dict[str, tuple[Fault, ...]] = {
            k: tuple(f for f in self._faults if f.type == k) for k in {f.type for f in self._faults}}
        self.wrench_faults = any(f.type in ("nan_wrench", "missing_wrench", "spike_burst") for f in self._faults)
        self.event_faults = any(f.type in (PROTECTIVE_STOP, DISCONNECT) for f in self._faults)
        self.flush_faults = any(f.type in (DISCONNECT, "missing_wrench") for f in self._faults)
        self._fired: set[int] = set()
        self._restored: set[int] = set()
        self._last_raw = np.zeros(6)
        self._last_force = np.zeros(6)

    def events(self, t: float) -> list[tuple[str, str]]:
        """The events due at the tick at ``t``, in scenario order: ``(PROTECTIVE_STOP, reason)``, ``(DISCONNECT, "")``
        or ``(RECONNECT, "")``; each fires once."""
        out: list[tuple[str, str]] = []
        for i, f in enumerate(self._faults):
            if t < f.start_s - TIME_EPS:
                continue
            if i in self._fired and f.type != DISCONNECT:
                continue
            if f.type == PROTECTIVE_STOP:
                self._fired.add(i)
                out.append((PROTECTIVE_STOP, f"scenario fault at {f.start_s:g} s"))
            elif f.type == DISCONNECT and i not in self._fired:
                self._fired.add(i)
                out.append((DISCONNECT, ""))
            elif f.type == DISCONNECT and f.duration_s > 0.0 and i in self._fired \
                    and i not in self._restored and t >= f.start_s + f.duration_s - TIME_EPS:
                self._restored.add(i)
                out.append((RECONNECT, ""))
        return out

    def active(self, kind: str, t: float) -> Fault | None:
        """The fault of ``kind`` whose window contains ``t``, if any."""
        for f in self._by_type.get(kind, ()):
            if f.start_s - TIME_EPS <= t < f.start_s + f.duration_s - TIME_EPS:
                return f
        return None

    def flush_needed(self, t: float, connected: bool) -> bool:
        """True when the tick at ``t`` starts a disconnect or is inside a missing-wrench window: the readings of the
        tick before must be computed first (a disconnect freezes them, a missing wrench repeats them)."""
        if connected:
            for f in self._by_type.get(DISCONNECT, ()):
                if f.start_s - TIME_EPS <= t and (f.duration_s <= 0.0 or t < f.start_s + f.duration_s - TIME_EPS):
                    return True
        return self.active("missing_wrench", t) is not None

    def late_cycle_delay(self, t: float) -> float:
        """Extra time (s) a control period takes at ``t`` under a ``late_cycles`` fault, else 0."""
        f = self.active("late_cycles", t)
        return float(f.magnitude) if f is not None else 0.0

    def spike_burst(self, t: float, spike_sizes: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """This tick's spike-burst spike in {T} (N, N·m), torque scaled as the sensor's own spikes, or None."""
        burst = self.active("spike_burst", t)
        if burst is None:
            return None
        scale = np.array([1.0] * 3 + [spike_sizes[3] / max(spike_sizes[0], 1e-9)] * 3)
        return float(burst.magnitude) * scale * unit_pair(self._rng)

    def corrupt(self, t: float, raw: NDArray[np.float64], force: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The wrench readings as a ``nan_wrench`` or ``missing_wrench`` fault leaves them."""
        if self.active("nan_wrench", t) is not None:
            raw = np.full(6, np.nan)
            force = np.full(6, np.nan)
        elif self.active("missing_wrench", t) is not None:
            raw = self._last_raw.copy()
            force = self._last_force.copy()
        self._last_raw, self._last_force = raw, force
        return raw, force
