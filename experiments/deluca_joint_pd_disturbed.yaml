# Baseline: independent joint PD, the rigid-arm controller (flexlink_control.laws.baselines,
# a plugin written through the public interface), on the De Luca & Siciliano arm with
# deluca_energy's K_p and K_d and no strain feedback (K_s = 0): what the flexible-arm
# laws are compared with. d_i = 0.01 cos t, as the other deluca runs of the study.
experiment:
  name: deluca_joint_pd_disturbed
  description: "deluca: baseline joint PD (rigid-arm law), d_i = 0.01 cos t"
  preset: deluca
  duration: 20.0
  rate_hz: 1000.0
  setpoint: [0.2, 0.3]
  controller:
    name: joint_pd
    kp: [1.9, 0.3]
    kd: [1.5, 0.08]
    ks: [0.0, 0.0]
  simulator:
    disturbance_amplitude: [0.01, 0.01]
    disturbance_frequency: [1.0, 1.0]
