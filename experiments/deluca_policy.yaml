# A learned policy as the controller: the linear policy examples/learn_to_reach.py learned
# by random search over the Gymnasium environment (flexlink_control.envs, 60 iterations,
# seed 0), put in front of the suite unchanged by the policy plugin
# (flexlink_control.laws.policy). Trained for targets within ±0.3 rad, 3 s episodes and
# |τ| ≤ 1 N m, so the simulator and the controller saturate there too. policy_file is
# relative to this file, as a robot file is.
experiment:
  name: deluca_policy
  description: "deluca: a linear policy learned in the Gymnasium environment (ARS)"
  preset: deluca
  duration: 3.0
  rate_hz: 1000.0
  setpoint: [0.2, 0.25]
  controller:
    name: policy
    policy: flexlink_control.laws.policy:LinearPolicy
    policy_file: policies/deluca_ars_linear.npz
    max_effort: [1.0, 1.0]
  simulator:
    max_effort: [1.0, 1.0]
