"""The recorder node's parameters and topology, as data (pure: no ROS import)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from flexlink_msgs_py import topics
from flexlink_msgs_py.parameters.table import MODE, Param, ParamTable
from flexlink_msgs_py.topology import Topology

__all__ = ["EXPERIMENT_KEY", "PARAMETERS", "STORAGES", "topology"]

STORAGES = ("mcap", "sqlite3")
#: the bag metadata key (``custom_data``) of the experiment description
EXPERIMENT_KEY = "flexlink/experiment"

PARAMETERS = ParamTable(
    "recorder",
    (
        Param("bag", "str", "", "output directory of the rosbag2 (required; must not exist)"),
        Param("storage", "str", "mcap", "bag storage", choices=STORAGES),
        MODE,
        Param(
            "topics",
            "str_list",
            tuple(topics.TOPIC_TYPES),
            "topics to record",
            choices=tuple(topics.TOPIC_TYPES),
            default_text="every topic of the interface",
        ),
        Param(
            "experiment",
            "str",
            "",
            "YAML description of the run, stored in the bag's metadata (custom_data "
            f"'{EXPERIMENT_KEY}') for scripts/report.py",
        ),
    ),
)


def topology(values: Mapping[str, Any], sim_time: bool = False) -> Topology:
    """The recorder subscribes every topic it records and publishes nothing of its own."""
    wanted = values.get("topics", PARAMETERS["topics"].default)
    return Topology(subscribes=tuple(wanted), publishes=(), sim_time=sim_time)
