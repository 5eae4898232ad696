"""The admittance law: pure math from a measured wrench to a commanded pose; no I/O, no robot layer."""
