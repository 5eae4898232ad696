"""Admittance control of the mock-up, robot backends (ur_rtde and simulator), logs, configs and validation.

Note: the import name ``control`` is also used by the python-control package; install this project in its own
virtual environment.
"""

__version__ = "0.1.0"
