# The energy-based law (5.23) on the De Luca & Siciliano arm, θd = (0.2, 0.3) rad.
# The seed's gains do not carry over: joint 2 of this arm sees an effective inertia of
# 2.3e-4 kg m^2 (the Schur complement of M at rest), so K_d2 = 23.3 N m s/rad puts a
# pole near 1e5 rad/s, far beyond what a 1 kHz sampled law can hold (pure-core run of
# the seed's gains: joint 2 ends 6.9 rad off after 15 s). These gains keep joint 2's
# loop at K_d2 / 2.3e-4 = 350 rad/s and were picked by a pure-core sweep (README):
# 15 s errors (0.0005, 0.0037) rad, RMS of v11 over the last 5 s 0.0046.
experiment:
  name: deluca_energy
  description: "deluca: energy-based control, Kp (1.9, 0.3), Kd (1.5, 0.08), Ki (5, 5), base strain"
  preset: deluca
  duration: 20.0
  rate_hz: 1000.0
  setpoint: [0.2, 0.3]
  controller:
    name: energy
    kp: [1.9, 0.3]
    kd: [1.5, 0.08]
    ki: [5.0, 5.0]
