# A parameter sweep (scripts/sweep.py): the energy law of deluca_energy_disturbed, its
# gains kept, on arms with 0.5-2x the payload and 0.8-1.25x the links' flexural rigidity
# (a 3 x 3 grid: 9 lockstep runs). Each point gets its own robot file, so the clamped-mass
# mode shapes are those of that arm. launch.py runs the nominal experiment below and
# ignores the sweep: block.
experiment:
  name: deluca_energy_sweep
  description: "energy law, d_i = 0.01 cos t, over payload and EI"
  preset: deluca
  duration: 20.0
  rate_hz: 1000.0
  setpoint: [0.2, 0.3]
  controller:
    name: energy
    kp: [1.9, 0.3]
    kd: [1.5, 0.08]
    ki: [5.0, 5.0]
  simulator:
    disturbance_amplitude: [0.01, 0.01]
    disturbance_frequency: [1.0, 1.0]
sweep:
  grid:
    robot.payload_mass: [0.05, 0.1, 0.2]                                 # kg
    robot.link_flexural_rigidity: [[0.8, 0.8], [1.0, 1.0], [1.25, 1.25]]  # N m^2
