"""A loopback UR controller: the simulator served over RTDE so the real ur_rtde client connects to it."""
