# Seed §5.3.4.1, Fig. 5.7: inverse dynamics with the higher gains, under the 0.3 cos t
# joint disturbance, full-state feedback, no measurement noise.
experiment:
  name: seed_5_3_4_1_inverse_dynamics
  description: "§5.3.4.1: inverse dynamics, Kp = diag(10.5, 15.5), Kd = diag(10.9, 15.0), d_i = 0.3 cos t"
  preset: book
  duration: 30.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [1.0, 1.4]
  controller:
    name: inverse_dynamics
    kp: [10.5, 15.5]
    kd: [10.9, 15.0]
  simulator:
    disturbance_amplitude: [0.3, 0.3]
    disturbance_frequency: [1.0, 1.0]
