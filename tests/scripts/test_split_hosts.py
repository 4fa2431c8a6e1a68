"""scripts/split_hosts.py: the suite across two network namespaces joined by a veth pair."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from ros_harness import fresh_domain_id
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

ROOT = Path(__file__).resolve().parents[2]
SPLIT = ("-m", "flexlink_control.cli.split_hosts")
LAUNCH = ("-m", "flexlink_control.cli.launch")
CHAIN = ROOT / "experiments" / "seed_5_3_4_2_sliding_mode.yaml"  # simulator → estimator → sliding mode
TYPESTORE = get_typestore(Stores.ROS2_KILTED)
LOOP = ["/sim/true_state", "/joint_states", "/state_estimate", "/joint_command"]


def _namespaces_allowed() -> str | None:
    """Why this machine cannot make network namespaces, or None (tried, then undone)."""
    name = f"flexlink_probe_{os.getpid()}"
    try:
        out = subprocess.run(["ip", "netns", "add", name], capture_output=True, text=True, check=False)
    except FileNotFoundError:
        return "no 'ip' command (iproute2)"
    if out.returncode != 0:
        return f"'ip netns add' is not allowed here: {out.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", name], capture_output=True, check=False)
    return None


WHY_NOT = _namespaces_allowed()
pytestmark = pytest.mark.skipif(WHY_NOT is not None, reason=f"network namespaces: {WHY_NOT}")


def loop_data(path: Path) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    with Reader(path) as reader:
        for conn in reader.connections:
            if conn.topic in LOOP:
                messages = reader.messages(connections=[conn])
                out[conn.topic] = [repr(TYPESTORE.deserialize_cdr(d, conn.msgtype)) for _, _, d in messages]
    return out


@pytest.fixture(scope="module")
def one_host_bag(tmp_path_factory) -> Path:
    bag = tmp_path_factory.mktemp("one_host") / "bag"
    cmd = [sys.executable, *LAUNCH, str(CHAIN), "--lockstep", "--duration", "1", "--bag", str(bag)]
    out = subprocess.run(
        [*cmd, "--domain-id", str(fresh_domain_id())],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    return bag


@pytest.mark.parametrize("discovery", ["multicast", "static-peers"])
def test_the_loop_closes_across_two_hosts_and_records_what_one_host_records(
    one_host_bag, tmp_path, discovery
):
    """Simulator and recorder in one namespace, estimator and controllers in the other:
    lockstep over the veth pair gives the very bag of the one-host run (every step of the
    loop, the same values), the traffic went over the link both ways, and no namespace is
    left behind."""
    bag = tmp_path / "bag"
    tag = 5000 + os.getpid() % 1000
    cmd = [sys.executable, *SPLIT, str(CHAIN), "--lockstep", "--duration", "1", "--bag", str(bag)]
    cmd += ["--discovery", discovery, "--domain-id", str(fresh_domain_id()), "--tag", str(tag)]
    cmd += ["--timeout", "120"]  # under this test's own, so the script still removes the namespaces
    out = subprocess.run(
        [*cmd, "--json", str(tmp_path / "link.json")],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    split, alone = loop_data(bag), loop_data(one_host_bag)
    assert sorted(split) == sorted(LOOP)
    assert all(len(v) == 1001 for v in split.values()), {k: len(v) for k, v in split.items()}
    assert split == alone
    traffic = json.loads((tmp_path / "link.json").read_text())["traffic"][f"flexlink_{tag}_robot"]
    # at least one joint state per step out, one command per step back
    assert traffic["tx_packets"] > 1001
    assert traffic["rx_packets"] > 1001
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=True).stdout
    assert f"flexlink_{tag}_" not in listed
