"""Online identification beside ``control run``'s loop (issue 17, ``controller.online_identification``). Thread I/O.

The loop's side is :meth:`OnlineIdentification.feed`, once per logged period: one tuple appended to a deque (the
flange rotation, its measured twist, the raw wrench, the emulated body's pose and twist). Paced by the wall clock
(a real robot, ``control fake-ur``, ``--realtime``) a worker thread drains
the deque, forms the causal accelerations (:class:`ident.online_motion.CentredSlope`, on the measured twist for the
regressor and on the body's commanded twist for the instrument), and runs :class:`ident.online.
OnlineInertialEstimator`; its solves (milliseconds) never run in the loop's period. The worker holds the GIL only in
short stretches: the process's switch interval is lowered to :data:`SWITCH_INTERVAL_S` for the run, so the loop
waits at most about that long when it wants the interpreter back. Unpaced (the simulator's own time) the samples
are processed in the loop at once: the run is then deterministic (with a thread, when an estimate is ready would
depend on the machine's load).

What the controller takes (:meth:`OnlineIdentification.take`, in the loop, cheap): the newest estimate when

* its mass is ``determined`` (``ident fit``'s verdict on the online 1σ); the CoM components and the inertia are
  taken where determined, else the controller's are kept; the body so formed is physically consistent; and
* it differs significantly from the body the controller runs: ``|m' − m| > SIGNIFICANCE·σ_m`` or, for a determined
  CoM component, ``|c'_i − c_i| > SIGNIFICANCE·σ_ci``.

A quantity the recent data do not determine keeps the controller's value (the estimator holds it). The switch
itself is :meth:`control.law.controller.AdmittanceController.change_payload` (no jump, momentum conserved, the new
body's gravity out of the reading).
"""

from __future__ import annotations

import collections
import math
import sys
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control.payload import InertialParams, gravity_wrench
from ident.online import OnlineEstimate, OnlineInertialEstimator, OnlineSettings
from ident.online_motion import CentredSlope
from ident.synthetic import PAPER_NOISE_STD
from ident.verdicts import DETERMINED
from trajectories.frames import rotvec_to_matrix

SIGNIFICANCE = 3.0
"""A new estimate is taken when it differs from the controller's body by more than this many 1σ."""
CHANGE_PERSIST_S = 1.0
"""Set-aside data lasting this long mean a new payload (s): longer than a push's contact (the paper's shoves keep the
conditioner's counter up for about 0.5 s), so a push is not taken for a change."""
REWIND_WINDOW_S = 5.0
"""Updates within this long after a detected change's onset take back the motion since the onset (s)."""
SWITCH_INTERVAL_S = 2e-4
"""The interpreter's thread switch interval during a run with online identification (s; Python's default 5 ms)."""
LOG_FIELDS: tuple[tuple[str, int], ...] = (("online_mass", 1), ("online_com", 3), ("online_mass_std", 1),
                                           ("online_com_std", 3), ("online_changes", 1), ("payload_mass", 1))
"""Log columns with online identification: the estimator's current m (kg), c (m, {T}) and their 1σ (NaN: not
determined), the payload changes it detected, and the mass the controller runs."""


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


PRIOR_REL_STD = (0.1, 0.1, 0.5)
"""Prior 1σ on the configured body, relative: mass, first moment (of ``m·max(|c|, 2 cm)``), inertia (of its largest
moment). The config is ``ident fit``'s answer: a fair start, which the data overrule (a large misfit is a change)."""
PRIOR_BIAS_STD = (1.0, 0.1)
"""Prior 1σ of the sensor bias from the reading at rest (N, N·m): the configured body's error is in it."""


def prior_from_rest(payload: InertialParams, rest_pose: NDArray[np.float64], rest_raw_wrench: NDArray[np.float64]
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The estimator's prior: the sensor bias in {T} that the raw reading at rest implies for the configured body,
    ``b_T = blockdiag(Rᵀ, Rᵀ)(w_raw − [m g, (R c) × m g])``, and the 1σ of θ (:data:`PRIOR_REL_STD`,
    :data:`PRIOR_BIAS_STD`)."""
    rot = rotvec_to_matrix(np.asarray(rest_pose, dtype=float)[3:])
    resid = np.asarray(rest_raw_wrench, dtype=float) - gravity_wrench(payload.mass, payload.com, rot)
    bias = np.concatenate([rot.T @ resid[:3], rot.T @ resid[3:]])
    m, (rm, rh, ri) = payload.mass, PRIOR_REL_STD
    h = rh * m * max(float(np.linalg.norm(payload.com)), 0.02)
    i = ri * float(np.max(np.linalg.eigvalsh(payload.inertia)))
    std = np.array([rm * m, h, h, h, i, i, i, i, i, i] + [PRIOR_BIAS_STD[0]] * 3 + [PRIOR_BIAS_STD[1]] * 3)
    return bias, std


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


class OnlineIdentification:
    """The estimator beside the loop: :meth:`feed` per period, :meth:`take` for an accepted estimate.

    Args:
        payload: the body the controller starts with (and the estimator's prior values).
        rate_hz: the loop's rate (Hz).
        noise_std: the sensor's 1σ per {T} channel (N, N·m); default the paper's.
    """

    def __init__(self, payload: InertialParams, rate_hz: float, rest_pose: NDArray[np.float64],
                 rest_raw_wrench: NDArray[np.float64], noise_std: NDArray[np.float64] = PAPER_NOISE_STD,
                 threaded: bool = True) -> None:
        self.rate = float(rate_hz)
        self.controller_payload = payload
        settings = OnlineSettings(self.rate, np.asarray(noise_std, dtype=float), change_persist_s=CHANGE_PERSIST_S)
        bias, std = prior_from_rest(payload, rest_pose, rest_raw_wrench)
        self.estimator = OnlineInertialEstimator(settings, payload, bias, std)
        self._measured = CentredSlope(1.0 / self.rate)
        self._commanded = CentredSlope(1.0 / self.rate)
        self._queue: collections.deque[tuple[Any, ...]] = collections.deque()
        self._latest: OnlineEstimate | None = None
        self._taken_changes = 0
        self._times: list[float] = []  # robot time of every sample given to the estimator, in order
        self.updates: list[PayloadUpdate] = []
        self._wake = threading.Event()
        self._done = threading.Event()
        self._thread: threading.Thread | None = None
        if threaded:
            self._switch = sys.getswitchinterval()
            sys.setswitchinterval(SWITCH_INTERVAL_S)
            self._thread = threading.Thread(target=self._run, name="online-identification", daemon=True)
            self._thread.start()

    # ------------------------------------------------------------------------------------------- loop side
    def feed(self, t: float, tcp_pose: NDArray[np.float64], tcp_speed: NDArray[np.float64],
             raw_wrench: NDArray[np.float64], model_pose: tuple[float, ...], model_velocity: tuple[float, ...],
             model_angular_velocity: tuple[float, ...], contact: bool) -> None:
        """One period's sample (world axes; the raw wrench not payload-compensated, N and N·m); ``contact``: the
        conditioner sees something on the mock-up (a push, or a new body's weight)."""
        self._queue.append((t, tcp_pose, tcp_speed, raw_wrench, model_pose, model_velocity, model_angular_velocity,
                            contact))
        if self._thread is None:  # unthreaded (the unpaced simulator): at once, so the run is deterministic
            self._drain()
        elif len(self._queue) >= 8:
            self._wake.set()

    def take(self, t: float) -> tuple[InertialParams, float | None] | None:
        """The newest estimate if the controller should take it now (module docstring), else None; with it the
        robot time (s) at which the change it follows began, when this is the first update since that change."""
        est = self._latest
        if est is None or est.verdicts.get("m") != DETERMINED:
            return None
        cur = self.controller_payload
        # What the controller takes: the determined parts of the estimate, the rest of the body it runs.
        determined = [est.verdicts.get(n) == DETERMINED and math.isfinite(est.std[n]) for n in ("cx", "cy", "cz")]
        com = np.where(determined, est.params.com, cur.com)
        inertia = est.params.inertia if est.verdicts.get("inertia") == DETERMINED else cur.inertia
        new = InertialParams(est.params.mass, com, inertia)
        if not new.is_physically_consistent():
            return None
        differs = abs(new.mass - cur.mass) > SIGNIFICANCE * est.std["m"]
        for i, name in enumerate(("cx", "cy", "cz")):
            if determined[i]:
                differs = differs or abs(new.com[i] - cur.com[i]) > SIGNIFICANCE * est.std[name]
        if not differs:
            return None
        self.updates.append(PayloadUpdate(t, float(new.mass), tuple(float(x) for x in new.com),  # type: ignore[arg-type]
                                          float(est.std["m"]),
                                          tuple(float(est.std[n]) for n in ("cx", "cy", "cz")),  # type: ignore[arg-type]
                                          dict(est.verdicts), float(cur.mass)))
        self.controller_payload = new
        # The change's onset goes with every update that follows it within REWIND_WINDOW_S: until the new body is
        # fully taken its weight keeps reading as a push, and the motion it gave the model is taken back each time.
        onset = None
        if est.changes > 0 and 0 <= est.change_onset_sample < len(self._times):
            t_on = self._times[est.change_onset_sample]
            if self._times[-1] - t_on <= REWIND_WINDOW_S:
                onset = t_on
        self._taken_changes = est.changes
        return new, onset

    def columns(self) -> dict[str, Any]:
        """This period's :data:`LOG_FIELDS` values."""
        est = self._latest
        if est is None:
            nan3 = (math.nan,) * 3
            return {"online_mass": math.nan, "online_com": nan3, "online_mass_std": math.nan, "online_com_std": nan3,
                    "online_changes": 0.0, "payload_mass": self.controller_payload.mass}
        return {"online_mass": est.params.mass, "online_com": est.params.com, "online_mass_std": est.std["m"],
                "online_com_std": (est.std["cx"], est.std["cy"], est.std["cz"]),
                "online_changes": float(est.changes), "payload_mass": self.controller_payload.mass}

    def status(self) -> str:
        """A few characters for the live status line."""
        est = self._latest
        if est is None:
            return "ident …"
        s = est.std["m"]
        sigma = f"±{s:.2f}" if math.isfinite(s) else " (not determined)"
        return f"ident m {est.params.mass:.2f}{sigma} kg, run {self.controller_payload.mass:.2f} kg"

    def close(self) -> None:
        """Stop the worker (it finishes the samples queued) and restore the switch interval."""
        if self._thread is None:
            return
        self._done.set()
        self._wake.set()
        self._thread.join(timeout=5.0)
        sys.setswitchinterval(self._switch)

    # ------------------------------------------------------------------------------------------ the worker
    def _run(self) -> None:
        while True:
            self._wake.wait(0.05)
            self._wake.clear()
            self._drain()
            if self._done.is_set():
                self._drain()
                return

    def _drain(self) -> None:
        queue = self._queue
        while queue:
            t, pose, speed, raw, mpose, mv, mw, contact = queue.popleft()
            rot = rotvec_to_matrix(pose[3:])
            got = self._measured.push(np.asarray(speed, dtype=float), (rot, np.asarray(speed[3:], dtype=float),
                                                                        np.asarray(raw, dtype=float), contact, t))
            ref = self._commanded.push(np.array(tuple(mv) + tuple(mw)),
                                       (rotvec_to_matrix(mpose[3:]), np.array(mw, dtype=float)))
            if got is None or ref is None:
                continue
            (acc, (r, om, w, touched, t_c)), (acc_z, (r_z, om_z)) = got, ref
            self._times.append(t_c)
            if self.estimator.add(r, acc[:3], om, acc[3:], w, instrument=(r_z, acc_z[:3], om_z, acc_z[3:]),
                                  contact=touched):
                self._latest = self.estimator.estimate
