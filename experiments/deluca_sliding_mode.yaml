# Sliding-mode control (5.64-5.78) on the De Luca & Siciliano arm, on the simulator's
# true state, d_i = 0.01 cos t [N m] (see deluca_energy_disturbed for the amplitude).
# ΔF bounds |f − f̂| ≤ |N11|·0.01 at the set-point: (0.17, 43) rad/s² (joint 2's N11 is
# 4287 /(kg m²)). On Kalman estimates the same arm diverges: deluca_sliding_mode_kf.
# Like inverse dynamics, the law places the joints' dynamics and leaves the modes to
# their own damping (ζ = 1 % here, a 33 s decay for the 0.48 Hz mode), so link 1's first
# mode keeps ringing.
experiment:
  name: deluca_sliding_mode
  description: "deluca: sliding-mode control on the true state, d_i = 0.01 cos t"
  preset: deluca
  duration: 20.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [0.2, 0.3]
  controller:
    name: sliding_mode
    lam: [3.0, 3.0]
    eta: [1.0, 1.0]
    delta_f: [0.2, 43.0]
    boundary: sat
    phi: 0.05
  simulator:
    disturbance_amplitude: [0.01, 0.01]
    disturbance_frequency: [1.0, 1.0]
