# Inverse dynamics (5.5-5.12) on the one-link rotary rig, on the true state: a 0.5 rad
# step of the hub with the §5.3.4.1 joint-1 gains (Kp 10.5 s^-2, Kd 10.9 s^-1: the joint
# error obeys ë + Kd ė + Kp e = 0 exactly, two real poles at -1.3 and -9.6 rad/s).
# Lockstep run (report.py): 2 % settling 3.77 s, no overshoot, error 1.5e-5 rad at 10 s.
experiment:
  name: single_inverse_dynamics
  description: "single: inverse dynamics on the true state, θd = 0.5 rad"
  preset: single
  duration: 10.0
  rate_hz: 1000.0
  state_source: truth
  setpoint: [0.5]
  controller:
    name: inverse_dynamics
    kp: [10.5]
    kd: [10.9]
