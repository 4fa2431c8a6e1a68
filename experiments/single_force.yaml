# Force control (5.55-5.59) on the one-link rotary rig. One joint moves the tip along a
# circle of radius L = 0.419 m, so the surface is placed where the tip meets it head on:
# the contact point is the tip at θ = 0.5 rad and the normal is the tip's direction of
# travel there (-sin 0.5, cos 0.5). The law approaches from θ = 0, then presses with
# F_d = 0.05 N (the rig's hub torque for it is 0.05 N x 0.419 m = 0.021 N m). Lockstep
# run (report.py): contact force over the last 2 s 0.05 N ± 2.3e-6 N.
experiment:
  name: single_force
  description: "single: force control against a surface at θ = 0.5 rad, F_d = 0.05 N"
  preset: single
  duration: 10.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [0.0]
  contact:
    point: [0.36771, 0.20088]
    normal: [-0.47943, 0.87758]
    stiffness: 1000.0
    damping: 2.0
  controller:
    name: force
    force_setpoint: 0.05
    k1: [0.1]
    k2: [0.02]
