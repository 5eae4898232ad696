name: push_x
description: >
  The paper's Test 2: one impulsive hand push (a short shove of constant force) along world −X through the
  mock-up's CoM after the 4 s bias calibration, then a free coast of more than 10 s. True mock-up = Table 1
  (= configs/mockup.yaml, so the controller is correctly configured); the paper's sensor noise (0.9 N and
  0.06 N·m at 3σ), a static bias, slow drift, rare electrical spikes and a small velocity-proportional
  residual force (the paper's ~1–2 N residual).
seed: 2
payload:                             # the TRUE mock-up: Table 1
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
  spike_rate_hz: 0.02
  velocity_drag: 8.0                 # N·s/m: 0.8 N at 100 mm/s, below the 2.5 N deadband
pushes:
  - start_s: 6.0                     # s of simulated time (calibration ends at ≈ 4.5 s)
    duration_s: 0.25
    force: [-8.0, 0.0, 0.0]   # N, world, held constant over duration_s
    profile: constant                # a shove: on, held, off (a half sine's reading, push minus the
                                     # mock-up's inertial reaction, drops below the deadband mid-push)
faults: []
# Seeded run: coast entry ≈ 110 mm/s at 125 Hz, 105 mm/s at 500 Hz; coast > 10 s; flange ends at x ≈ −0.77 / −0.76 m,
# inside the robot.yaml workspace box. The body responds as with about twice its mass during the push.
