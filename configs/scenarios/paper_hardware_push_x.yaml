name: paper_hardware_push_x
description: >
  The paper's Test 2 (push along world +X) on the paper's hardware: the Table 1 mock-up at the paper's
  start pose (robot_paper_pose.yaml), one hand-like push (raised cosine, off the CoM) after the 4 s bias
  calibration, then a free coast. Run with `control run --duration 15.0` for the paper's 12.47 s coast
  (benchmarks/paper_hardware.py does). Each value's source or calibration target is in its comment.
seed: 2
robot_limits: ../robot_paper_pose.yaml  # the paper's start pose (inferred from Table 3) and its workspace box;
                                     # the arm starts at its home_q
engine: mujoco                       # the dynamic arm (docs/how-it-works/simulator.md)
arm:                                 # per joint, 1 = base … 6 = wrist 3
  stiffness: [2500.0, 2500.0, 2500.0, 2500.0, 2500.0, 2500.0]  # N·m/rad: the joint servo's stiffness. UR publishes
                                     # none; MuJoCo Menagerie's 5000 is a model-maker's gain,
                                     # not a measurement, and left the servo tracking at 0.52–0.66 mm / 0.03–0.07°
                                     # RMS on the three pushes, under the paper's Table 4 (1.61 mm / 0.089°). Half
                                     # of it is chosen (calibrated on Table 4: tracking scales ≈ 1/k;
                                     # benchmarks/paper_hardware.py prints ours beside Table 4)
  damping: [210.0, 280.0, 210.0, 70.0, 70.0, 70.0]  # N·m·s/rad: ≈ critical 2√(k·M) for this mock-up at home
                                     # (chosen: the 5000 N·m/rad set scaled by √(2500/5000); Menagerie's 500
                                     # needs its implicit integrator, docs/how-it-works/simulator.md)
  friction_coulomb: [5.0, 5.0, 3.0, 1.0, 1.0, 1.0]  # N·m: not published for the UR10e; chosen so the stick band
                                     # τ_c/k ≈ 2 mrad (≈ 2 mm at the flange) is of the paper's 1.61 mm RMS servo
                                     # tracking (Table 4); uncompensated, as the joints' own friction
  friction_viscous: [10.0, 10.0, 5.0, 2.0, 2.0, 2.0]  # N·m·s/rad: Menagerie joint damping (size 4/4/3/2/2/2)
  armature: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]  # kg·m²: Menagerie's reflected rotor inertia
  timestep_s: 0.001                  # s: MuJoCo step, 2 per 2 ms tick (≤ 1 ms)
  link_masses: [7.778, 12.93, 3.87, 1.96, 1.96, 0.202]  # kg, the plant's links: MuJoCo Menagerie's UR10e
                                     # (universal_robots_ur10e in MuJoCo Menagerie), while the servo's feed-forward keeps UR's published
                                     # 7.369 / 13.051 / 3.989 / 2.1 / 1.98 / 0.615 kg and the configured payload:
                                     # two published sets that disagree, as a controller's model and its arm do
payload:                             # the TRUE mock-up: the paper's Table 1 (= configs/mockup.yaml)
  mass: 7.148
  com: [0.1228, -0.0145, -0.0142]    # m, {T}
  inertia:
    - [0.384, 0.0, 0.0]
    - [0.0, 0.505, 0.0]
    - [0.0, 0.0, 0.290]
sensor:
  # --- white noise, bias, random walk: as the ideal scenarios
  force_noise_std: 0.3               # N, 1σ per axis: the paper's UR10e, 0.9 N at 3σ
  torque_noise_std: 0.02             # N·m, 1σ: the paper's 0.06 N·m at 3σ
  bias: [1.2, -0.8, 2.0, 0.05, -0.04, 0.03]  # N, N·m in {T}: as default.yaml (within UR's ±5.5 N accuracy)
  drift_std: [0.004, 0.0002]         # N/√s, N·m/√s random walk: 1σ 0.08 N over 6 min, UR5e "stable to < 0.1 N
                                     # within 6 min once settled" (Universal_Robots_ROS_Driver GitHub issue 269)
  spike_rate_hz: 0.0                 # 1/s: no electrical spikes (none reported for the built-in sensor)
  # --- the measured artefacts (control/robot/sim/sensor_artefacts.py)
  noise_cutoff_hz: 60.0              # Hz, first-order low pass of the noise: bandwidth not published anywhere
                                     # found; 60 Hz is an assumption, not a measurement
  resonance:                         # ringing bursts, UR5e "~200 Hz resonance bursts" (iparam_identifiacation LOGS)
    frequency_hz: 200.0              # Hz, as measured
    force: 6.5                       # N peak: calibrated on the paper's raw swing of ±5 N (Fig. 4: "noise
                                     # amplitudes of approximately ± 5 N") in its 125 Hz log, at rest and in
                                     # coasts: a burst sampled every 2 ms peaks at 0.78 A (0.78·6.5 + 3σ = 6.0 N
                                     # at the sensor), less at the 125 Hz the controller logs (benchmarks/
                                     # paper_hardware.py prints that swing); amplitude not published for the UR10e
    torque: 0.05                     # N·m peak: chosen, below the 0.2 N·m torque deadband
    rate_hz: 1.0                     # bursts per second: chosen (rate not published)
    decay_s: 0.02                    # s, envelope decay time: chosen (≈ 4 periods of ringing)
  warmup:                            # temperature-like settling after power-on
    offset: [0.0, 0.0, 7.0, 0.0, 0.0, 0.0]  # N, N·m in {T}: UR5e +7 N in the 10 min after a reboot (Universal_Robots_ROS_Driver GitHub issue 269);
                                     # put on Fz (the axis that moved most over hours there)
    time_constant_s: 150.0           # s: 10 min ≈ 4 τ, so the +7 N is reached by then
    elapsed_s: 600.0                 # s since power-on when the run starts: a user who waited the 10 min
                                     # (0.13 N of settling left, 0.05 N over a 60 s test)
  steps:                             # short jumps, UR5e "short-term jumps of ±5 N" (iparam_identifiacation LOGS)
    rate_hz: 0.002                   # per second: "rare"; one per ~8 min is chosen (rate not published). A jump
                                     # lasting 0.3 s passes the 2.5 N deadband and the 64 ms confirmation: the
                                     # controller takes it for a push (seen at 0.005/s on paper_hardware_push_y/z)
    force: 5.0                       # N, as measured
    duration_s: 0.3                  # s: chosen ("short-term")
  crosstalk:                         # errors that follow the joints' motion
    velocity_tolerance: 0.01         # rad/s: ε of the smooth sign tanh(q̇/ε)
    terms:
      - {axis: Tz, joint: 6, coulomb: 0.075, viscous: 0.0}   # N·m: UR5e Tz steps of ~0.15 N·m (2 × 0.075)
                                     # tracking wrist-3 friction, correlation 0.93–0.99 (iparam LOGS)
      - {axis: Fx, joint: 1, coulomb: 1.6}  # N: Coulomb-like force errors in sign(q̇); the paper attributes its
      - {axis: Fy, joint: 2, coulomb: 1.6}  # 1.7 ± 0.8 N coast residual (Section 4) to joint friction; 1.6 N
      - {axis: Fz, joint: 3, coulomb: 1.6}  # per joint is chosen so the residual lands in that range with the
                                     # velocity drag below (0.6 N gave 0.67–0.89 N on the three push presets,
                                     # 1.2 N 1.0–1.3 N; at 1.6 N see docs/results.md's simulator calibration)
  ripple:                           # joint torque ripple seen through the reading, A·sin(2π n q_j): rings only
                                     # while the joint turns, as the paper's Test 3 raw force in coast ("visible
                                     # oscillatory noise ... consistent with motor torque ripple")
    terms:
      - {axis: Fx, joint: 1, amplitude: 0.5, periods_per_rad: 16.0}  # N, 1/rad: chosen (not published): ≈ 1.3 Hz
                                     # at Test 3's ≈ 0.08 rad/s of joint 1 (the base turns for a push along Y at
                                     # this pose); 0.5 N keeps Fx with the 1.6 N crosstalk under the 2.5 N deadband
  lever_arm: [0.0, 0.0, -0.2]        # m, {T}: the joint-borne forces (crosstalk, gravity offset, ripple) enter
                                     # 0.2 m behind the flange (the wrist), so they carry torque: chosen on Test 1's
                                     # excess torque about the CoM, 0.37 N·m over its 0.23 N·m prediction
                                     # (Section 4.2), ≈ 0.2 m × its 1.84 N residual force
  velocity_drag: 8.0                 # N·s/m: 0.8 N at 100 mm/s, as push_x.yaml (the paper's friction drag)
  gravity_offset:                    # N, N·m per unit gravity direction ĝ in {T} (rows Fx..Tz, columns ĝx ĝy ĝz):
    - [0.5, 0.0, 0.0]                # the paper's "imperfections in the integrated gravity compensation that
    - [0.0, 0.5, 0.0]                # depend on the robot's joint configuration" (Section 4); 0.5 N and
    - [0.0, 0.0, 0.3]                # 0.02 N·m are chosen, well inside UR's ±5.5 N / ±0.5 N·m accuracy
    - [0.0, 0.02, 0.0]
    - [-0.02, 0.0, 0.0]
    - [0.0, 0.0, 0.0]
  resolution: [0.1, 0.005]           # N, N·m: an unofficial UR10e sheet says 2.0 N / 0.02 N·m, which could not
                                     # show the measured 0.1 N σ of a UR5e; finer than σ is chosen
  raw_offset: [25.0, -15.0, 40.0, 1.2, -0.8, 0.3]  # N, N·m in {T}: ft_raw_wrench's "large constant offset" that
                                     # zero_ftsensor() does not remove (Universal_Robots_ROS_Driver GitHub issue 512); size not published
pushes:
  - start_s: 6.0                     # s of simulated time (the bias calibration ends at ~4.5 s)
    duration_s: 1.5                   # s: a hand's push, chosen (the paper gives no push profile) with the
                                     # force so the coast starts as the paper's (Table 2: speed RMS and entry)
    force: [8.0, 0.0, 0.0]         # N, world, peak: calibrated on Table 2's coast-entry speed 83.3 mm/s
                                     # (benchmarks/paper_hardware.py prints ours beside it)
    point: [0.1228, 0.03, -0.0142]   # m, {T}: where the hand pushes; 0.045 m off the CoM along y_T: a near-central push (Test 2's response is
                                     # predominantly single-axis)
    profile: raised_cosine           # (1 - cos 2 pi u)/2: zero force and slope at both ends, as a hand
faults: []
