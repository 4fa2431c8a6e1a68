# Force control (5.55-5.59) on the De Luca & Siciliano arm against a wall x = 0.8 m
# (K_e = 1000 N/m, 2 N s/m of surface damping). The arm starts folded, its tip at
# x = 0.697 m: the approach phase brings the tip to the wall at 5 cm/s, then the law
# presses with F_d = 0.5 N (depth F_d / K_e = 0.5 mm). Without surface damping the tip
# chatters on the wall (force std 0.21 N over the last second, pure-core run); with
# 2 N s/m it settles.
experiment:
  name: deluca_force
  description: "deluca: force control against a wall at x = 0.8 m, F_d = 0.5 N"
  preset: deluca
  duration: 20.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [0.8, -1.6]
  contact:
    point: [0.8, 0.0]
    normal: [1.0, 0.0]
    stiffness: 1000.0
    damping: 2.0
  controller:
    name: force
    force_setpoint: 0.5
    k1: [2.0, 0.5]
    k2: [0.5, 0.05]
  simulator:
    initial_positions: [0.8, -1.6]
