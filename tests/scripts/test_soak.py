"""scripts/soak.py, its short version (the 10-minute soak has its own command)."""

from __future__ import annotations

import json

import pytest
from ros_harness import fresh_domain_id
from script_module import run_script

from flexlink_control.cli.soak import recording_failures

pytestmark = pytest.mark.realtime  # tier (tests/conftest.py): wall-clock behaviour


def test_short_soak_holds_memory_and_loses_no_message(tmp_path):
    """launch.py's default form, the host, in real time at 500 Hz and then in lockstep:
    memory bounded, and both bags hold every step's state and command from step 0."""
    out_file = tmp_path / "soak.json"
    out = run_script(
        "soak", "--minutes", "0.6", "--rate-hz", "500", "--lockstep-seconds", "3",
        "--json", str(out_file), timeout=400, domain_id=fresh_domain_id(),
    )  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    result = json.loads(out_file.read_text())
    assert result["failures"] == []
    realtime = result["realtime"]
    assert realtime["form"] == "host"
    assert {"host", "recorder"} <= set(realtime["memory"])
    assert all(m["growth_mb"] <= 20.0 for m in realtime["memory"].values())
    assert realtime["windows"] >= 20  # a per-second trend line from the simulator
    rec = realtime["recorded"]
    assert rec["steps"] == 18_000  # 36 s at 500 Hz
    assert rec["commands_recorded"] == rec["steps"] + 1
    assert rec["command_gaps"] == 0
    assert rec["first_state_s"] == rec["first_command_s"] == 0.0
    lockstep = result["lockstep"]
    assert lockstep["true_state"] == lockstep["estimates"] == lockstep["commands"] == 3001
    assert lockstep["gap_free"]


@pytest.mark.unit
@pytest.mark.parametrize(
    ("form", "rec", "found"),
    [
        ("host", {"commands_recorded": 11, "steps": 10, "command_gaps": 0}, []),
        ("host", {"commands_recorded": 10, "steps": 10, "command_gaps": 1}, ["10 commands in the bag"]),
        ("host", {"commands_recorded": 11, "steps": 10, "command_gaps": 2}, ["(2 gaps)"]),
        ("processes", {"commands_recorded": 9, "commands_said": 9}, []),
        ("processes", {"commands_recorded": 8, "commands_said": 9}, ["said it sent 9"]),
        ("processes", {"commands_recorded": 11, "commands_said": 9, "first_state_s": 0.5}, ["at 0.5 s"]),
        (
            "host",
            {"commands_recorded": 11, "steps": 10, "command_gaps": 0, "stamps_off_dt": 3},
            ["3 states stamped"],
        ),
        # a CI run's soak: the loop diverged, and the commands stopped with the estimates
        (
            "host",
            {
                "commands_recorded": 11839,
                "steps": 18000,
                "command_gaps": 0,
                "diverged_at_s": 24.222,
                "diverged": "modal coordinate 1e+03 beyond max_abs_coordinate 1000",
            },
            ["the integration diverged at t = 24.222 s: modal coordinate", "11839 commands in the bag"],
        ),
    ],
)
def test_what_the_recording_check_calls_lost(form, rec, found):
    rec = {"first_state_s": 0.0, "starts_late": False, "commands_said": 0, "steps": None, **rec}
    failures = recording_failures(rec, form)
    assert len(failures) == len(found)
    for failure, text in zip(failures, found, strict=True):
        assert text in failure
        assert failure.startswith("real time: ")
