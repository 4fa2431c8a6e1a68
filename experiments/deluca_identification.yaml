# An identification run on the De Luca & Siciliano arm (flexlink_control.laws.excitation,
# docs/identify.md): a multisine torque on each joint, 0.2-4 Hz in lines of 0.1 Hz dealt
# to the joints in turn (the first three modes: 0.44, 1.97, 2.67 Hz locked; 1.42, 2.65 Hz
# free), RMS 0.3 and 0.03 N m, on a PD hold about 0: deluca_energy's gains with joint 2's
# K_d halved. Its 0.08 N m s/rad drives the same arm with 4 modes per link unstable at
# 1 kHz (joint 2 at 1.3e3 rad/s within 8 s, measured), and a real arm has more modes than
# the model; 0.04 holds it. The measurements carry noise as a lab's would: 1e-3 rad,
# 1e-3 rad/s, 1e-3 1/m. Sized to stay inside the small-deflection model: the largest tip
# slope is 0.09 rad (bound 0.15) on the perturbed arm of the identification test.
# `flexlink-identify` fits the arm's parameters from the bag; another `seed` (controller:
# the phases; simulator: the noise) is the second bag of a cross-validation.
experiment:
  name: deluca_identification
  description: "deluca: multisine excitation on a PD hold, for identification"
  preset: deluca
  duration: 20.0
  rate_hz: 1000.0
  setpoint: [0.0, 0.0]
  controller:
    name: excitation
    amplitude: [0.3, 0.03]
    f_min: 0.2
    f_max: 4.0
    line_spacing: 0.1
    seed: 1
    ramp: 1.0
    kp: [1.9, 0.3]
    kd: [1.5, 0.04]
  simulator:
    noise_position_std: [0.001, 0.001]
    noise_velocity_std: [0.001, 0.001]
    noise_strain_std: [0.001, 0.001]
    seed: 1
