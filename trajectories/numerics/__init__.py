"""Numerics every package may import: filters, derivatives, gap filling and the flange motion from a log.

Dependency-free (numpy, scipy's filter design, the rotation forms of :mod:`trajectories.frames`), pure: no I/O.

- :mod:`.filters`: the zero-phase Butterworth low-pass and its edge samples;
- :mod:`.derivatives`: central and five-point differences, ω from a sequence of rotations;
- :mod:`.gaps`: missed RTDE cycles filled back onto the sample grid;
- :mod:`.coasts`: a controller log's coasts, from its force confirmation counter;
- :mod:`.motion`: the flange's velocity, acceleration, ω and α from a logged pose (and twist);
- :mod:`.centred_slope`: a causal centred least-squares slope, the online estimator's accelerations.
"""
