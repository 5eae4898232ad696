"""The estimating side of ``control run``'s online identification: one record per control period in, the
current estimate out. It runs in the loop when the loop is unpaced (the simulator's own time: the run is then
deterministic) and in a process of its own when paced (:mod:`control.online.process`); both run this class on
the same float64 records, so they give the same estimates bit for bit. Pure computation: no I/O.

A record (:data:`RECORD_WIDTH` floats, :func:`fill_record`): robot time ``t`` (s), the flange pose and measured
twist (world, m, rad, m/s, rad/s), the raw wrench (world axes, about the TCP, not payload-compensated: N, N·m),
and a contact flag (the conditioner sees something on the mock-up).

The residual drag (the reading carries ``−k·v`` on the force, ``v`` the flange's measured velocity, world) is a
parameter of the estimator (:data:`ident.online.DRAG`), with the configured ``controller.push_phase.residual_drag``
(what ``ident fit --coast`` identifies) as its prior, 10 % 1σ, or 0 ± 20 N·s/m when none is configured. In a coast
whose speed decays exponentially, ``a = −v/τ``, the drag reads exactly as a mass ``k·τ`` (8 N·s/m over τ ≈ 2 s is
16 kg): without the term the fit took it for a new payload; with it, the mass from coasts is only as well known as
the drag, and the σ say so.

Per record: the causal accelerations (:class:`trajectories.numerics.centred_slope.CentredSlope` on the measured twist), then
:class:`ident.online.OnlineInertialEstimator`. The instrument is the same measured motion one whole slope window
earlier (``2h + 1`` samples): its speed noise is disjoint from the regressor's, so it removes the attenuation bias
as the instrumental-variable form needs, and it follows the arm. The emulated body's commanded motion, the
instrument before, does not: it leads the arm by the servo's lag and jumps at a payload switch, and on grasp_x
that weak instrument let unidentified directions wander into the CoM (z-scores up to 128, the CoM 7 mm off on
average 3 s after the part; with the lagged instrument 99 % of |z| < 2 and 0.8 mm). After a gap in the records
(lost by a reader that fell behind) the slope and the instrument's history restart, so none straddles it.

The estimate is handed out as :class:`EstimateView` (what the loop needs: the body, its 1σ, the verdicts, the
changes detected and when the last began), which packs into :data:`VIEW_WIDTH` floats for the shared slot.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from control.payload import InertialParams, gravity_wrench
from ident.online import OnlineInertialEstimator, OnlineSettings
from trajectories.numerics.centred_slope import CentredSlope, half_window_for
from ident.verdicts import DETERMINED, INERTIA_ENTRIES, NOT_DETERMINED, WEAK
from trajectories.frames import rotvec_to_matrix

CHANGE_PERSIST_S = 1.0
"""Set-aside data lasting this long mean a new payload (s): longer than a push's contact (the paper's shoves keep the
conditioner's counter up for about 0.5 s), so a push is not taken for a change."""
ONSET_MEMORY_S = 10.0
"""How far back the time of a sample is kept (s), to date a detected change's onset: longer than any rewind."""
PRIOR_REL_STD = (0.1, 0.1, 0.5)
"""Prior 1σ on the configured body, relative: mass, first moment (of ``m·max(|c|, 2 cm)``), inertia (of its largest
moment). The config is ``ident fit``'s answer: a fair start, which the data overrule (a large misfit is a change)."""
PRIOR_BIAS_STD = (1.0, 0.1)
"""Prior 1σ of the sensor bias from the reading at rest (N, N·m): the configured body's error is in it."""

RECORD_FIELDS: tuple[tuple[str, int], ...] = (("t", 1), ("tcp_pose", 6), ("tcp_speed", 6), ("raw_wrench", 6),
                                              ("contact", 1))
RECORD_WIDTH = sum(n for _, n in RECORD_FIELDS)
"""Floats per record (module docstring)."""

STD_NAMES = ("m", "cx", "cy", "cz", "m_data")
"""The 1σ an estimate carries: m (kg), c (m), and m from the recent data alone (kg,
:meth:`ident.online.OnlineInertialEstimator.data_mass_std`)."""
VERDICT_NAMES = ("m", "cx", "cy", "cz", "com", *(name for _, _, name in INERTIA_ENTRIES), "inertia")
_VERDICT_CODES = (DETERMINED, WEAK, NOT_DETERMINED)
VIEW_WIDTH = 1 + 3 + 6 + len(STD_NAMES) + len(VERDICT_NAMES) + 4 + 4 + 1
"""Floats of a packed :class:`EstimateView`: m, c, the six entries of I_c, the 1σ, the verdict codes, changes,
onset time, newest sample's time, records taken, the first body's m and c, when the prior was dropped."""
AT_MASS, AT_COM, AT_STD = 0, 1, 10
AT_VERDICTS = AT_STD + len(STD_NAMES)
AT_CHANGES = AT_VERDICTS + len(VERDICT_NAMES)
AT_PRIOR_DROPPED = VIEW_WIDTH - 1
"""Where :meth:`EstimateView.pack` puts m, c (3), the 1σ (in :data:`STD_NAMES` order), the verdict codes (in
:data:`VERDICT_NAMES` order), the change count and when the prior was dropped: the loop reads these straight from the packed floats, so that
an estimate it does not take costs it no unpacking."""
DETERMINED_CODE = float(_VERDICT_CODES.index(DETERMINED))
"""The packed code of a ``determined`` verdict."""


def fill_record(out: NDArray[np.float64], t: float, tcp_pose: object, tcp_speed: object, raw_wrench: object,
                contact: bool) -> None:
    """Write one period's record (module docstring; each vector any sequence of floats) into ``out``, in place."""
    out[0] = t
    out[1:7] = tcp_pose
    out[7:13] = tcp_speed
    out[13:19] = raw_wrench
    out[19] = contact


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


@dataclass(frozen=True)
class EstimateView:
    """The estimate as the loop sees it. ``std``: 1σ of :data:`STD_NAMES`, NaN when not determined (held);
    ``onset_t``: robot time (s) at which the last detected change began, NaN if none or no longer known;
    ``last_t``: robot time of the newest sample learnt; ``records``: records the estimator has taken;
    ``first_body``: ``(m, c_x, c_y, c_z)`` (kg, m, {T}) of the body on the sensor at the start, as now estimated
    (:attr:`ident.online.OnlineEstimate.first_body`): what the bias at rest was calibrated with;
    ``prior_dropped_t``: robot time (s) at which the data alone contradicted the configured body and its prior was
    dropped, NaN if never."""

    params: InertialParams
    std: dict[str, float]
    verdicts: dict[str, str]
    changes: int
    onset_t: float
    last_t: float
    records: int
    first_body: tuple[float, float, float, float]
    prior_dropped_t: float = math.nan

    def pack(self) -> NDArray[np.float64]:
        """:data:`VIEW_WIDTH` floats (a verdict absent: code −1)."""
        p = self.params
        inertia = [p.inertia[i, j] for i, j, _ in INERTIA_ENTRIES]
        codes = [float(_VERDICT_CODES.index(self.verdicts[n])) if n in self.verdicts else -1.0 for n in VERDICT_NAMES]
        std = [self.std.get(n, math.nan) for n in STD_NAMES]
        return np.array([p.mass, *p.com, *inertia, *std, *codes, self.changes, self.onset_t, self.last_t,
                         self.records, *self.first_body, self.prior_dropped_t], dtype=float)

    @classmethod
    def unpack(cls, values: NDArray[np.float64]) -> "EstimateView":
        """Inverse of :meth:`pack`."""
        v = np.asarray(values, dtype=float).tolist()
        inertia = np.zeros((3, 3))
        for k, (i, j, _) in enumerate(INERTIA_ENTRIES):
            inertia[i, j] = inertia[j, i] = v[4 + k]
        k = 10
        std = dict(zip(STD_NAMES, v[k:k + len(STD_NAMES)]))
        k += len(STD_NAMES)
        verdicts = {n: _VERDICT_CODES[int(c)] for n, c in zip(VERDICT_NAMES, v[k:k + len(VERDICT_NAMES)]) if c >= 0}
        k += len(VERDICT_NAMES)
        changes, onset_t, last_t, records = v[k:k + 4]
        first = v[k + 4:k + 8]
        return cls(InertialParams(v[0], v[1:4], inertia), std, verdicts, int(changes), onset_t, last_t, int(records),
                   (first[0], first[1], first[2], first[3]), v[k + 8])


class EstimationCore:
    """Records in (:meth:`add`), :class:`EstimateView` out (:attr:`view`).

    Args:
        payload: the body the controller starts with (the prior's values).
        rate_hz: the loop's rate (Hz).
        rest_pose, rest_raw_wrench: the flange pose and raw wrench at rest (the bias prior, :func:`prior_from_rest`).
        noise_std: the sensor's 1σ per {T} channel (N, N·m).
        residual_drag: the configured ``k`` (N·s/m) of the reading's ``−k·v``, the prior of the estimator's drag
            (module docstring); 0: none configured.
    """

    def __init__(self, payload: InertialParams, rate_hz: float, rest_pose: NDArray[np.float64],
                 rest_raw_wrench: NDArray[np.float64], noise_std: NDArray[np.float64],
                 residual_drag: float = 0.0) -> None:
        rate = float(rate_hz)
        settings = OnlineSettings(rate, np.asarray(noise_std, dtype=float), change_persist_s=CHANGE_PERSIST_S)
        bias, std = prior_from_rest(payload, rest_pose, rest_raw_wrench)
        self.estimator = OnlineInertialEstimator(settings, payload, bias, std, drag=float(residual_drag))
        h = half_window_for(rate)
        self._measured = CentredSlope(1.0 / rate, h)
        # The instrument: the measured motion one whole slope window earlier (its speed noise is disjoint).
        self._earlier: collections.deque[tuple[object, ...]] = collections.deque(maxlen=2 * h + 2)
        self._times: collections.deque[float] = collections.deque(maxlen=int(ONSET_MEMORY_S * rate) + 1)
        self._learnt = 0  # samples handed to the estimator (its sample index of a change's onset counts these)
        self._prior_dropped_t = math.nan
        self.records = 0
        self.view: EstimateView | None = None

    def gap(self) -> None:
        """Records were lost: restart the slope and the instrument's history, so that none straddles the gap."""
        self._measured.reset()
        self._earlier.clear()

    def add(self, record: NDArray[np.float64]) -> bool:
        """One record (module docstring); True when the estimate changed (:attr:`view` is new)."""
        self.records += 1
        record = np.array(record, dtype=float)  # its slices wait in the slope's window: never the caller's buffer
        t = float(record[0])
        pose, speed, raw = record[1:7], record[7:13], record[13:19]
        contact = bool(record[19])
        rot = rotvec_to_matrix(pose[3:])
        got = self._measured.push(speed, (rot, speed[3:], raw, contact, t, speed[:3]))
        if got is None:
            return False
        acc, (r, om, w, touched, t_c, v) = got
        self._earlier.append((r, acc[:3], om, acc[3:], v))
        if len(self._earlier) < self._earlier.maxlen:  # type: ignore[operator]
            return False
        self._times.append(t_c)
        self._learnt += 1
        z_r, z_a, z_om, z_al, z_v = self._earlier[0]
        if not self.estimator.add(r, acc[:3], om, acc[3:], w, instrument=(z_r, z_a, z_om, z_al), contact=touched,
                                  velocity=v, instrument_velocity=z_v):
            return False
        self.view = self._make_view()
        return True

    def _make_view(self) -> EstimateView:
        est = self.estimator.estimate
        onset = math.nan
        back = self._learnt - est.change_onset_sample  # samples since the onset, newest is 1
        if est.changes > 0 and est.change_onset_sample >= 0 and 0 < back <= len(self._times):
            onset = self._times[-back]
        if est.prior_dropped_sample >= 0 and math.isnan(self._prior_dropped_t):
            back = self._learnt - est.prior_dropped_sample
            self._prior_dropped_t = self._times[-min(max(back, 1), len(self._times))]
        first = est.first_body if est.first_body is not None else est.params
        view = EstimateView(est.params, {**est.std, "m_data": est.mass_std_data}, dict(est.verdicts), est.changes,
                            onset, self._times[-1], self.records, (float(first.mass), *first.com.tolist()),
                            self._prior_dropped_t)
        return EstimateView.unpack(view.pack())  # what the slot carries: the two paths then agree bit for bit
