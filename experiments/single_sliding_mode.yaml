# Sliding-mode control (§5.3.2) on the one-link rotary rig, on the true state: a 0.5 rad
# step, surface slope λ = 3 rad/s, boundary layer φ = 0.05 (saturation). No disturbance:
# deluca's 0.01 cos t N m acts through g = N11 = 1 / 0.0021 kg m^2 (the Schur complement)
# as 4.8 rad/s^2, beyond the ΔF + η = 1.2 rad/s^2 this law is designed to reject; run
# with it, joint 1 ends 0.87 rad off after 10 s. Without (report.py): 2 % settling 2.11 s,
# error 2.2e-7 rad at 10 s.
experiment:
  name: single_sliding_mode
  description: "single: sliding mode on the true state, θd = 0.5 rad"
  preset: single
  duration: 10.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [0.5]
  controller:
    name: sliding_mode
    lam: [3.0]
    eta: [1.0]
    delta_f: [0.2]
    boundary: sat
    phi: 0.05
