"""Offline analysis of controller logs: coasts, validation against the floating-body model, push fidelity,
figures and the report folder."""
