# Seed §5.2.5.2, Fig. 5.5: the energy-based law (5.23) on the book's model, with the
# seed's gains and the measured strain at the base of each link, w''_i(0, t). The law
# needs no model and no estimator: θ and θ̇ from joint_states, w'' from strain.
# (5.23) as implemented has the two errata of docs/errata.md corrected (damping on θ̇,
# a single minus on the strain term).
#
# This run cannot behave as the seed's Fig. 5.5/5.6 show, and it is shipped to show why.
# The book's M (5.86) is not positive definite, and the joint block of its inverse,
# N11 = [M⁻¹]11 (θ̈ = N11 τ + …), has eigenvalues −1.10 and −0.25: a positive torque
# accelerates the joint backwards. Any decentralised PD law, (5.23) included, then pushes
# the joints away from the set-point, and the stability proof (5.24–5.28) fails because
# its kinetic energy is not positive. Measured through ROS (lockstep, in-process):
# θ = (−6.4, −2.9) rad at 0.5 s, and the simulator stops integrating at 5.6 s when a
# modal coordinate passes 1e3. Inverse dynamics and sliding mode work on the book because
# they multiply by the model's own (negative) inertia. deluca_energy is the physical run.
experiment:
  name: seed_5_2_5_2_energy
  description: "§5.2.5.2: energy-based control, Kp (1.9, 5.6), Kd (7.2, 23.3), Ki (0.1, 0.1), base strain"
  preset: book
  duration: 30.0
  rate_hz: 1000.0
  setpoint: [1.0, 1.4]
  controller:
    name: energy
    kp: [1.9, 5.6]
    kd: [7.2, 23.3]
    ki: [0.1, 0.1]
