"""Trajectories for the UR10e TCP and the checks that run before anything moves.

Pure geometry and kinematics: no I/O, no robot connection.
"""
