"""Gymnasium environments of the flexible arm (pure: no ROS import).

Importing this package registers them::

    import gymnasium as gym
    import flexlink_control.envs  # registers flexlink/FlexArm-v0
    env = gym.make("flexlink/FlexArm-v0", robot="deluca", task="rest_to_rest")
    envs = gym.make_vec("flexlink/FlexArm-v0", num_envs=1024, vectorization_mode="vector_entry_point")

or, without the import, ``gym.make("flexlink_control.envs:flexlink/FlexArm-v0")``.
``vector_entry_point`` is :class:`FlexArmVector`, all arms on the batched core.
``flexlink/FlexArmSuite-v0`` is :class:`flexlink_control.envs.suite.SuiteFlexArm`, whose
step drives the suite's simulator node over ROS 2 (imported only when it is made).
"""

from __future__ import annotations

import gymnasium as gym

from flexlink_control.envs.arm import ArmSetup, EnvConfigError, ObservationLayout, arm_setup
from flexlink_control.envs.flexarm import FlexArm, render_arm
from flexlink_control.envs.task import TASKS, RewardWeights, Task, TaskError, task
from flexlink_control.envs.vector import FlexArmVector

__all__ = [
    "ENV_ID",
    "SUITE_ENV_ID",
    "TASKS",
    "ArmSetup",
    "EnvConfigError",
    "FlexArm",
    "FlexArmVector",
    "ObservationLayout",
    "RewardWeights",
    "Task",
    "TaskError",
    "arm_setup",
    "render_arm",
    "task",
]

#: the id the environment is registered under
ENV_ID = "flexlink/FlexArm-v0"
#: the same environment through the suite's simulator node (imports rclpy when made)
SUITE_ENV_ID = "flexlink/FlexArmSuite-v0"

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="flexlink_control.envs.flexarm:FlexArm",
        vector_entry_point="flexlink_control.envs.vector:FlexArmVector",
    )
if SUITE_ENV_ID not in gym.registry:
    gym.register(id=SUITE_ENV_ID, entry_point="flexlink_control.envs.suite:SuiteFlexArm")
