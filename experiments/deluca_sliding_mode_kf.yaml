# Sliding-mode control on Kalman estimates on the De Luca & Siciliano arm: θ and θ̇
# measured (noise 1e-3 rad, 1e-3 rad/s), d_i = 0.01 cos t [N m]. This run cannot behave
# as §5.3.4.2 claims, and it is shipped to show why. The estimates are good (relative RMS
# error of the modes 0.0021 over [5 s, 20 s]), yet the loop diverges: joint 2 ends at
# 9.57 rad after 20 s (measured, lockstep, in-process). With Λ = 3, η = 1, φ = 0.05 it
# diverged too (v11 past 100 by 19 s). Joint 2's entry of g = N11 is 4287 /(kg m^2): f̂
# carries the modal forces through N21, so an estimate error of 0.2 % in v, v̇ becomes
# a large error in f̂ and in the torque. On the exact state the same law tracks
# (deluca_sliding_mode). Inverse dynamics has the same sensitivity (README).
experiment:
  name: deluca_sliding_mode_kf
  description: "deluca: sliding-mode control on Kalman estimates, d_i = 0.01 cos t (diverges)"
  preset: deluca
  duration: 20.0
  rate_hz: 1000.0
  state_source: estimate
  setpoint: [0.2, 0.3]
  controller:
    name: sliding_mode
    lam: [1.0, 1.0]
    eta: [0.2, 0.2]
    delta_f: [0.2, 43.0]
    boundary: sat
    phi: 0.5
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
