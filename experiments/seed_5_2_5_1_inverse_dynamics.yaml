# Seed §5.2.5.1, Fig. 5.3: inverse-dynamics control (5.9-5.10) of the book's arm (5.86),
# full-state feedback (sim/true_state), no measurement noise, no disturbance.
experiment:
  name: seed_5_2_5_1_inverse_dynamics
  description: "§5.2.5.1: inverse dynamics, Kp = diag(0.2, 0.2), Kd = diag(0.1, 0.1), θd = (1, 1.4) rad"
  preset: book
  duration: 30.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [1.0, 1.4]
  controller:
    name: inverse_dynamics
    kp: [0.2, 0.2]
    kd: [0.1, 0.1]
