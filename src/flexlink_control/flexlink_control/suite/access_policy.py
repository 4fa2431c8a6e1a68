"""The suite's access-control policy, from its topologies (pure: no ROS import).

An SROS2 policy (``policy.xml``, format 0.2.0): one enclave per node of the suite
(``/flexlink/<node>``), allowed to publish and subscribe exactly what its topology says
(:mod:`flexlink_control.suite.wiring`), plus what every rclpy node uses (``/rosout``,
``/parameter_events``, its parameter services) and, for a controller, its lifecycle
services. With DDS security (a ROS 2 install whose DDS has the security plugins, which
the pip Fast DDS wheel has not: docs/security.md), ``ros2 security create_permission``
turns it into signed permissions, and only the controllers may publish commands.
``launch.py EXPERIMENT --print-policy FILE`` writes it for that suite.

One more enclave, ``/flexlink/operator``, is the suite's operator: the tools that steer a
running suite (``switch_controller.py``, ``send_trajectory.py``, ``ros2 param set``, a
reset). It alone may send references, call the controllers' lifecycle services, the
resets and the nodes' parameter services. Under enforcement a process without an enclave
of the keystore cannot join at all, so these are then all that any process may do.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from xml.sax.saxutils import escape

from flexlink_msgs_py.topology import Topology

__all__ = ["ENCLAVE_ROOT", "LIFECYCLE_SERVICES", "OPERATOR", "PARAMETER_SERVICES", "policy_xml"]

#: the enclaves' root: a node ``simulator`` runs in ``/flexlink/simulator``
ENCLAVE_ROOT = "/flexlink"

#: what rclpy gives every node
PARAMETER_SERVICES = (
    "~/describe_parameters",
    "~/get_parameter_types",
    "~/get_parameters",
    "~/get_type_description",
    "~/list_parameters",
    "~/set_parameters",
    "~/set_parameters_atomically",
)
LIFECYCLE_SERVICES = (
    "~/change_state",
    "~/get_available_states",
    "~/get_available_transitions",
    "~/get_state",
    "~/get_transition_graph",
)
COMMON_PUBLISH = ("/rosout", "/parameter_events")
COMMON_SUBSCRIBE = ("/parameter_events",)

#: the operator's node name and enclave (``<ENCLAVE_ROOT>/operator``)
OPERATOR = "operator"
#: what the operator's tools publish: the references (send_trajectory.py, a user's sender)
OPERATOR_PUBLISH = ("joint_reference", "force_reference")
#: what they read: who the controllers are, their verdicts, the suite's clock
OPERATOR_SUBSCRIBE = ("controller_handoff", "/diagnostics", "joint_states")


def _block(tag: str, kind: str, names: Iterable[str], indent: str) -> list[str]:
    names = sorted(set(names))
    if not names:
        return []
    lines = [f'{indent}<{tag}s {kind}="ALLOW">']
    lines += [f"{indent}  <{tag}>{escape(n)}</{tag}>" for n in names]
    lines.append(f"{indent}</{tag}s>")
    return lines


def policy_xml(
    topologies: Mapping[str, Topology],
    lifecycle: Iterable[str] = (),
    services: Mapping[str, Iterable[str]] | None = None,
    namespace: str = "/",
) -> str:
    """The policy of a suite: ``topologies`` by node name; ``lifecycle`` the managed
    nodes; ``services`` each node's own services (e.g. ``~/reset``)."""
    managed, own = set(lifecycle), dict(services or {})
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<policy version="0.2.0">', "  <enclaves>"]
    for node, io in topologies.items():
        extra = set(PARAMETER_SERVICES) | set(own.get(node, ()))
        if node in managed:
            extra |= set(LIFECYCLE_SERVICES)
        lines += [f'    <enclave path="{ENCLAVE_ROOT}/{escape(node)}">', "      <profiles>"]
        lines.append(f'        <profile ns="{escape(namespace)}" node="{escape(node)}">')
        indent = " " * 10
        lines += _block("topic", "publish", [*io.publishes, *COMMON_PUBLISH], indent)
        lines += _block("topic", "subscribe", [*io.subscriptions, *COMMON_SUBSCRIBE], indent)
        lines += _block("service", "reply", extra, indent)
        lines += ["        </profile>", "      </profiles>", "    </enclave>"]
    requests = [
        f"{node}/{service.removeprefix('~/')}"
        for node in topologies
        for service in (
            *PARAMETER_SERVICES,
            *own.get(node, ()),
            *(LIFECYCLE_SERVICES if node in managed else ()),
        )
    ]
    lines += [f'    <enclave path="{ENCLAVE_ROOT}/{OPERATOR}">', "      <profiles>"]
    lines.append(f'        <profile ns="{escape(namespace)}" node="{OPERATOR}">')
    indent = " " * 10
    lines += _block("topic", "publish", [*OPERATOR_PUBLISH, *COMMON_PUBLISH], indent)
    lines += _block("topic", "subscribe", [*OPERATOR_SUBSCRIBE, *COMMON_SUBSCRIBE], indent)
    lines += _block("service", "request", requests, indent)
    lines += ["        </profile>", "      </profiles>", "    </enclave>"]
    lines += ["  </enclaves>", "</policy>", ""]
    return "\n".join(lines)
