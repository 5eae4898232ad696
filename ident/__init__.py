"""Identification of the mock-up: sweep execution, inertial and damping fits, uncertainty, config writing."""
