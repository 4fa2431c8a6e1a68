"""scripts/bench.py --smoke (what CI runs): every case runs and lands in the JSON."""

from __future__ import annotations

import json

import pytest
from ros_harness import fresh_domain_id
from script_module import run_script

pytestmark = pytest.mark.realtime  # tier (tests/conftest.py): wall-clock behaviour


def test_bench_smoke_runs_every_case_and_writes_json(tmp_path):
    out_file = tmp_path / "results.json"
    out = run_script("bench", "--smoke", "--json", str(out_file), domain_id=fresh_domain_id())
    assert out.returncode == 0, out.stdout + out.stderr
    results = json.loads(out_file.read_text())
    assert results["smoke"] is True
    assert results["machine"]["cpus"] >= 1
    assert results["machine"]["versions"]["ros-rclpy"]
    for preset in ("book", "deluca"):
        for case in (
            "rk4_step",
            "rk4_step_numpy",
            "filter_step",
            "filter_step_numpy",
            *(f"control_step/{c}" for c in ("inverse_dynamics", "sliding_mode", "energy", "force")),
        ):
            r = results["core"][f"{case}/{preset}"]
            assert 0 < r["p50_us"] <= r["p90_us"] <= r["p99_us"], case
    for form in ("host", "host+recorder", "processes"):
        r = results["lockstep"][form]
        assert r["simulated_s"] == 1.0
        assert r["overall_speed"] > 0
    assert "rk4_step/deluca" in out.stdout
    for key, r in results["realtime"].items():
        if "/" not in key:
            continue  # the experiment's name, or why SCHED_FIFO was skipped
        assert r["simulated_s"] == 1.0
        assert r["steps"] >= 0.9 * r["rate_hz"], key  # the simulator kept to the wall clock
        assert 0.0 <= r["late_percent"] <= 100.0
        assert r["cpu_percent"], key  # sampled from /proc
        assert 0.0 <= r["bare"]["late_percent"] <= 100.0, key  # the transport's floor beside it
    assert results["startup"]["simulator"]["warm_s"] > 0
    assert results["startup"]["simulator"]["cold_s"] > 0
    # smoke: every form once, at its first rate (the full bench adds 1 kHz and 2 kHz)
    assert {"processes/500Hz", "host+recorder/1000Hz", "host+recorder,no_fifo/1000Hz"} <= set(
        results["realtime"]
    )
    for key in ("host+recorder/1000Hz", "host+recorder,no_fifo/1000Hz"):  # the host's own figures beside
        host = results["realtime"][key]["host"]
        assert host["ticks"] > 0, key
        assert 0 <= host["overrun_percent"] <= 100, key
        assert host["work_p50_us"] <= host["work_p99_us"] <= host["work_p999_us"], key
    assert results["lockstep"]["host"]["host"]["ticks"] > 0
    for preset in ("book", "deluca"):
        for size in (1, 100):
            assert results["batched"][f"{preset}/{size}"]["arm_steps_per_s"] > 0
    for name in ("single", "vector/1", "vector/64"):  # the Gymnasium environments
        assert results["envs"][name]["env_steps_per_s"] > 0, name
