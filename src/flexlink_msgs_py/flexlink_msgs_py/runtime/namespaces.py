"""A suite under one ROS namespace (``launch.py --namespace /arm1``).

``__ns`` moves the nodes and with them the relative topics; the two absolute topics of
the interface move too: ``/clock`` (each suite's simulator has its own sim time) and
``/diagnostics``. docs/interface.md.
"""

from __future__ import annotations

from flexlink_msgs_py import topics

__all__ = ["check_namespace", "namespace_remaps"]


def namespace_remaps(namespace: str) -> list[str]:
    """Remap rules that put a suite in ``namespace``; none for the root namespace."""
    if namespace == "/":
        return []
    return [f"__ns:={namespace}", *(f"{t}:={namespace}{t}" for t in (topics.CLOCK, topics.DIAGNOSTICS))]


def check_namespace(namespace: str) -> str | None:
    """Why ``namespace`` is not a valid ROS 2 node namespace, or None (rclpy's rules)."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    try:
        validate_namespace(namespace)
    except InvalidNamespaceException as exc:
        return f"--namespace {namespace!r}: {str(exc).splitlines()[0]}"
    return None
