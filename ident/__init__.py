"""Identification of the mock-up: the wrench regressor, excitation design, sweep execution, inertial and damping
fits, uncertainty, config writing.

Reads ``trajectories`` and ``control``'s foundations (payload, config, logs, errors, the robot interface); never the
controller, the runner, the analysis or ``control``'s CLI. The command line is :mod:`ident.cli`.
"""
