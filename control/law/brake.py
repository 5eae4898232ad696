"""The singularity brake of the admittance law (paper Eq. 16). Pure, deterministic, no I/O."""

from __future__ import annotations

import math
from typing import Sequence

from control.config import ControllerParams
from trajectories.ur10e import UR10eModel


def _zone(margin: float, start: float, stop: float) -> float:
    """1 at ``margin ≥ start``, 0 at ``margin ≤ stop``, linear between (rad)."""
    if margin >= start:
        return 1.0
    if margin <= stop:
        return 0.0
    return (margin - stop) / (start - stop)


def brake_factor(q: Sequence[float], qd: Sequence[float], params: ControllerParams) -> float:
    """Singularity brake β (Eq. 16): ``β = min(β_vel, β_elbow, β_wrist) ∈ [0, 1]``.

    * ``β_vel``: 1 at ``‖q̇‖ ≤ 0.6 rad/s``, 0 at ``‖q̇‖ ≥ 1.5 rad/s``, linear between (``brake_joint_speed``).
    * ``β_elbow``: on the elbow q3's distance from its straight-arm singularities 0 and ±π
      (:meth:`UR10eModel.elbow_margin`): 1 beyond 0.12 rad, 0 within 0.05 rad, linear between (``brake_zone``).
    * ``β_wrist``: the same on wrist q5's distance from 0 and ±π (:meth:`UR10eModel.wrist_margin`).

    A non-finite joint reading gives β = 0 (stop rather than move on bad data).
    """
    s2 = 0.0
    for x in qd:
        s2 += x * x
    speed = math.sqrt(s2)
    lo, hi = params.brake_joint_speed
    if speed <= lo:
        b_vel = 1.0
    elif speed >= hi:
        b_vel = 0.0
    else:
        b_vel = (hi - speed) / (hi - lo)
    start, stop = params.brake_zone
    b = min(b_vel, _zone(UR10eModel.elbow_margin(q), start, stop), _zone(UR10eModel.wrist_margin(q), start, stop))
    return b if b >= 0.0 else 0.0  # NaN → 0
