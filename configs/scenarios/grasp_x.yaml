name: grasp_x
description: >
  A mock-up whose mass changes: the paper's push_x shove along world −X through the CoM after the bias
  calibration, a coast, then a 2 kg part (a 10 cm cube, 0.0033 kg·m² about its centre) attached rigidly 10 cm off the
  mock-up's CoM, as a grasped part, and a second shove along +X against the motion. True mock-up = Table 1
  (= configs/mockup.yaml) until the part arrives; the paper's sensor noise, bias, drift and residual drag. The
  controller is not told: its configured payload is still Table 1, so from 9 s the sensor reads the part's weight
  (19.6 N) and its moment as if someone were pushing — what online identification (controller.online_identification)
  has to find out and take over.
seed: 5
payload:                             # the TRUE mock-up at the start: Table 1
  mass: 7.148
  com: [0.1228, -0.0145, -0.0142]    # m, {T}
  inertia:
    - [0.384, 0.0, 0.0]
    - [0.0, 0.505, 0.0]
    - [0.0, 0.0, 0.290]
sensor:
  force_noise_std: 0.3               # N, 1σ
  torque_noise_std: 0.02             # N·m, 1σ
  bias: [1.2, -0.8, 2.0, 0.05, -0.04, 0.03]
  drift_std: [0.002, 0.0002]         # N/√s, N·m/√s
  spike_rate_hz: 0.0
  velocity_drag: 8.0                 # N·s/m
pushes:
  - start_s: 6.0                     # s of simulated time (calibration ends at ≈ 4.5 s)
    duration_s: 0.25
    force: [-8.0, 0.0, 0.0]          # N, world, held constant over duration_s
    profile: constant
  - start_s: 12.0                    # the second shove, against the motion, on the combined body's CoM
    duration_s: 0.25
    force: [8.0, 0.0, 0.0]
    profile: constant
payload_change:                      # attached at 9 s, during the coast
  at_s: 9.0
  mass: 2.0                          # kg
  com: [0.10, 0.08, -0.06]           # m, {T}: ≈ 10 cm from the mock-up's CoM
  inertia: [0.0033, 0.0033, 0.0033]  # kg·m² about the part's own centre, {T} axes
faults: []
