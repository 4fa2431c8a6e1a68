# Seed §5.3.4.1 with the controller on Kalman estimates (§5.3.3): θ and θ̇ measured with
# noise (1e-3 rad, 1e-3 rad/s), the 0.3 cos t disturbance on, inverse dynamics on
# state_estimate. The seed's plain filter (5.81-5.85) cannot explain the unmodelled
# disturbance: on this run its relative RMS error of the modes is 1.13 (README); the
# random-walk disturbance states bring it to 0.016, so they are on here. Set
# disturbance_states: false to see the seed's filter.
experiment:
  name: seed_5_3_4_1_inverse_dynamics_kf
  description: "§5.3.4.1 on Kalman estimates: θ, θ̇ measured with noise, d_i = 0.3 cos t"
  preset: book
  duration: 30.0
  rate_hz: 1000.0
  state_source: estimate
  setpoint: [1.0, 1.4]
  controller:
    name: inverse_dynamics
    kp: [10.5, 15.5]
    kd: [10.9, 15.0]
  simulator:
    disturbance_amplitude: [0.3, 0.3]
    disturbance_frequency: [1.0, 1.0]
    noise_position_std: [0.001, 0.001]
    noise_velocity_std: [0.001, 0.001]
    seed: 1
  estimator:
    discretisation: tustin
    measurements: joints
    r_position: 0.001
    r_velocity: 0.001
    disturbance_states: true
