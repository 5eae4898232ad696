"""The identification's choices and defaults that its command line offers: fit methods, wrench columns, the
rest before zeroing the sensor, the excitation's rotation bound.

Standard library only, so ``ident --help`` and each subcommand's ``--help`` print without loading numpy, scipy or
CasADi; the modules that use them (:mod:`ident.fit`, :mod:`ident.sweep`,
:mod:`ident.design`) import them from here. No I/O.
"""

from __future__ import annotations

import math

METHODS = ("paper", "wls", "consistent")
WRENCH_CHOICES = ("auto", "ft_raw_wrench", "actual_TCP_force")
SETTLE_S = 1.0
"""Rest before zeroing the sensor (s)."""
DEFAULT_MAX_ROTATION = math.radians(34.0)
"""Default bound of the rotation away from the start orientation, |θ| (rad)."""
