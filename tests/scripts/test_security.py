"""The trust boundary: the pip Fast DDS has no security plugins (checked, so
the docs stay true), and the access-control policy the suite ships is its topologies."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from flexlink_control.suite import wiring
from flexlink_control.suite.experiment import load_experiment
from flexlink_control.suite.registry import CONTROLLERS

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ("-m", "flexlink_control.cli.launch")
VENV_LIB = Path(sys.prefix) / "lib"

#: the names the DDS Security plugins of Fast DDS register under (OMG DDS Security 1.1)
PLUGINS = (b"DDS:Auth:PKI-DH", b"DDS:Access:Permissions", b"DDS:Crypto:AES-GCM-GMAC")


def test_the_pip_fast_dds_has_no_security_plugins():
    """docs/security.md says the pip wheel cannot authenticate nodes or enforce the
    policy. If this fails, the wheel gained them: run the suite with a keystore, and
    update the docs and this test."""
    libraries = sorted(VENV_LIB.glob("libfastdds.so.*"))
    assert libraries, f"no libfastdds in {VENV_LIB}"
    data = max(libraries, key=lambda p: p.stat().st_size).read_bytes()
    assert b"eprosima" in data.lower() or b"fastdds" in data.lower()  # it is the library
    assert [p for p in PLUGINS if p in data] == []


def profiles(xml: str) -> dict[str, dict[str, set[str]]]:
    out: dict[str, dict[str, set[str]]] = {}
    for profile in ET.fromstring(xml).iter("profile"):
        rules: dict[str, set[str]] = {}
        for group in profile:
            (kind,) = group.attrib  # publish, subscribe, reply
            rules[kind] = {e.text or "" for e in group}
        out[profile.attrib["node"]] = rules
    return out


@pytest.mark.parametrize("experiment", ["deluca_energy.yaml", "deluca_sliding_mode_kf.yaml"])
def test_the_policy_is_the_suites_topology(tmp_path, experiment):
    path = tmp_path / "policy.xml"
    out = subprocess.run(
        [sys.executable, *LAUNCH, str(ROOT / "experiments" / experiment), "--print-policy", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    got = profiles(path.read_text())
    params = wiring.node_parameters(load_experiment(ROOT / "experiments" / experiment), False, None, "mcap")
    expected = wiring.topologies(params)
    operator = got.pop("operator")
    assert set(got) == set(expected)
    for node, io in expected.items():
        assert got[node]["publish"] == {*io.publishes, "/rosout", "/parameter_events"}, node
        assert got[node]["subscribe"] == {*io.subscriptions, "/parameter_events"}, node
        assert "~/set_parameters" in got[node]["reply"]
    # only the controllers may command the arm
    commanders = {
        n for n, rules in got.items() if {"joint_command", "effort_controller/commands"} & rules["publish"]
    }
    assert commanders == {c.node for c in CONTROLLERS.values() if c.node in params}
    assert "~/change_state" in got[next(iter(commanders))]["reply"]  # a lifecycle node
    # the operator alone sends references and calls the services every node answers
    assert operator["publish"] == {"joint_reference", "force_reference", "/rosout", "/parameter_events"}
    assert not {"joint_command", "effort_controller/commands"} & operator["publish"]
    served = {f"{node}/{s.removeprefix('~/')}" for node, rules in got.items() for s in rules["reply"]}
    assert operator["request"] == served
    assert "simulator/reset" in served
    assert {f"{c}/change_state" for c in commanders} <= served
