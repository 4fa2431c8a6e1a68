"""What a node subscribes and publishes, as data (pure: no ROS import).

Each node has one pure function from its configuration to a :class:`Topology`; the node
creates its subscriptions and publishers from it, and the launcher counts, from the
topologies of every node of a suite, how many subscribers each lockstep publisher must
see matched before it sends (:func:`subscriber_counts`). A node that gains a
subscription therefore changes the count with it; ``tests/integration/test_topology.py``
holds each node's real entities equal to its function's.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from flexlink_msgs_py import topics

__all__ = ["Topology", "publisher_counts", "subscriber_counts"]


@dataclass(frozen=True)
class Topology:
    """Topic names (as in :mod:`flexlink_msgs_py.topics`, relative unless absolute).

    Attributes:
        subscribes / publishes: the node's own subscriptions and publishers.
        sim_time: the node runs on sim time, so rclpy subscribes ``/clock`` for it too.
    """

    subscribes: tuple[str, ...]
    publishes: tuple[str, ...]
    sim_time: bool = False

    @property
    def subscriptions(self) -> tuple[str, ...]:
        """Every subscription the node holds, the sim-time clock's included."""
        return self.subscribes + ((topics.CLOCK,) if self.sim_time else ())


def subscriber_counts(nodes: Iterable[Topology]) -> dict[str, int]:
    """Subscriptions per topic over ``nodes`` (a topic nobody subscribes to is absent)."""
    return _count(node.subscriptions for node in nodes)


def publisher_counts(nodes: Iterable[Topology]) -> dict[str, int]:
    """Publishers per topic over ``nodes`` (a topic nobody publishes is absent)."""
    return _count(node.publishes for node in nodes)


def _count(per_node: Iterable[tuple[str, ...]]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for node_topics in per_node:
        for topic in node_topics:
            counts[topic] = counts.get(topic, 0) + 1
    return counts
