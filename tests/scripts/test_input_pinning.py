"""Every input of the suite's nodes is taken from the node the topology names (issue 32):
a spoofer on the domain (tests/scripts/spoofer.py) publishes a fake world on
``joint_states`` and ``state_estimate`` (stamps just ahead of the real ones, and one far in
the future) and hand-over statuses for ``/ghost`` and for the suite's controller. The
estimator and the controller refuse its states, the simulator its statuses, each counted
and named; the arm does what the controller alone makes it do. The processes form: there
the nodes read their inputs over DDS (in the host form they come by a call)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from test_command_claim import run

ROOT = Path(__file__).resolve().parents[2]
SPOOFER = Path(__file__).resolve().parent / "spoofer.py"
EXPERIMENT = ROOT / "experiments" / "deluca_lqr_kf_disturbed.yaml"
CONTROLLER = "/lqr_controller"
FORM = ("--form", "processes")
TYPESTORE = get_typestore(Stores.ROS2_KILTED)


def last_values(run_data, node: str) -> dict[str, str]:
    return [d for d in run_data.diagnostics if d.name == node][-1].values


def stamps(bag: Path, topic: str) -> set[int]:
    """The header stamps [ns] of ``topic``'s messages in the bag that the simulator's or the
    controller's own publishers sent (by frame: the spoofer marks its own)."""
    out: set[int] = set()
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        for conn, _, data in reader.messages(connections=connections):
            msg = TYPESTORE.deserialize_cdr(data, conn.msgtype)
            if msg.header.frame_id != "spoofer":
                out.add(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
    return out


def assert_refused_and_named(fought, printed: str) -> None:
    sent = re.search(r"spoofer: sent (\d+) states", printed)
    assert sent, printed
    assert int(sent.group(1)) > 0, printed  # it did speak
    for node in ("/estimator", CONTROLLER):
        values = last_values(fought, node)
        assert int(values["refused_inputs"]) > 0, (node, values)
        assert "/spoofer" in values["refused_inputs_by_node"], (node, values)
    sim = last_values(fought, "/simulator")
    assert (sim["command_claim"], sim["claim_moves"]) == (CONTROLLER, "0"), sim
    # both statuses refused: /ghost from a node that is no suite controller, and the one
    # that names the controller but comes from the spoofer
    assert "/spoofer" in sim["refused_inputs_by_node"], sim
    assert "refused controller_handoff from /spoofer" in printed, printed


@pytest.mark.process
def test_a_spoofed_world_changes_nothing_in_lockstep(tmp_path):
    duration = 1.0
    clean, _ = run(tmp_path, "clean", True, duration, [], *FORM, experiment=EXPERIMENT)
    fought, printed = run(
        tmp_path, "fought", True, duration, [[str(SPOOFER), "--controller", CONTROLLER]], *FORM,
        experiment=EXPERIMENT,
    )  # fmt: skip
    assert_refused_and_named(fought, printed)
    # the arm did exactly what the controller alone made it do
    np.testing.assert_array_equal(fought.true_state.position, clean.true_state.position)
    np.testing.assert_array_equal(fought.command, clean.command)


@pytest.mark.realtime
def test_a_spoofed_world_is_refused_in_real_time(tmp_path):
    fought, printed = run(
        tmp_path, "fought", False, 3.0, [[str(SPOOFER), "--controller", CONTROLLER]], *FORM,
        experiment=EXPERIMENT,
    )  # fmt: skip
    assert_refused_and_named(fought, printed)
    # every command answers a state the simulator published: none the spoofer's (its
    # stamps are 0.5 ms off every real one)
    bag = tmp_path / "fought"
    answered = stamps(bag, "/joint_command")
    assert answered, "no command recorded"
    assert answered <= stamps(bag, "/sim/true_state")
