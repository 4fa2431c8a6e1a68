"""scripts/soak.py, its short version (the 10-minute soak has its own command)."""

from __future__ import annotations

import json

import pytest
from ros_harness import fresh_domain_id
from script_module import run_script

pytestmark = pytest.mark.realtime  # tier (tests/conftest.py): wall-clock behaviour


def test_short_soak_holds_memory_and_loses_no_lockstep_message(tmp_path):
    out_file = tmp_path / "soak.json"
    out = run_script(
        "soak", "--minutes", "0.6", "--lockstep-seconds", "3", "--json", str(out_file),
        timeout=400, domain_id=fresh_domain_id(),
    )  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    result = json.loads(out_file.read_text())
    assert result["failures"] == []
    memory = result["realtime"]["memory"]
    assert {"simulator", "estimator", "sliding_mode_controller"} <= set(memory)
    assert all(m["growth_mb"] <= 20.0 for m in memory.values())
    assert result["realtime"]["windows"] >= 20  # a per-second trend line from the simulator
    lockstep = result["lockstep"]
    assert lockstep["true_state"] == lockstep["estimates"] == lockstep["commands"] == 3001
    assert lockstep["gap_free"]
