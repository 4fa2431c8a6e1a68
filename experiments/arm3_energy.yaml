# Energy-based control (5.23) on the shipped three-link robot file (robots/arm3.yaml,
# resolved against this file): θd = (0.2, 0.3, 0.2) rad, strain gauges at the link bases.
# Kp and Kd scale with each joint's inertia at rest (M(0) diagonal 1.04, 0.29, 0.061
# kg m^2); Kd2 and Kd3 stay small because joints 2 and 3 see only 1.8e-4 and 9.9e-5
# kg m^2 once the links' modes are free (the Schur complement), as on deluca. The links'
# 1 % modal damping makes this slow. Lockstep run (report.py): 2 % settling 13.8, 14.0
# and 17.7 s; errors at 20 s 7e-4, 2e-3, 3e-3 rad; overshoot 22, 37, 81 %.
# Inverse dynamics on this arm (the §5.3.4.1 gains) does not settle: its zero dynamics
# oscillate with growing amplitude at ~0.5 Hz (joint 2 at 0.45 rad after 10 s).
experiment:
  name: arm3_energy
  description: "arm3 (three links): energy-based control, θd = (0.2, 0.3, 0.2) rad"
  preset: robots/arm3.yaml
  duration: 20.0
  rate_hz: 1000.0
  setpoint: [0.2, 0.3, 0.2]
  controller:
    name: energy
    kp: [1.5, 0.4, 0.1]
    kd: [1.5, 0.3, 0.06]
    ki: [5.0, 5.0, 5.0]
