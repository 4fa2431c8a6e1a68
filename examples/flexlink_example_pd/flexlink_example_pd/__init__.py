"""Independent joint PD, τ = K_p (θ_d − θ) + K_d (θ̇_d − θ̇): a flexlink controller plugin."""

import numpy as np

from flexlink_control.interface import ControlOutput
from flexlink_control.plugins import ControllerPlugin
from flexlink_msgs_py.param_table import POSITIVE, Param, PerJoint


class JointPD:
    inputs = frozenset({"joints"})  # measured θ, θ̇ from joint_states

    def __init__(self, gains):
        self.gains = gains  # (kp, kd), each (n,); the node replaces them on a valid set

    def reset(self):  # on every activation
        pass

    def compute(self, sample, reference):
        kp, kd = self.gains
        e, e_dot = reference.theta - sample.theta, reference.theta_dot - sample.theta_dot
        return ControlOutput(kp * e + kd * e_dot)


def gain(name, default, units):
    text = f"{name} of the joint PD"
    return Param(name, "float_list", PerJoint((default,)), text, units, POSITIVE, length="n", dynamic=True)


PLUGIN = ControllerPlugin(
    name="example_pd",
    law=JointPD,
    parameters=(gain("kp", 1.0, "N m/rad"), gain("kd", 0.5, "N m s/rad")),
    make_gains=lambda v: (np.array(v["kp"]), np.array(v["kd"])),
)
