# Inverse dynamics on the De Luca & Siciliano arm with the §5.3.4.1 gains, under the
# same 0.01 cos t [N m] joint disturbance as the other deluca comparison runs
# (deluca_energy_disturbed, deluca_sliding_mode, deluca_force_disturbed). Inverse
# dynamics makes joint 2 behave like the Schur complement inertia S22 = 2.3e-4 kg m^2,
# so the disturbance becomes θ̈2 ≈ 4287 · 0.01 = 43 rad/s² against a feedback stiffness
# K_p2 = 15.5 1/s²: an error of order 43 / 15.5 ≈ 2.8 rad is expected, far outside the
# small-deflection model. This run is in the comparison study to show that.
experiment:
  name: deluca_inverse_dynamics_disturbed
  description: "deluca: inverse dynamics, §5.3.4.1 gains, θd = (0.2, 0.3) rad, d_i = 0.01 cos t"
  preset: deluca
  duration: 20.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [0.2, 0.3]
  controller:
    name: inverse_dynamics
    kp: [10.5, 15.5]
    kd: [10.9, 15.0]
  simulator:
    disturbance_amplitude: [0.01, 0.01]
    disturbance_frequency: [1.0, 1.0]
