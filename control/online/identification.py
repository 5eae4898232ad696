"""Online identification beside ``control run``'s loop (``controller.online_identification``): the loop's
side. Process I/O through :mod:`control.online.process` when paced; none otherwise.

Per logged period :meth:`OnlineIdentification.feed` hands the estimator one record
(:func:`control.online.estimation.fill_record`: the flange pose and measured twist, the raw wrench, the contact flag). Paced by the wall clock (a real robot, ``control fake-ur``,
``--realtime``) the record goes into a shared-memory ring and the estimator runs in a process of its own
(:class:`control.online.process.EstimatorProcess`); the loop polls a shared slot for its newest estimate and never
waits for it. Unpaced (the simulator's own time) :class:`control.online.estimation.EstimationCore` runs in the loop at
once, so the run is deterministic (with a process, when an estimate arrives would depend on the machine's load).
Both run the same core on the same records: the same estimates (``tests/test_online_process.py``).

What the controller takes (:meth:`OnlineIdentification.take`, in the loop, cheap): the newest estimate when

* its mass is ``determined`` (``ident fit``'s verdict on the online 1σ), or ``weak`` with a 1σ under
  :data:`WEAK_TAKEN_REL` of it; the CoM components and the inertia are taken where determined, else the
  controller's are kept; the body so formed is physically consistent; and
* it differs significantly from the body the controller runs: ``|m' − m| > SIGNIFICANCE·σ_m`` or, for a determined
  CoM component, ``|c'_i − c_i| > SIGNIFICANCE·σ_ci``.

What the mass is known from: at one orientation with pushes set aside, ``m·g`` and the sensor bias along gravity
read the same, so the estimate's σ_m rests on the prior (the configured body, and the bias the reading at rest
implies for it): it measures a *change* against the configured body (a grasped part), not a wrong configured mass.
The 1σ of m from the recent data alone (``online_mass_std_data``) says which: when its verdict is "not determined"
the status line adds "vs config" and the sidecar's ``online_identification.absolute_mass`` says so at the end.
When the data alone contradict the configured mass (more than 4σ apart for 1 s,
:meth:`ident.online.OnlineInertialEstimator._check_prior`), the estimator drops the prior and the data decide; the
switch is then told the body that was on the sensor at the bias calibration, so that the bias's share of its weight
is not subtracted twice.

A quantity the recent data do not determine keeps the controller's value (the estimator holds it). The switch
itself is :meth:`control.law.controller.AdmittanceController.change_payload` (no jump, momentum conserved, the new
body's gravity out of the reading).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control.online.estimation import (AT_CHANGES, AT_COM, AT_MASS, AT_PRIOR_DROPPED, AT_STD, AT_VERDICTS,
                                 DETERMINED_CODE, RECORD_WIDTH, VERDICT_NAMES, EstimateView, EstimationCore,
                                 fill_record)
from control.online.process import EstimatorProcess
from control.payload import PAPER_NOISE_STD, InertialParams
from ident.verdicts import DETERMINED, verdict

SIGNIFICANCE = 3.0
"""A new estimate is taken when it differs from the controller's body by more than this many 1σ."""
WEAK_TAKEN_REL = 0.08
"""A mass that is only "weak" (1σ between 5 % and a third of it) is taken too when its 1σ is below this fraction of
it: its 3σ then stay within the ±25 % the loop is shown stable with (docs/how-it-works/sensor-correction.md: the configured mass
×0.75 and ×1.25 run to their duration), and it replaces a body more than 3σ off (a wrong configured mass)."""
REWIND_WINDOW_S = 5.0
"""Updates within this long after a detected change's onset may take back what the new weight did to the body (s;
how much: :mod:`control.online.phantom_motion`)."""
CHECK_EVERY_S = 0.25
"""How often the loop asks whether the estimator's process still runs (s of loop time)."""
LOG_FIELDS: tuple[tuple[str, int], ...] = (("online_mass", 1), ("online_com", 3), ("online_mass_std", 1),
                                           ("online_com_std", 3), ("online_mass_std_data", 1), ("online_changes", 1),
                                           ("payload_mass", 1))
"""Log columns with online identification: the estimator's current m (kg), c (m, {T}) and their 1σ (NaN: not
determined), the 1σ of m from the recent data alone (kg: the absolute mass; the other σ_m leans on the configured
body), the payload changes it detected, and the mass the controller runs."""


@dataclass(frozen=True)
class PayloadUpdate:
    """One estimate the controller took (the sidecar's ``payload_updates``)."""

    t: float  # s since the loop's start
    mass: float
    com: tuple[float, float, float]
    mass_std: float
    com_std: tuple[float, float, float]
    verdicts: dict[str, str]
    previous_mass: float

    def as_dict(self) -> dict[str, Any]:
        return {"t_s": self.t, "mass": self.mass, "com": list(self.com), "mass_std": _finite(self.mass_std),
                "com_std": [_finite(x) for x in self.com_std], "verdicts": dict(self.verdicts),
                "previous_mass": self.previous_mass}


_VERDICT = {name: AT_VERDICTS + i for i, name in enumerate(VERDICT_NAMES)}
"""Where each verdict's code is in a packed estimate."""


def absolute_mass_verdict(packed: list[float]) -> str:
    """``ident fit``'s verdict on the mass from the recent data alone (a packed estimate's ``m_data`` 1σ): "not
    determined" means the estimate's mass is known relative to the configured body only (module docstring)."""
    return verdict(packed[AT_STD + 4], packed[AT_MASS])


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


class OnlineIdentification:
    """The estimator beside the loop: :meth:`feed` per period, :meth:`take` for an accepted estimate.

    Args:
        payload: the body the controller starts with (and the estimator's prior values).
        rate_hz: the loop's rate (Hz).
        rest_pose, rest_raw_wrench: the flange pose and the raw wrench at rest (the prior on the sensor bias).
        noise_std: the sensor's 1σ per {T} channel (N, N·m); default the paper's.
        in_process: run the estimator in a process of its own (paced loops); else in the loop.
        residual_drag: the configured residual drag (N·s/m), the prior of the estimator's drag parameter.
    """

    def __init__(self, payload: InertialParams, rate_hz: float, rest_pose: NDArray[np.float64],
                 rest_raw_wrench: NDArray[np.float64], noise_std: NDArray[np.float64] = PAPER_NOISE_STD,
                 in_process: bool = True, residual_drag: float = 0.0) -> None:
        self.rate = float(rate_hz)
        self.controller_payload = payload
        self._latest: list[float] | None = None  # the newest estimate, packed (EstimateView.pack)
        self._fresh = False  # _latest not judged by take yet
        self.updates: list[PayloadUpdate] = []
        self.core: EstimationCore | None = None
        self.process: EstimatorProcess | None = None
        if in_process:
            self.process = EstimatorProcess(payload, self.rate, rest_pose, rest_raw_wrench, noise_std, residual_drag)
        else:
            self.core = EstimationCore(payload, self.rate, rest_pose, rest_raw_wrench, noise_std, residual_drag)
        self._check_every = max(1, int(round(CHECK_EVERY_S * self.rate)))
        self._fed = 0
        self._t = 0.0
        self._t0 = 0.0  # robot time of the first record
        self.info: dict[str, Any] = {}

    # ------------------------------------------------------------------------------------------- loop side
    def feed(self, t: float, tcp_pose: NDArray[np.float64], tcp_speed: NDArray[np.float64],
             raw_wrench: NDArray[np.float64], contact: bool) -> None:
        """One period's sample (world axes; the raw wrench not payload-compensated, N and N·m); ``contact``: the
        conditioner sees something on the mock-up (a push, or a new body's weight)."""
        sample = (t, tcp_pose, tcp_speed, raw_wrench, contact)
        if self._fed == 0:
            self._t0 = t
        self._fed += 1
        self._t = t
        if self.core is not None:
            record = np.empty(RECORD_WIDTH)
            fill_record(record, *sample)
            if self.core.add(record):
                assert self.core.view is not None
                self._latest, self._fresh = self.core.view.pack().tolist(), True
            return
        process = self.process
        assert process is not None
        if process.died is not None:
            return
        process.put(*sample)
        packed = process.poll()
        if packed is not None:
            self._latest, self._fresh = packed, True
        if self._fed % self._check_every == 0:
            process.check(t)

    def take(self, t: float) -> tuple[InertialParams, float | None, tuple[float, float, float, float]] | None:
        """The newest estimate if the controller should take it now (module docstring), else None; with it the
        robot time (s) at which the change it follows began (within :data:`REWIND_WINDOW_S`, else None), and the
        estimate of the body that was on the sensor at the start, ``(m, c)`` (kg, m in {T}: the bias was calibrated
        with it)."""
        v = self._latest
        if not self._fresh or v is None:  # the same estimate gives the same answer: judged once
            return None
        self._fresh = False
        # The test on the σ first, on the packed floats: most estimates stop here, cheaply, in the loop's period.
        if v[_VERDICT["m"]] != DETERMINED_CODE and not v[AT_STD] < WEAK_TAKEN_REL * v[AT_MASS]:
            return None
        cur = self.controller_payload
        determined = [v[_VERDICT[n]] == DETERMINED_CODE and math.isfinite(v[AT_STD + 1 + i])
                      for i, n in enumerate(("cx", "cy", "cz"))]
        differs = abs(v[AT_MASS] - cur.mass) > SIGNIFICANCE * v[AT_STD]
        for i in range(3):
            differs = differs or (determined[i] and
                                  abs(v[AT_COM + i] - cur.com[i]) > SIGNIFICANCE * v[AT_STD + 1 + i])
        if not differs:
            return None
        # What the controller takes: the determined parts of the estimate, the rest of the body it runs.
        est = EstimateView.unpack(np.array(v))
        com = np.where(determined, est.params.com, cur.com)
        inertia = est.params.inertia if est.verdicts.get("inertia") == DETERMINED else cur.inertia
        new = InertialParams(est.params.mass, com, inertia)
        if not new.is_physically_consistent():
            return None
        self.updates.append(PayloadUpdate(t, float(new.mass), tuple(float(x) for x in new.com),  # type: ignore[arg-type]
                                          float(est.std["m"]),
                                          tuple(float(est.std[n]) for n in ("cx", "cy", "cz")),  # type: ignore[arg-type]
                                          dict(est.verdicts), float(cur.mass)))
        self.controller_payload = new
        # The change's onset goes with every update that follows it within REWIND_WINDOW_S: until the new body is
        # fully taken its weight keeps reading as a push; control.online.phantom_motion says how much of the motion since
        # the onset that was (a push after the weight stopped passing the conditioner is kept).
        onset = None
        if est.changes > 0 and math.isfinite(est.onset_t) and est.last_t - est.onset_t <= REWIND_WINDOW_S:
            onset = est.onset_t
        return new, onset, est.first_body

    def columns(self) -> dict[str, Any]:
        """This period's :data:`LOG_FIELDS` values."""
        v = self._latest
        if v is None:
            nan3 = (math.nan,) * 3
            return {"online_mass": math.nan, "online_com": nan3, "online_mass_std": math.nan, "online_com_std": nan3,
                    "online_mass_std_data": math.nan, "online_changes": 0.0,
                    "payload_mass": self.controller_payload.mass}
        return {"online_mass": v[AT_MASS], "online_com": v[AT_COM:AT_COM + 3], "online_mass_std": v[AT_STD],
                "online_com_std": v[AT_STD + 1:AT_STD + 4], "online_mass_std_data": v[AT_STD + 4],
                "online_changes": v[AT_CHANGES], "payload_mass": self.controller_payload.mass}

    def status(self) -> str:
        """A few characters for the live status line."""
        if self.process is not None and self.process.died is not None:
            return "ident DIED (last estimate kept)"
        v = self._latest
        if v is None:
            return "ident …"
        s = v[AT_STD]
        sigma = f"±{s:.2f}" if math.isfinite(s) else " (not determined)"
        relative = "" if absolute_mass_verdict(v) == DETERMINED else " vs config"
        if math.isfinite(v[AT_PRIOR_DROPPED]):
            relative += " (config contradicted)"
        return f"ident m {v[AT_MASS]:.2f}{sigma} kg{relative}, run {self.controller_payload.mass:.2f} kg"

    def close(self) -> dict[str, Any]:
        """At the stop (after the robot's): the estimator's process takes its last records and ends; returns the
        sidecar's ``online_identification`` entry (where it ran, whether it died)."""
        if self.process is None:
            self.info = {"estimator": "ran in the loop (unpaced)", "records_sent": self._fed,
                         "records_taken": self._fed, "records_lost": 0}
        elif not self.info:
            self.info = self.process.close(self._t)
        last = self.process.latest if self.process is not None and self.process.latest else self._latest
        if last is not None:
            self.info["absolute_mass"] = absolute_mass_verdict(last)
            if math.isfinite(last[AT_PRIOR_DROPPED]):
                # robot time since the loop's start, as payload_updates' t_s
                self.info["configured_body_contradicted_at_s"] = last[AT_PRIOR_DROPPED] - self._t0
        return self.info
