"""Independent joint PD, τ = K_p (θ_d − θ) + K_d (θ̇_d − θ̇): a flexlink controller plugin."""

from dataclasses import dataclass

import numpy as np

from flexlink_control.laws.plugins import ControllerPlugin, gain
from flexlink_control.laws.protocol import ControlOutput


@dataclass(frozen=True)
class PDGains:  # each field is a parameter of the node: kp, kd, one value per joint
    kp: np.ndarray = gain(1.0, "N m/rad", "K_p of the joint PD")
    kd: np.ndarray = gain(0.5, "N m s/rad", "K_d of the joint PD")


class JointPD:
    inputs = frozenset({"joints"})  # measured θ, θ̇ from joint_states

    def __init__(self, gains: PDGains):
        self.gains = gains  # the node replaces them on a valid parameter set

    def reset(self):  # on every activation
        pass

    def compute(self, sample, reference):
        g = self.gains
        e, e_dot = reference.theta - sample.theta, reference.theta_dot - sample.theta_dot
        return ControlOutput(g.kp * e + g.kd * e_dot)


PLUGIN = ControllerPlugin(name="example_pd", law=JointPD, gains_type=PDGains)
