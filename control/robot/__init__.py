"""The robot layer: the interface every loop drives (:mod:`.interface`), the backend choice (:mod:`.registry`),
and the backends: ``sim`` (default, :mod:`.sim`), ``rtde`` (ur_rtde, :mod:`.rtde`) and the loopback UR controller
that serves the simulator over RTDE (:mod:`.fake_ur`)."""
