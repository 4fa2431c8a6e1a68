# An identification run on the one-link rotary rig (flexlink_control.laws.excitation,
# docs/identify.md): a multisine torque on the hub, 0.5-10 Hz in lines of 0.1 Hz (the
# first mode: 3.49 Hz clamped, 5.71 Hz free), RMS 0.02 N m, on single_energy's PD hold
# about 0. Noise on the measurements: 1e-3 rad, 1e-3 rad/s, 1e-3 1/m. Sized to stay
# inside the small-deflection model (tip slope bound 0.15 rad).
# `flexlink-identify` fits the arm's parameters from the bag; another `seed` is the
# second bag of a cross-validation.
experiment:
  name: single_identification
  description: "single: multisine excitation on a PD hold, for identification"
  preset: single
  duration: 20.0
  rate_hz: 1000.0
  setpoint: [0.0]
  controller:
    name: excitation
    amplitude: [0.02]
    f_min: 0.5
    f_max: 10.0
    line_spacing: 0.1
    seed: 1
    ramp: 1.0
    kp: [0.06]
    kd: [0.02]
  simulator:
    noise_position_std: [0.001]
    noise_velocity_std: [0.001]
    noise_strain_std: [0.001]
    seed: 1
