name: default
description: >
  Identification on the simulator: a mock-up close to Table 1 but with products of inertia and a CoM off every
  axis (the truth that `ident fit` should recover), the paper's sensor noise, bias and slow drift. No operator.
seed: 0
payload:                             # the TRUE mock-up (ground truth)
  mass: 7.2
  com: [0.118, -0.016, -0.012]       # m, {T}
  inertia:                           # kg·m² about the CoM, {T} axes
    - [0.380, 0.012, -0.008]
    - [0.012, 0.510, 0.015]
    - [-0.008, 0.015, 0.295]
sensor:
  force_noise_std: 0.3               # N, 1σ (paper: 0.9 N at 3σ)
  torque_noise_std: 0.02             # N·m, 1σ (paper: 0.06 N·m at 3σ)
  bias: [1.2, -0.8, 2.0, 0.05, -0.04, 0.03]
  drift_std: [0.002, 0.0002]         # N/√s, N·m/√s random walk
  spike_rate_hz: 0.0
pushes: []
faults: []
