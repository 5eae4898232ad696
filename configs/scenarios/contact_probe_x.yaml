name: contact_probe_x
description: >
  A docking test's target: a chaser's probe (kinematic: an infinitely massive chaser on a commanded path) strikes
  the mock-up head-on through its CoM along world −X at 50 mm/s after the 4 s bias calibration, then holds where
  its stroke ends. The contact goes through MuJoCo's contact model (control/robot/sim/chaser.py): 1e4 N/m, damping
  ratio 0.1 against the free mock-up. The sidecar's ground truth carries the same contact on the free mock-up in
  zero gravity (control/robot/sim/contact_reference.py), what `control validate` compares the run with.
seed: 3
engine: mujoco                       # the dynamic arm, default joints (docs/how-it-works/simulator.md, "Engine mujoco")
payload:                             # the TRUE mock-up: Table 1 (= configs/mockup.yaml)
  mass: 7.148
  com: [0.1228, -0.0145, -0.0142]    # m, {T}
  inertia:
    - [0.384, 0.0, 0.0]
    - [0.0, 0.505, 0.0]
    - [0.0, 0.0, 0.290]
sensor:
  force_noise_std: 0.3               # N, 1σ: the paper's 0.9 N at 3σ
  torque_noise_std: 0.02             # N·m, 1σ
  bias: [1.2, -0.8, 2.0, 0.05, -0.04, 0.03]
  drift_std: [0.002, 0.0002]         # N/√s, N·m/√s
  spike_rate_hz: 0.0                 # no electrical spikes: every wrench event is the probe's
chaser:
  touch_s: 6.0                       # s: the probe reaches the mock-up's face (calibration ends at ≈ 4.5 s)
  speed: 0.05                        # m/s along direction
  direction: [-1.0, 0.0, 0.0]        # world: the probe moves along −X, so it strikes the mock-up's +X side
  offset: [0.0, 0.0, 0.0]            # m, world: through the CoM
  face_distance: 0.1                 # m from the CoM to the contact face
  stroke_s: 0.4                      # s the probe keeps moving after the touch, then it holds
  then: hold
  stiffness: 10000.0                 # N/m
  damping: 53.5                      # N·s/m: ζ = D / (2√(K m)) = 0.1 with the 7.148 kg mock-up
  friction: 0.0                      # frictionless: a normal force only
  radius: 0.02                       # m, the probe's sphere
faults: []
