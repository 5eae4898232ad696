"""Cycles a log missed, filled back onto the robot's sample grid. Pure math: no I/O.

A client that reads RTDE at 500 Hz on a loaded, non-real-time machine misses cycles: the log then has rows 4, 6 or
12 ms apart among the 2 ms ones (6–11 % of them through ``control fake-ur`` on this 2-core machine). The zero-phase
filter of :mod:`trajectories.numerics.filters` runs over samples, not seconds, so at every such gap it bends the position it
smooths, and the second derivative (the payload's inertial reaction) gets a spike there; a fit or a skew estimate
of the wrench against that reaction then sees errors of newtons (2 N RMS on a 3 mm, 15 Hz characterization sweep)
and a biased time skew.

:func:`fill_missed_cycles` puts every row on its cycle ``k = round((t − t₀)/h)`` (``h`` the median period) and fills
the missing cycles between two logged neighbours: positions and every other column linearly, the orientation along
the geodesic ``R(f) = R_a·exp(f·log(R_aᵀ R_b))`` (a rotation vector near π cannot be interpolated componentwise).
Logged rows are kept exactly. A log whose rows do not sit on one grid (jitter beyond a quarter period, or two rows
in one cycle) is returned unchanged.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix

GRID_TOLERANCE = 0.25
"""A row within this fraction of a period of its cycle's time counts as on the grid."""


def cycle_indices(t: ArrayLike) -> tuple[NDArray[np.int64], float] | None:
    """Each row's cycle ``k`` and the period ``h`` (s), or None when the rows are not on one grid."""
    tt = np.asarray(t, dtype=float)
    if len(tt) < 3:
        return None
    h = float(np.median(np.diff(tt)))
    if not h > 0.0:
        return None
    k = np.round((tt - tt[0]) / h).astype(np.int64)
    if np.any(np.diff(k) < 1) or np.max(np.abs(tt - tt[0] - k * h)) > GRID_TOLERANCE * h:
        return None
    return k, h


def fill_missed_cycles(t: ArrayLike, pose: ArrayLike, *columns: ArrayLike
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64], list[NDArray[np.float64]], int]:
    """``(t, pose, columns, filled)`` on the full grid; ``pose`` ``(N, 6)`` ur_rtde ``[x, y, z, rx, ry, rz]``, each
    column ``(N, …)`` row-aligned; ``filled`` the number of cycles added (0: returned as given)."""
    tt = np.asarray(t, dtype=float)
    p = np.asarray(pose, dtype=float)
    cols = [np.asarray(c, dtype=float) for c in columns]
    grid = cycle_indices(tt)
    if grid is None or grid[0][-1] + 1 == len(tt):
        return tt, p, cols, 0
    k, h = grid
    n = int(k[-1]) + 1
    full_t = tt[0] + np.arange(n) * h
    full_t[k] = tt  # logged rows keep their own timestamps
    missing = np.setdiff1d(np.arange(n), k)
    # For every missing cycle its logged neighbours a (before) and b (after), and the fraction between them.
    after = np.searchsorted(k, missing)
    a, b = k[after - 1], k[after]
    ia, ib = after - 1, after
    f = (missing - a) / (b - a)

    def linear(x: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.empty((n,) + x.shape[1:])
        out[k] = x
        w = f.reshape((-1,) + (1,) * (x.ndim - 1))
        out[missing] = (1.0 - w) * x[ia] + w * x[ib]
        return out

    full_p = linear(p)
    for j, (i0, i1, frac) in enumerate(zip(ia, ib, f)):
        r0, r1 = rotvec_to_matrix(p[i0, 3:]), rotvec_to_matrix(p[i1, 3:])
        full_p[missing[j], 3:] = matrix_to_rotvec(r0 @ rotvec_to_matrix(frac * matrix_to_rotvec(r0.T @ r1)))
    return full_t, full_p, [linear(c) for c in cols], int(len(missing))
