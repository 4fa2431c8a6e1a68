"""``SuiteFlexArm``: the :class:`~flexlink_control.envs.flexarm.FlexArm` environment
whose ``step`` drives the suite's simulator node over ROS 2, in lockstep.

Each episode starts a :class:`~flexlink_sim.node.simulator_node.SimulatorNode` in lockstep
mode, in this process, in the environment's own rclpy context, from the episode's initial
state and noise seed (drawn as ``FlexArm`` draws them). A node of the environment
(``flexarm_env``) subscribes ``sim/true_state`` and publishes ``joint_command``. A step
publishes the action as the answer to the state it has (stamped with that state's
stamp, as a controller of the suite answers), and spins until the simulator publishes the
next state. Observation, reward, termination and truncation are ``FlexArm``'s, computed
from the state that came over the topic.

So a transition here is the suite's. For the same seed and actions it equals the pure
environment's bit for bit (``tests/flexlink_control/envs/test_suite.py``): the node's
arm is the same simulator core, the messages carry float64, and the saturation is the
same arithmetic. It is for checking a policy against the real stack, not for training:
each step is a ROS round trip (1.4e3 steps/s here, against 6.8e3 for the pure env; a
reset, which starts a simulator node, 0.3 s).

The ROS graph sees a normal lockstep simulator: ``ros2 topic echo``, a recorder, rviz
all work beside it, in the domain given as ``domain_id``.

Raises (construction):
    EnvConfigError: this process has run the real-time host before. Fast DDS keeps the
        host's profile for the process, and under it the environment's node and the
        simulator would never match (:mod:`flexlink_msgs_py.runtime.fastdds`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import rclpy
from numpy.typing import NDArray
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from flexlink_control.envs.arm import EnvConfigError
from flexlink_control.envs.flexarm import FlexArm, SteppedArm
from flexlink_msgs_py import names, qos, topics
from flexlink_msgs_py.codec import convert
from flexlink_msgs_py.runtime import fastdds
from flexlink_msgs_py.runtime.runner import Spinner
from flexlink_sim.node.simulator_node import SimulatorNode

__all__ = ["SuiteFlexArm"]

FloatArray = NDArray[np.float64]

#: how long a step waits for the simulator's next state [s] (discovery at the first: 10 s)
STEP_TIMEOUT_S = 10.0
START_TIMEOUT_S = 20.0


class _SuiteArm:
    """One episode's simulator node and the environment's answers to it."""

    def __init__(self, env: SuiteFlexArm, x0: FloatArray, seed: int):
        self.env = env
        model = env.arm.model
        n, N = model.n_links, model.n_coordinates
        d = env.disturbance
        params = {
            "preset": str(env.robot),
            "mode": "lockstep",
            "rate_hz": 1.0 / env.arm.dt,
            "duration": env.max_steps * env.arm.dt + 1.0,
            "max_effort": [float(v) for v in env.arm.max_effort],
            "initial_positions": [float(v) for v in x0[:n]],
            "initial_modes": [float(v) for v in x0[n:N]],
            "initial_velocities": [float(v) for v in x0[N : N + n]],
            "gauge_links": [g[0] for g in env.arm.gauges],
            "gauge_positions": [g[1] for g in env.arm.gauges],
            "seed": seed,
            "start_subscribers": [f"{topics.TRUE_STATE}=1"],
            # no re-send: in one process over reliable keep-all nothing is lost, and the last
            # episode's unanswered last state, re-sent, reached the next episode's wait for
            # that stamp (seen: after a pause between episodes, though the env's reader had
            # been replaced)
            "lockstep_resend_s": 0.0,
            "command_source": env.node.get_fully_qualified_name(),
            **{f"disturbance_{k}": [float(v) for v in getattr(d, k)] for k in ("constant", "amplitude")},
            **{f"disturbance_{k}": [float(v) for v in getattr(d, k)] for k in ("frequency", "phase")},
            "disturbance_noise_std": [float(v) for v in d.noise_std],
        }
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.sim_node = SimulatorNode(context=env.context, parameter_overrides=overrides)
        env.spinner.add_node(self.sim_node)
        self.x = np.array(x0, dtype=float)
        self.applied_effort = np.zeros(n)
        self.diverged: str | None = None
        self.stamp_ns = -1
        self.limit = env.arm.max_effort
        self._wait_for(0, START_TIMEOUT_S, "the simulator's step 0")

    def step(self, tau_command: FloatArray) -> bool:
        """Answer the current state with ``tau_command``; False if the simulator diverged."""
        if self.diverged is not None:
            return False
        tau = np.minimum(np.maximum(np.asarray(tau_command, dtype=float), -self.limit), self.limit)
        msg = JointState(name=self.env.joint_names, effort=[float(v) for v in tau_command])
        msg.header.stamp = convert.ns_to_time(self.stamp_ns)
        self.env.command.publish(msg)
        self.applied_effort = tau
        step_ns = round(self.env.arm.dt * 1e9)
        return self._wait_for(self.stamp_ns + step_ns, STEP_TIMEOUT_S, "the simulator's next state")

    def _wait_for(self, stamp_ns: int, timeout_s: float, what: str) -> bool:
        env = self.env
        deadline = time.monotonic() + timeout_s
        while stamp_ns not in env.states:
            if self.sim_node.sim.diverged is not None:  # it publishes nothing more
                self.diverged = self.sim_node.sim.diverged
                return False
            if time.monotonic() > deadline:
                raise TimeoutError(f"no {what} (stamp {stamp_ns} ns) within {timeout_s:g} s")
            env.spinner.spin_once(0.05)
        q, qd = env.states.pop(stamp_ns)
        self.x = np.concatenate([q, qd])
        self.stamp_ns = stamp_ns
        return True

    def close(self) -> None:
        self.env.spinner.remove_node(self.sim_node)
        self.sim_node.destroy_node()


class SuiteFlexArm(FlexArm):
    """``FlexArm`` through the suite's simulator node (module docstring). Arguments as
    ``FlexArm``'s, and ``domain_id``: the ROS domain of the node (default: the
    environment's ``ROS_DOMAIN_ID``, else 0). No measurement noise (give it to the
    simulator node instead, which draws its own)."""

    def __init__(self, *args: Any, domain_id: int | None = None, **kwargs: Any) -> None:
        if fastdds.host_profile_in_force():
            raise EnvConfigError(
                "this process has run the real-time host: Fast DDS keeps its profile, under which "
                "the environment's node and the simulator never match; use another process"
            )
        for noise in ("noise_position", "noise_velocity", "noise_strain"):
            if kwargs.get(noise):
                raise EnvConfigError(f"{noise}: give measurement noise to the simulator node, not here")
        super().__init__(*args, **kwargs)
        self.joint_names = names.joint_names(self.arm.model.n_links)
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.spinner = Spinner(context=self.context)
        self.node = Node("flexarm_env", context=self.context)
        self.spinner.add_node(self.node)
        self.states: dict[int, tuple[FloatArray, FloatArray]] = {}
        self.command = self.node.create_publisher(JointState, topics.JOINT_COMMAND, qos.LOCKSTEP_QOS)
        self.node.create_subscription(JointState, topics.TRUE_STATE, self._on_true_state, qos.state_qos(True))
        self._arm: _SuiteArm | None = None

    def _on_true_state(self, msg: JointState) -> None:
        stamp = convert.time_to_ns(msg.header.stamp)
        self.states[stamp] = (np.array(msg.position, dtype=float), np.array(msg.velocity, dtype=float))

    def _start_arm(self, x0: FloatArray, seed: int) -> SteppedArm:
        if self._arm is not None:
            self._arm.close()
        self.states.clear()
        self._arm = _SuiteArm(self, x0, seed)
        return self._arm

    def close(self) -> None:
        if self._arm is not None:
            self._arm.close()
            self._arm = None
        if self.context.ok():
            self.spinner.shutdown()
            self.node.destroy_node()
            rclpy.shutdown(context=self.context)
        super().close()
