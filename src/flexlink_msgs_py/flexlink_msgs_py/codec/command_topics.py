"""The two command topics on the wire (docs/interface.md; pure: no ROS import).

* ``joint_command`` (sensor_msgs/JointState): names ``joint1..n``, ``effort`` = the
  torques [N·m], ``header.stamp`` = the stamp of the state the command answers. What the
  suite's controllers publish: with the stamp the simulator times a command exactly,
  never applies an older answer over a newer one, and in lockstep takes only the answer
  to the step that is out. ``position`` and ``velocity`` are optional: the suite's
  controllers put there the reference their law followed for that state, θ_d [rad] and
  θ̇_d [rad/s] (the set-point, or the trajectory or shaped move sampled at the stamp),
  so a recording shows what was tracked. The simulator checks them (one finite value per
  joint, or empty) and applies only the effort. A name that is not a joint of the arm
  (``joint3`` on two joints) makes the whole command invalid.
* ``effort_controller/commands`` (std_msgs/Float64MultiArray, ros2_control's
  JointGroupEffortController layout): the torques, unstamped. What a controller
  publishes with ``command_topic: effort_controller/commands`` (to drive a ros2_control
  arm), and what the simulator also accepts from outside senders.

Both are read from raw bytes (:mod:`flexlink_msgs_py.codec.cdr`); a malformed or invalid one
raises :class:`~flexlink_msgs_py.errors.ConversionError`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexlink_msgs_py import names, topics
from flexlink_msgs_py.codec import cdr
from flexlink_msgs_py.errors import ConversionError

__all__ = ["COMMAND_TOPICS", "CommandReader", "CommandWriter"]

FloatArray = NDArray[np.float64]

#: the command topics, stamped first
COMMAND_TOPICS = (topics.JOINT_COMMAND, topics.EFFORT_COMMANDS)


class CommandReader:
    """Reads the commands of an arm with ``n_joints`` joints."""

    def __init__(self, n_joints: int):
        self.n_joints = n_joints
        self._joints = cdr.JointStateReader(
            names.joint_names(n_joints), required=(False, False, True), exact=True
        )

    def read(self, topic: str, data: bytes) -> tuple[FloatArray, int | None]:
        """(τ ``(n,)`` [N·m], the stamp it answers [ns], or None if unstamped)."""
        if topic == topics.JOINT_COMMAND:
            sample = self._joints.read(data)
            assert sample.effort is not None  # required
            return sample.effort, sample.stamp_ns
        tau = cdr.decode_float64_array(data).data
        if tau.shape != (self.n_joints,):
            raise ConversionError(f"expected {self.n_joints} efforts, got {tau.size}")
        if not np.all(np.isfinite(tau)):
            raise ConversionError("effort command contains non-finite values")
        return tau, None


class CommandWriter:
    """Serialises the commands of an arm with ``n_joints`` joints for ``topic`` (one of
    :data:`COMMAND_TOPICS`)."""

    def __init__(self, n_joints: int, topic: str):
        if topic not in COMMAND_TOPICS:
            raise ValueError(f"not a command topic: {topic!r}")
        self.topic = topic
        self.n_joints = n_joints
        self._joints = cdr.JointStateEncoder(names.joint_names(n_joints), arrays=(True, True, True))

    def encode(self, stamp_ns: int, tau: FloatArray, theta_d: FloatArray, theta_d_dot: FloatArray) -> bytes:
        """The command τ ``(n,)`` answering the state of ``stamp_ns``, with the reference it
        followed, θ_d and θ̇_d ``(n,)`` (on ``joint_command`` only: the other has no room)."""
        if self.topic == topics.JOINT_COMMAND:
            return self._joints.encode(stamp_ns, theta_d, theta_d_dot, tau)
        if np.shape(tau) != (self.n_joints,):
            raise ConversionError(f"{np.size(tau)} efforts for {self.n_joints} joints")
        return cdr.encode_float64_array(tau)
