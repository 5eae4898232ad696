"""A simulated UR10e with an F/T sensor: the engine (:mod:`.engine`) behind the sim backend (:mod:`.backend`)."""
