"""Identifiability verdicts per user-facing parameter, from the estimate and its (robust) 1σ.

Each quantity is compared with the size of what it belongs to: the mass with itself, a CoM component with the CoM
offset ``|c|`` (m), an inertia entry about the CoM with the largest principal moment (kg·m²), so that a zero
product of inertia measured to a small fraction of the body's inertia counts as determined::

    determined       σ < DETERMINED_REL · scale
    not determined   σ ≥ NOT_DETERMINED_REL · scale, σ not finite, or the parameter held (rank-deficient data)
    weak             otherwise

``inertia`` is the worst of its six entries. Pure: no I/O.
"""

from __future__ import annotations

import numpy as np

from control.payload import InertialParams
from ident.inertial import DerivedUncertainty

DETERMINED_REL = 0.05
NOT_DETERMINED_REL = 1.0 / 3.0
DETERMINED, WEAK, NOT_DETERMINED = "determined", "weak", "not determined"
_ORDER = (DETERMINED, WEAK, NOT_DETERMINED)
INERTIA_ENTRIES = ((0, 0, "Ixx"), (1, 1, "Iyy"), (2, 2, "Izz"), (0, 1, "Ixy"), (0, 2, "Ixz"), (1, 2, "Iyz"))


def verdict(std: float, scale: float) -> str:
    """One verdict from a 1σ and the scale it is judged against (same unit)."""
    if not (np.isfinite(std) and np.isfinite(scale)) or scale <= 0 or std >= NOT_DETERMINED_REL * scale:
        return NOT_DETERMINED
    return DETERMINED if std < DETERMINED_REL * scale else WEAK


def worst(verdicts: list[str]) -> str:
    return max(verdicts, key=_ORDER.index)


def parameter_verdicts(params: InertialParams, unc: DerivedUncertainty, inertia_held: bool) -> dict[str, str]:
    """``{m, cx, cy, cz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz, com, inertia}`` → verdict."""
    out = {"m": verdict(float(unc.mass_std), float(params.mass))}
    c_scale = float(np.linalg.norm(params.com))
    for i, name in enumerate(("cx", "cy", "cz")):
        out[name] = verdict(float(unc.com_std[i]), c_scale)
    out["com"] = worst([out["cx"], out["cy"], out["cz"]])
    i_scale = float(np.max(np.linalg.eigvalsh(params.inertia)))
    for i, j, name in INERTIA_ENTRIES:
        out[name] = NOT_DETERMINED if inertia_held else verdict(float(unc.inertia_std[i, j]), i_scale)
    out["inertia"] = worst([out[n] for _, _, n in INERTIA_ENTRIES])
    return out
