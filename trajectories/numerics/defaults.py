"""The shared low-pass filter's defaults (:mod:`.filters`). Standard library only, so a command line's parser
shows them without loading numpy or scipy. No I/O."""

DEFAULT_CUTOFF_HZ = 8.0
"""Default low-pass cutoff (Hz): well above the 0.5 Hz sweeps and their ramps, below most vibration."""
FILTER_ORDER = 4
"""Order of the Butterworth filter run forward and backward."""
