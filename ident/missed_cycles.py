"""Missed-cycle filling under its former path, for code written against it: it lives in
:mod:`trajectories.numerics.gaps`."""

from trajectories.numerics.gaps import GRID_TOLERANCE, cycle_indices, fill_missed_cycles

__all__ = ["GRID_TOLERANCE", "cycle_indices", "fill_missed_cycles"]
