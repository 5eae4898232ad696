"""Robot backends behind :class:`control.robot.Robot`: ``sim`` (default) and ``rtde`` (ur_rtde)."""
