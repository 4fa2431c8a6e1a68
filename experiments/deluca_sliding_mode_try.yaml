# §5.3.4.2 on the De Luca & Siciliano arm: sliding-mode control on Kalman estimates, θ and
# θ̇ measured (noise 1e-3 rad, 1e-3 rad/s), d_i = 0.01 cos t [N m] (see
# deluca_energy_disturbed for the amplitude). ΔF bounds |f − f̂| ≤ |N11|·0.01 at the
# set-point: (0.17, 43) rad/s² (joint 2's N11 is 4287 /(kg m²)). Like inverse dynamics,
# the law places the joints' dynamics and leaves the modes to their own damping (ζ = 1 %
# here, a 33 s decay for the 0.48 Hz mode), so link 1's first mode keeps ringing.
experiment:
  name: deluca_sliding_mode_try
  description: "deluca: sliding-mode control on Kalman estimates, d_i = 0.01 cos t"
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
