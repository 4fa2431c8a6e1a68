# deluca_force under the 0.01 cos t [N m] joint disturbance of the other deluca
# comparison runs (see deluca_force for the wall, the gains and the approach phase).
experiment:
  name: deluca_force_disturbed
  description: "deluca: force control against a wall at x = 0.8 m, F_d = 0.5 N, d_i = 0.01 cos t"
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
    disturbance_amplitude: [0.01, 0.01]
    disturbance_frequency: [1.0, 1.0]
