# Seed §5.3.4.2, Figs. 5.8-5.9: sliding-mode control (5.64-5.78) on Kalman estimates:
# only θ and θ̇ are measured (noise 1e-3 rad, 1e-3 rad/s), d_i = 0.3 cos t on each joint.
# The seed gives no SMC gains. The disturbance enters the joint accelerations as g d with
# g = N11 (constant for the book), so |f − f̂| ≤ |g|·0.3 = (0.377, 0.159) rad/s²: ΔF is
# set just above that; η = 0.5 sets the reaching time |s(0)| / η. A boundary layer
# (sat, φ = 0.05 rad/s) avoids chattering on the noisy estimates. The estimator runs with
# the random-walk disturbance states, as in seed_5_3_4_1_inverse_dynamics_kf.
experiment:
  name: seed_5_3_4_2_sliding_mode
  description: "§5.3.4.2: sliding-mode control on Kalman estimates, d_i = 0.3 cos t"
  preset: book
  duration: 30.0
  rate_hz: 1000.0
  state_source: estimate
  setpoint: [1.0, 1.4]
  controller:
    name: sliding_mode
    lam: [2.0, 2.0]
    eta: [0.5, 0.5]
    delta_f: [0.4, 0.2]
    boundary: sat
    phi: 0.05
  standby:
    - name: inverse_dynamics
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
