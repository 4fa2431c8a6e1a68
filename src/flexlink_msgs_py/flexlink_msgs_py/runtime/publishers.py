"""Which node published a message: rclpy's message info and the ROS graph.

:func:`with_message_info` makes a subscription callback that receives the message and
its ``MessageInfo`` (the publisher's GID among it) under every executor. The pip
EventsExecutor of Kilted (rclpy 9.1.2) calls a two-argument callback with one argument,
the ``(message, info)`` tuple, and a plain ``def cb(msg, info)`` fails inside it with
``SystemError: null argument to internal routine`` (measured here); the single-threaded
executor calls it with two. The wrapper takes both.

:class:`PublisherDirectory` names a GID by the graph (``get_publishers_info_by_topic``),
caching what it found and asking again, at most every ``retry_s``, for a GID the graph
does not list yet (discovery of a new publisher can lag its first message) or lists
without its node yet (``_NODE_NAME_UNKNOWN_``: the endpoint was discovered before the
participant's node names, seen here when the recorder joined a running publisher).
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable
from typing import Any

from rclpy.node import Node

__all__ = ["PublisherDirectory", "gid_key", "with_message_info"]

_UNKNOWN = "_NODE_NAME_UNKNOWN_"  # what the graph says of an endpoint before its node

_TWO = inspect.Signature(
    [inspect.Parameter(n, inspect.Parameter.POSITIONAL_ONLY) for n in ("message", "message_info")]
)


def with_message_info(callback: Callable[[Any, dict[str, Any]], None]) -> Callable[..., None]:
    """``callback(message, info)`` as a subscription callback rclpy gives message info to."""

    def on_message(*args: Any) -> None:
        message, info = args[0] if len(args) == 1 else args
        callback(message, info)

    on_message.__signature__ = _TWO  # type: ignore[attr-defined]  # rclpy reads it: two arguments
    return on_message


def gid_key(info: dict[str, Any]) -> str:
    """The publisher's GID from a ``MessageInfo``, in hex ('' if the middleware gave none)."""
    gid = info.get("publisher_gid") or {}
    return bytes(gid.get("data") or b"").hex()


class PublisherDirectory:
    """GID (hex, :func:`gid_key`) → the publishing node's fully qualified name."""

    def __init__(self, node: Node, retry_s: float = 0.5) -> None:
        self.node = node
        self.retry_s = retry_s
        self._names: dict[str, str] = {}
        self._asked: dict[str, float] = {}  # topic → when the graph was last asked

    def lookup(self, topic: str, key: str, force: bool = False) -> str | None:
        """The node behind ``key`` on ``topic``, or None while the graph does not list it.
        ``force`` asks the graph even if it was asked less than ``retry_s`` ago."""
        name = self._names.get(key)
        if name is not None or not key:
            return name
        now = time.monotonic()
        if not force and now - self._asked.get(topic, -float("inf")) < self.retry_s:
            return None
        self._asked[topic] = now
        for info in self.node.get_publishers_info_by_topic(self.node.resolve_topic_name(topic)):
            if info.node_name == _UNKNOWN:
                continue
            found = bytes(info.endpoint_gid).hex()
            ns = info.node_namespace.rstrip("/")
            self._names[found] = f"{ns}/{info.node_name}"
        return self._names.get(key)
