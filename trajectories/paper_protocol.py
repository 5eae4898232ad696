"""The paper's sinusoidal identification protocol (Section 2.2): the sweep defaults, in SI units.

Standard library only, so the command line's parser (``ident sweep --help``) shows them without loading numpy.
The sweeps themselves are :mod:`trajectories.sweeps`. No I/O.
"""

from __future__ import annotations

import math

DEFAULT_FREQUENCY_HZ = 0.5
"""Paper's sweep frequency (Hz), translations and rotations."""
DEFAULT_TRANSLATION_AMPLITUDE_M: dict[str, float] = {"x": 0.100, "y": 0.100, "z": 0.040}
"""Paper's translation amplitudes (m): 100 mm along X and Y, 40 mm along Z (vertical workspace)."""
DEFAULT_TRANSLATION_CYCLES = 4.0
"""Paper's translation sweep length (cycles, ramps included)."""
DEFAULT_ROTATION_AMPLITUDE_RAD = math.radians(12.0)
"""Paper's rotation amplitude Θ (rad), 12°."""
DEFAULT_ROTATION_DURATION_S = 12.0
"""Paper's rotation sweep duration (s)."""
