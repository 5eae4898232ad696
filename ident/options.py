"""The identification's choices and defaults that its command line offers: fit methods, wrench columns, the
motion filter's cutoff, the rest before zeroing the sensor, the excitation's rotation bound.

Standard library only, so ``ident --help`` and each subcommand's ``--help`` print without loading numpy, scipy or
CasADi; the modules that use them (:mod:`ident.fit`, :mod:`ident.motion`, :mod:`ident.sweep`,
:mod:`ident.design`) import them from here. No I/O.
"""

from __future__ import annotations

import math

METHODS = ("paper", "wls", "consistent")
WRENCH_CHOICES = ("auto", "ft_raw_wrench", "actual_TCP_force")
DEFAULT_CUTOFF_HZ = 8.0
"""Default low-pass cutoff (Hz): well above the 0.5 Hz sweeps and their ramps, below most vibration."""
SETTLE_S = 1.0
"""Rest before zeroing the sensor (s)."""
DEFAULT_MAX_ROTATION = math.radians(34.0)
"""Default bound of the rotation away from the start orientation, |θ| (rad)."""
