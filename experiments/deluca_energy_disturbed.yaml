# deluca_energy with an additive joint disturbance d_i(t) = 0.01 cos t [N m]. The seed's
# 0.3 N m is sized for the book's unit-less model; on this arm it is 30 times joint 2's
# whole control authority near the set-point (K_p2 = 0.3 N m/rad), so the deluca runs
# use 0.01 N m, the same for every controller.
experiment:
  name: deluca_energy_disturbed
  description: "deluca_energy with d_i = 0.01 cos t"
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
