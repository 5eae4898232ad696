# The mock-up and the admittance controller: what `control run` consumes and `ident fit` writes.
# Table 1 of the paper until a fit replaces it. SI units: kg, m, kg·m², N, N·m, s, rad.
payload:
  mass: 7.148                        # kg
  com: [0.1228, -0.0145, -0.0142]    # m, TCP frame {T}
  inertia:                           # kg·m², about the CoM, {T} axes (the paper: diagonal only)
    - [0.384, 0.0, 0.0]
    - [0.0, 0.505, 0.0]
    - [0.0, 0.0, 0.290]
controller:
  rate_hz: 125                       # the rate at which the per-step values below hold
  translational_damping: 3.0         # b_t, N·s/m
  translational_decay: 0.9998        # λ_t per step
  rotational_decay: 0.970            # λ_r per step
  force_deadband: 2.5                # N, per axis (Eq. 7)
  torque_deadband: 0.20              # N·m, per axis
  confirmation_steps: 8              # N_conf (Eq. 8)
  force_spike: 50.0                  # N
  torque_spike: 8.0                  # N·m
  force_ema_alpha: 0.06              # α0, force (Eq. 9)
  torque_ema_alpha: 0.03             # α0, torque
  ema_speed_threshold: 0.005         # m/s
  ema_low_speed_gain: 1.5
  ema_high_speed_gain: 0.4
  ema_reset_unconfirmed: true        # paper mode: no EMA tail into the coast, zero input once a counter drops
                                     # (Sections 3, 4.2); must be false with inertial_compensation: true (its EMA
                                     # gives out the push's remaining impulse, docs/how-it-works/push-phase.md)
  max_speed: 0.2                     # m/s
  max_angular_speed: 0.5             # rad/s
  servo_lookahead: 0.05              # s
  servo_gain: 500
  brake_joint_speed: [0.6, 1.5]      # rad/s, β from 1 to 0 (Eq. 16)
  brake_zone: [0.12, 0.05]           # rad from singular, β from 1 to 0
  bias_samples: 500                  # at rate_hz: 4 s
  bias_max_force_std: 0.6            # N: more variation while calibrating = someone is touching
  bias_max_torque_std: 0.05          # N·m
  inertial_compensation: false       # off = the paper's behaviour; true = the improved push phase (docs/how-it-works/push-phase.md)
  compensation_gain: 1.0             # fraction of the mock-up's inertial reaction added back, 0…1
  push_phase:                        # the improved push phase, one option per improvement (read only when the above is true)
    source: measured                 # motion for the reaction: measured (joints) | commanded (refused: unstable)
    lead_steps: 0.5                  # steps the differenced joint acceleration is extrapolated to the sample
    com_referenced_torque: true      # torque conditioned about the CoM (Eq. 13 with the compensated wrench)
    impulse_gate: true               # give back what the deadband and confirmation cut from a confirmed contact
    contact_ema_gain: 4.0            # one EMA α = gain·α0 at every speed (null: Eq. 9's speed switch)
    torque_ema_gain: 8.0             # the same for the torque (null: contact_ema_gain)
    impulse_preserving_ema: true     # keep what is still in the filter when α changes
    residual_drag: 0.0               # N·s/m: a known velocity-proportional residual force added back
    report_contact_until_settled: true  # logged contact lasts until the push has stopped arriving
