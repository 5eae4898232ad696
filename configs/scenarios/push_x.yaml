name: push_x
description: >
  The paper's Test 2: one impulsive hand push along world −X through the mock-up's CoM, after the 4 s bias
  calibration, then a free coast of more than 10 s. True mock-up = Table 1 (= configs/mockup.yaml, so the
  controller is correctly configured); the paper's sensor noise (0.9 N / 0.06 N·m at 3σ), a static bias, slow
  drift, rare electrical spikes and a small velocity-proportional residual force (the paper's ~1–2 N residual).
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
    force: [-9.0, 0.0, 0.0]   # N, world, half-sine peak
    profile: half_sine
faults: []
# At 500 Hz (seed 2): coast entry ≈ 88 mm/s, coast > 10 s, flange ends near x = −0.90 m (inside the box).
