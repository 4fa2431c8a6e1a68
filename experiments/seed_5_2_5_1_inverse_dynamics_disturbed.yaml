# Seed §5.2.5.1, Fig. 5.4: as seed_5_2_5_1_inverse_dynamics with the additive joint
# disturbance d_i(t) = 0.3 cos(t) on each joint.
experiment:
  name: seed_5_2_5_1_inverse_dynamics_disturbed
  description: "§5.2.5.1 with d_i(t) = 0.3 cos t"
  preset: book
  duration: 30.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [1.0, 1.4]
  controller:
    name: inverse_dynamics
    kp: [0.2, 0.2]
    kd: [0.1, 0.1]
  simulator:
    disturbance_amplitude: [0.3, 0.3]
    disturbance_frequency: [1.0, 1.0]
