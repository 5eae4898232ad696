"""Push-phase compensation of the admittance law (issue 8): compensator, gate, runtime pipeline, stability."""
