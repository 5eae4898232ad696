# UR10e limits at the paper's start pose: configs/robot.yaml's speeds and joint limits, its home_q and workspace
# box replaced by the pose of the paper's experiment (docs/how-it-works/paper-experiment.md, "The pose").
#
# The pose is inferred from the paper's Table 3 (coast-entry velocity in {T} of a push along world Z, X and Y):
# the rotation R minimising sum_i ||R^T v_W,i - v_T,i||^2 over the three tests, with v_W,i the test's speed along
# its world axis (orthogonal Procrustes). It puts the tool axis z_T along world -X, tilted 14.5 deg up, y_T
# nearly up (+Z) and x_T along world -Y: a world-Z push decomposes in {T} as (+0.19, +0.95, +0.25), the signs of
# the paper's (+22.3, +108.5, +42.5) mm/s. The position is chosen: 0.80 m out along -X, 0.40 m up, where the
# box below (the paper's travel: ~450 mm along +Z in Test 1, ~250 mm along Y in Test 3) keeps both singularity
# margins above 0.45 rad at this orientation.
home_q: [-0.1002, -0.9898, 1.8631, -4.2688, -1.5246, -2.9331]   # rad: flange at (-0.800, -0.100, 0.400) m,
                                     # rotation vector (0.872, -1.121, -1.201) rad (106.5 deg); q3 1.28 rad from
                                     # the elbow singularity, q5 1.52 rad from the wrist singularity
workspace:                           # m, world frame {W}: the free space around the pose (chosen, see above)
  min: [-1.00, -0.35, 0.25]
  max: [-0.40, 0.30, 0.95]
  payload_radius: 0.0                # m: as configs/robot.yaml
max_tcp_speed: 0.5                   # m/s
max_tcp_acceleration: 3.0            # m/s²
max_tcp_angular_speed: 1.0           # rad/s
max_tcp_angular_acceleration: 6.0    # rad/s²
joint_speed_max: [2.0944, 2.0944, 3.1416, 3.1416, 3.1416, 3.1416]   # rad/s
joint_acceleration_max: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]         # rad/s²
joint_position_min: [-6.2832, -6.2832, -6.2832, -6.2832, -6.2832, -6.2832]
joint_position_max: [6.2832, 6.2832, 6.2832, 6.2832, 6.2832, 6.2832]
singularity_margin: 0.12             # rad: as configs/robot.yaml (the paper's brake zone edge)
