# Inverse dynamics on the De Luca & Siciliano arm with the §5.3.4.1 gains.
# The seed's set-point (1, 1.4) rad is a step that bends the links past the
# small-deflection model within 0.43 s (scripts/study.py); (0.2, 0.3) rad keeps the
# link-tip slope below 0.16 rad. No disturbance: inverse dynamics makes joint 2 behave
# like the Schur complement inertia 2.3e-4 kg m^2, so 0.3 cos t would be amplified
# ~4300x (README, "What the study shows").
experiment:
  name: deluca_inverse_dynamics
  description: "deluca: inverse dynamics, §5.3.4.1 gains, θd = (0.2, 0.3) rad"
  preset: deluca
  duration: 10.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [0.2, 0.3]
  controller:
    name: inverse_dynamics
    kp: [10.5, 15.5]
    kd: [10.9, 15.0]
