# The example plugin (independent joint PD, flexlink_example_pd) on the De Luca &
# Siciliano arm: θd = (0.2, 0.3) rad with deluca_energy's K_p and K_d and no strain
# feedback (the energy law without its K_i term). Run it like any experiment:
#   .venv/bin/python scripts/launch.py examples/flexlink_example_pd/deluca_example_pd.yaml --lockstep
experiment:
  name: deluca_example_pd
  description: "deluca: the example plugin, independent joint PD, θd = (0.2, 0.3) rad"
  preset: deluca
  duration: 20.0
  rate_hz: 1000.0
  setpoint: [0.2, 0.3]
  controller:
    name: example_pd
    kp: [1.9, 0.3]
    kd: [1.5, 0.08]
