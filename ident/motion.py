"""The flange motion's numerics under their former path, for code written against it: they live in
:mod:`trajectories.numerics` (filters, derivatives, motion) and :mod:`trajectories.frames` (batch rotations)."""

from trajectories.frames import rotvec_to_matrix_batch, small_rotation_log
from trajectories.numerics.derivatives import angular_velocity_from_rotations, central_derivative, five_point_derivative
from trajectories.numerics.filters import DEFAULT_CUTOFF_HZ, FILTER_ORDER, edge_samples, lowpass
from trajectories.numerics.motion import Motion, commanded_motion, estimate_motion

__all__ = ["DEFAULT_CUTOFF_HZ", "FILTER_ORDER", "Motion", "angular_velocity_from_rotations", "central_derivative",
           "commanded_motion", "edge_samples", "estimate_motion", "five_point_derivative", "lowpass",
           "rotvec_to_matrix_batch", "small_rotation_log"]
