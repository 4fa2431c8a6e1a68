"""Noticing a jump of a node's ROS clock, as a sim-time node sees ``/clock`` jump.

A node on sim time follows whatever publishes ``/clock``: a simulator being reset, a bag
replayed in a loop, another clock source appearing. Time going backwards breaks anything
that keeps state over time (a Kalman filter, an integral, "answered up to stamp s"),
and a large jump forwards would bridge a gap the state never saw. rcl reports such jumps
to callbacks registered on the clock; this wraps that for the flexlink nodes. A node on
wall time (``use_sim_time`` false) gets no calls: rcl reports jumps of a clock override
only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from rclpy.clock import ClockChange, JumpHandle, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.node import Node

__all__ = ["clock_publishers", "describe_jump", "watch_clock_jumps"]


def watch_clock_jumps(node: Node, on_jump: Callable[[float], None], min_forward_s: float) -> JumpHandle:
    """Call ``on_jump(delta_s)`` each time ``node``'s ROS clock jumps backwards (by any
    amount, ``delta_s`` < 0) or forwards by more than ``min_forward_s`` seconds.

    The call comes from the executor, inside the ``/clock`` callback, after the new time
    is set. Keep the returned handle alive as long as the node is (the node keeps it when
    stored as an attribute)."""
    if not min_forward_s > 0.0:
        raise ValueError(f"min_forward_s must be > 0, got {min_forward_s}")

    def after_jump(jump: TimeJump) -> None:
        if jump.clock_change == ClockChange.ROS_TIME_NO_CHANGE:
            on_jump(jump.delta.nanoseconds * 1e-9)

    threshold = JumpThreshold(
        min_forward=Duration(nanoseconds=round(min_forward_s * 1e9)),
        min_backward=Duration(nanoseconds=-1),
        on_clock_change=False,
    )
    return node.get_clock().create_jump_callback(threshold, post_callback=after_jump)


def describe_jump(delta_s: float, publishers: Sequence[str] = ()) -> str:
    """``/clock jumped back by 4.004 s`` (or ``forward``), for a node's diagnostic; with
    the graph's ``/clock`` publishers, ``… (/clock from /simulator, /intruder)``."""
    text = f"/clock jumped {'back' if delta_s < 0 else 'forward'} by {abs(delta_s):.6g} s"
    return f"{text} (/clock from {', '.join(publishers)})" if publishers else text


def clock_publishers(node: Node) -> list[str]:
    """The nodes the graph says publish this node's ``/clock``, by full name, sorted: a
    jump's diagnostic names them, so a second clock source (a replayed bag, a spoofer)
    is seen. The message itself does not say who sent it."""
    infos = node.get_publishers_info_by_topic(node.resolve_topic_name("/clock"))
    return sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos})
