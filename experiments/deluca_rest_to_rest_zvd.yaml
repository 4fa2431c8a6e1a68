# A rest-to-rest move on the De Luca & Siciliano arm, shaped: inverse dynamics (§5.3.4.1
# gains) on the true state takes both joints from rest at 0 to 0.5 rad along a 2 s
# quintic (move_duration, from the angles measured at the first answer), behind a ZVD
# shaper designed from the arm's first locked-joint mode at the set-point (0.4425 Hz,
# ζ 0.91 %; 0.438 Hz at rest): the move ends 2.26 s later. The same move unshaped leaves
# the small-deflection model (tip 0.41 m off the rigid arm's); shaped, the residual tip
# vibration is 1.0 % of that (scripts/rest_to_rest.py: 2.85 mm RMS over 5 s).
experiment:
  name: deluca_rest_to_rest_zvd
  description: "deluca: inverse dynamics, 2 s rest-to-rest move to (0.5, 0.5) rad behind a ZVD shaper"
  preset: deluca
  duration: 10.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [0.5, 0.5]
  controller:
    name: inverse_dynamics
    kp: [10.5, 15.5]
    kd: [10.9, 15.0]
    move_duration: 2.0
    shaper: zvd
