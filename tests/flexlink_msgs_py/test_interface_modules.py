"""The pure modules of the interface package: topologies, progress lines, and that reading
a bag loads no rclpy."""

from __future__ import annotations

import subprocess
import sys

from flexlink_msgs_py import topics
from flexlink_msgs_py.runtime import progress
from flexlink_msgs_py.topology import Topology, publisher_counts, subscriber_counts


def test_subscriber_counts_add_the_sim_time_clock():
    nodes = [
        Topology((topics.JOINT_STATES, topics.CLOCK), (), sim_time=True),  # records /clock and runs on it
        Topology((topics.JOINT_STATES, topics.STRAIN), (topics.STATE_ESTIMATE,), sim_time=True),
        Topology((topics.EFFORT_COMMANDS,), (topics.JOINT_STATES,)),
    ]
    assert subscriber_counts(nodes) == {
        topics.JOINT_STATES: 2,
        topics.CLOCK: 3,
        topics.STRAIN: 1,
        topics.EFFORT_COMMANDS: 1,
    }


def test_publisher_counts_count_each_publisher_once():
    nodes = [
        Topology((), (topics.EFFORT_COMMANDS, topics.DIAGNOSTICS)),
        Topology((), (topics.EFFORT_COMMANDS, topics.DIAGNOSTICS)),
        Topology((topics.EFFORT_COMMANDS,), (topics.JOINT_STATES,)),
    ]
    assert publisher_counts(nodes) == {
        topics.EFFORT_COMMANDS: 2,
        topics.DIAGNOSTICS: 2,
        topics.JOINT_STATES: 1,
    }


def test_progress_lines_round_trip_among_other_output():
    text = "\n".join(
        [
            "[INFO] [1.0] [simulator]: t = 1.00 s",
            progress.format_line(progress.PROGRESS, {"sim_time_s": 1.0, "real_time_factor": 0.5}),
            "[INFO] [2.0] [launch]: " + progress.format_line(progress.DONE, {"steps": 2000}),
            '{"flexlink_progress":"progress","sim_time_s":',  # cut by a killed process
        ]
    )
    assert progress.parse_lines(text) == [
        {"flexlink_progress": "progress", "sim_time_s": 1.0, "real_time_factor": 0.5},
        {"flexlink_progress": "done", "steps": 2000},
    ]
    assert [r["steps"] for r in progress.parse_lines(text, progress.DONE)] == [2000]


def test_reading_bags_and_the_pure_modules_import_no_rclpy():
    code = (
        "import sys\n"
        "import flexlink_msgs_py.bag.reader, flexlink_msgs_py.parameters.table, flexlink_msgs_py.topology\n"
        "import flexlink_msgs_py.runtime.progress, flexlink_msgs_py.runtime.stamp_join\n"
        "import flexlink_msgs_py.errors\n"
        "import flexlink_sim.node.spec, flexlink_estimation.node.spec\n"
        "import flexlink_control.suite.registry, flexlink_control.suite.experiment\n"
        "import flexlink_control.studies.montecarlo\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'sensor_msgs', 'std_msgs'))\n"
        "assert not bad, bad\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert out.returncode == 0, out.stderr
