# Baseline: LQR on the Kalman estimate (flexlink_control.laws.baselines, a plugin written
# through the public interface). The gain is the discrete Riccati solution of the model
# linearised at θd = (0.2, 0.3) and discretised at 1 kHz, Q = diag(100 on θ, 1 on θ̇,
# 0 on v, 1 on v̇), R = I (with 0 on v̇ the links' 1 % damping is all the modes get:
# pure core, after 8 s, modal rates 0.026 against 0.0017). Measured: θ, θ̇ with noise (1e-3), as deluca_sliding_mode_kf;
# d_i = 0.01 cos t, which LQR (no integral action) does not reject.
experiment:
  name: deluca_lqr_kf_disturbed
  description: "deluca: baseline LQR on Kalman estimates, d_i = 0.01 cos t"
  preset: deluca
  duration: 20.0
  rate_hz: 1000.0
  state_source: estimate
  setpoint: [0.2, 0.3]
  controller:
    name: lqr
    q_theta: 100.0
    q_modes: 0.0
    q_theta_dot: 1.0
    q_modes_dot: 1.0
    r: 1.0
  simulator:
    disturbance_amplitude: [0.01, 0.01]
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
