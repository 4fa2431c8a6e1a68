"""The recorder node's parameters and topology, as data (pure: no ROS import)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from flexlink_msgs_py import topics
from flexlink_msgs_py.parameters.table import MODE, Param, ParamTable, topic_counts
from flexlink_msgs_py.topology import Topology

__all__ = ["EXPERIMENT_KEY", "PARAMETERS", "READY", "STORAGES", "ready_requirements", "topology"]

STORAGES = ("mcap", "sqlite3")
#: the bag metadata key (``custom_data``) of the experiment description
EXPERIMENT_KEY = "flexlink/experiment"
#: the message of the recorder's status on recorder/status once every reader has matched
READY = "ready"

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
        Param(
            "ready_publishers",
            "str_list",
            ("",),
            "'topic=count' publishers each recorded topic must have matched before the "
            "recorder says 'ready' on recorder/status (a simulator with wait_for_recorder "
            "waits for it; scripts/launch.py derives them from the suite's topology); "
            "none: ready at once",
        ),
    ),
)


def ready_requirements(values: Mapping[str, Any]) -> dict[str, int]:
    """``ready_publishers`` parsed: only topics the recorder records.

    Raises:
        ParameterError: an entry is not ``topic=count`` for a recorded topic.
    """
    recorded = values.get("topics", PARAMETERS["topics"].default)
    return topic_counts(values.get("ready_publishers", ()), recorded, "ready_publishers")


def topology(values: Mapping[str, Any], sim_time: bool = False) -> Topology:
    """The recorder subscribes every topic it records and publishes its status."""
    wanted = values.get("topics", PARAMETERS["topics"].default)
    return Topology(subscribes=tuple(wanted), publishes=(topics.RECORDER_STATUS,), sim_time=sim_time)
