# UR10e limits checked before anything moves (trajectories) and on every commanded pose (control run).
home_q: [0.0, -1.9, 1.9, -1.5707963267948966, -1.5707963267948966, 0.0]   # rad, start pose of sweeps and runs
workspace:                           # m, world frame {W}: the free space the mock-up may use
  min: [-1.05, -0.75, 0.20]
  max: [-0.10, 0.45, 1.05]
  payload_radius: 0.0                # m: the mock-up's extent about the flange origin; every check keeps the flange
                                     # this far inside the box (0: the box is for the flange origin itself)
max_tcp_speed: 0.5                   # m/s
max_tcp_acceleration: 3.0            # m/s²
max_tcp_angular_speed: 1.0           # rad/s
max_tcp_angular_acceleration: 6.0    # rad/s²
joint_speed_max: [2.0944, 2.0944, 3.1416, 3.1416, 3.1416, 3.1416]   # rad/s
joint_acceleration_max: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]         # rad/s²: what the servo can deliver (the simulator's servoj clamp)
joint_position_min: [-6.2832, -6.2832, -6.2832, -6.2832, -6.2832, -6.2832]
joint_position_max: [6.2832, 6.2832, 6.2832, 6.2832, 6.2832, 6.2832]
singularity_margin: 0.12             # rad: q3 from 0/±π and q5 from 0/±π (the paper's brake zone edge)
