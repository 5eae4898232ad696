name: sim_faults
description: >
  Every simulator fault once, on a quiet robot holding still (the default mock-up, the paper's sensor noise):
  NaN wrench, missing (stale) wrench, a spike burst, late control cycles, a protective stop and a dropped
  connection that comes back. For tests and for trying a loop's fault handling; see docs/how-it-works/simulator.md.
seed: 5
payload:
  mass: 7.2
  com: [0.118, -0.016, -0.012]       # m, {T}
  inertia:                           # kg·m² about the CoM, {T} axes
    - [0.380, 0.012, -0.008]
    - [0.012, 0.510, 0.015]
    - [-0.008, 0.015, 0.295]
sensor:
  force_noise_std: 0.3               # N, 1σ
  torque_noise_std: 0.02             # N·m, 1σ
  bias: [1.2, -0.8, 2.0, 0.05, -0.04, 0.03]
  drift_std: [0.002, 0.0002]         # N/√s, N·m/√s
  spike_rate_hz: 0.0
pushes:
  - start_s: 0.1                     # s of simulated time since the backend started
    duration_s: 0.2
    force: [0.0, 15.0, 0.0]          # N, world, half-sine peak, at the CoM
faults:
  - {type: nan_wrench, start_s: 0.5, duration_s: 0.05}
  - {type: missing_wrench, start_s: 0.7, duration_s: 0.05}
  - {type: spike_burst, start_s: 0.9, duration_s: 0.02, magnitude: 120.0}     # N
  - {type: late_cycles, start_s: 1.1, duration_s: 0.1, magnitude: 0.004}      # s per control period
  - {type: protective_stop, start_s: 1.5}
  - {type: disconnect, start_s: 2.0, duration_s: 0.5}
