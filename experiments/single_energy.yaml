# Energy-based control (5.23) on the one-link rotary rig: a 0.5 rad step. The hub and
# link at rest have an inertia of 0.0059 kg m^2 (M(0)[0, 0]); Kp = 0.06 N m/rad and
# Kd = 0.02 N m s/rad give a hub loop of ~3.2 rad/s, damping ratio ~0.5; the strain
# term (gauge at the base) damps the two modes (3.5 and 21.9 Hz). Lockstep run
# (report.py): 2 % settling 2.45 s, overshoot 15 %, error 3e-9 rad at 10 s.
experiment:
  name: single_energy
  description: "single: energy-based control, Kp 0.06, Kd 0.02, Ki 5, base strain, θd = 0.5 rad"
  preset: single
  duration: 10.0
  rate_hz: 1000.0
  setpoint: [0.5]
  controller:
    name: energy
    kp: [0.06]
    kd: [0.02]
    ki: [5.0]
