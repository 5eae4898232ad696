"""Trajectories for the UR10e TCP and the checks that run before anything moves: the leaf of the project.

Pure geometry and kinematics (numpy and pinocchio only): no I/O, no robot connection, nothing imported from
``ident`` or ``control``. :mod:`.frames` holds the conventions (poses, rotations, gravity), :mod:`.ur10e` the arm
model, :mod:`.limits` the limits and the refusal error, :mod:`.sweeps` and :mod:`.fourier` the trajectories,
:mod:`.preflight` the checks.
"""
