"""flexlink_control.studies.montecarlo and scripts/montecarlo.py: the nominal arm is the single-arm
closed loop, the study is reproducible, and bad experiments or options are refused with one
line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from script_module import run_script

from flexlink_control.laws.energy import EnergyController, EnergyGains
from flexlink_control.laws.sliding_mode import SlidingModeGains, sliding_mode_torque
from flexlink_control.studies import montecarlo as mc
from flexlink_sim.model.dynamics import dynamics
from flexlink_sim.model.integrators import rk4_step

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"


def single_arm_loop(s, steps):
    """The lockstep loop for arm 0 alone, with the single-arm core (no population)."""
    exp, model = s.experiment, s.model
    n, N = model.n_links, model.n_coordinates
    c = exp.controller
    theta_d = np.array(exp.setpoint)
    C = model.kinematics.strain_matrix()
    if c["name"] == "energy":
        law = EnergyController(EnergyGains(np.array(c["kp"]), np.array(c["kd"]), np.array(c["ki"])))
    x = s.x0.copy()
    states = [x]
    for k in range(steps):
        t = k * s.dt
        q, qd = x[:N], x[N:]
        if c["name"] == "energy":
            tau = law.torque(t, q[:n], qd[:n], C @ q, theta_d)
        else:
            gains = SlidingModeGains(
                np.array(c["lam"]), np.array(c["eta"]), np.array(c["delta_f"]), c["boundary"], c["phi"]
            )
            tau = sliding_mode_torque(model, q, qd, theta_d, np.zeros(n), np.zeros(n), gains).tau
        tau = np.clip(tau, -s.max_effort, s.max_effort)

        def f(t, x, tau=tau):
            d = s.amplitude * np.cos(s.frequency * t + s.phase)
            return dynamics(t, x, tau + d, model)

        x = rk4_step(f, t, x, s.dt)
        states.append(x)
    return np.array(states)


@pytest.mark.parametrize("name", ["deluca_energy_disturbed", "deluca_sliding_mode"])
def test_the_nominal_arm_is_the_single_arm_closed_loop(name):
    s = mc.setup(EXPERIMENTS / f"{name}.yaml")
    p = mc.sample(s, 6, 0.2, seed=3)
    run = mc.simulate(s, p, duration=0.3, record_every=1)
    expected = single_arm_loop(s, 300)
    np.testing.assert_allclose(run["q"][:, :, 0], expected[:, : s.model.n_coordinates], rtol=1e-9, atol=1e-12)
    # the other arms differ: they are sampled
    assert np.abs(run["q"][-1, :, 1:] - run["q"][-1, :, :1]).max() > 1e-6


def test_samples_stay_within_the_spread_and_arm_0_is_nominal():
    s = mc.setup(EXPERIMENTS / "deluca_energy_disturbed.yaml")
    p = mc.sample(s, 400, 0.1, seed=5)
    for scale in (p.stiffness_scale, p.damping_scale):
        assert np.all(scale[:, 0] == 1.0)
        assert np.all((scale >= 0.9) & (scale <= 1.1))
        assert scale.std() > 0.04  # uniform on ±10 %: std 0.058
    assert p.payload_mass[0] == s.model.params.payload_mass
    np.testing.assert_array_equal(p.disturbance.amplitude[:, 0], s.amplitude)


def test_the_study_writes_its_files_and_is_the_same_serially_and_on_two_workers(tmp_path):
    """Reproducible, and independent of where it ran: blocks of 5 arms (5, 5, 2) serially
    and as jobs on a LocalCluster of two workers give every arm's figures to the bit."""
    args = ["--arms", "12", "--duration", "0.6", "--seed", "7", "--chunk", "5"]
    for out, backend in (("a", ["--serial"]), ("b", ["--workers", "2"])):
        result = run_script("montecarlo", *args, *backend, "--out", str(tmp_path / out), timeout=300)
        assert result.returncode == 0, result.stdout + result.stderr
        assert "montecarlo: 3/3 done, 0 running, 0 failed" in result.stdout
    a = json.loads((tmp_path / "a" / "montecarlo.json").read_text())
    b = json.loads((tmp_path / "b" / "montecarlo.json").read_text())
    assert a["ran"] == "serially in this process"
    assert b["ran"] == "on a LocalCluster of 2 worker processes"
    assert a["summary"] == b["summary"]
    assert a["arms_detail"] == b["arms_detail"]
    assert a["arms"] == 12
    assert a["diverged"] == 0
    peak = a["summary"]["peak_torque_Nm"]["per_joint_or_link"]
    assert len(peak) == 2
    assert all(row["arms"] == 12 for row in peak)
    assert (tmp_path / "a" / "histograms.png").stat().st_size > 10_000
    assert "| final_error_rad | 1 |" in (tmp_path / "a" / "montecarlo.md").read_text()


def test_a_diverging_arm_is_stopped_and_counted(tmp_path):
    """The book's energy law diverges (its M is not positive definite): every arm is
    stopped at the simulator's bounds, none crashes the run."""
    out = run_script(
        "montecarlo",
        str(EXPERIMENTS / "seed_5_2_5_2_energy.yaml"),
        "--arms", "4", "--duration", "5", "--out", str(tmp_path), "--serial",
    )  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    result = json.loads((tmp_path / "montecarlo.json").read_text())
    assert result["diverged"] == 4
    assert all(t is not None and 0.0 < t < 5.0 for t in result["arms_detail"]["diverged_at_s"])
    assert result["summary"]["final_error_rad"]["per_joint_or_link"][0]["arms"] == 0


@pytest.mark.parametrize(
    ("experiment", "options", "message"),
    [
        ("seed_5_2_5_1_inverse_dynamics.yaml", [], "'inverse_dynamics' is not batched"),
        ("deluca_sliding_mode_kf.yaml", [], "Kalman filter is not batched"),
        ("deluca_force.yaml", [], "'force' is not batched"),
        ("deluca_energy.yaml", ["--arms", "0"], "--arms must be >= 1"),
        ("deluca_energy.yaml", ["--spread", "1.0"], "--spread must be in [0, 1)"),
        ("deluca_energy.yaml", ["--duration", "-1"], "--duration must be > 0"),
        ("no_such_file.yaml", [], "no such file"),
    ],
)
def test_what_the_batched_core_cannot_run_is_refused(tmp_path, experiment, options, message):
    out = run_script("montecarlo", str(EXPERIMENTS / experiment), *options, "--out", str(tmp_path))
    assert out.returncode == 2, out.stdout + out.stderr
    assert message in out.stderr
    assert "Traceback" not in out.stderr
    assert not (tmp_path / "montecarlo.json").exists()


def test_an_unmodelled_simulator_key_is_named(tmp_path):
    bad = tmp_path / "noisy.yaml"
    text = (EXPERIMENTS / "deluca_energy_disturbed.yaml").read_text()
    bad.write_text(text.replace("  simulator:\n", "  simulator:\n    noise_position: [0.001, 0.001]\n"))
    out = run_script("montecarlo", str(bad), "--out", str(tmp_path / "out"))
    assert out.returncode == 2
    assert "experiment.simulator.noise_position: not modelled by the batched core" in out.stderr


def test_a_contact_surface_is_refused(tmp_path):
    bad = tmp_path / "wall.yaml"
    text = (EXPERIMENTS / "deluca_energy_disturbed.yaml").read_text()
    bad.write_text(text.replace("  simulator:\n", "  contact:\n    point: [0.9, 0.0]\n  simulator:\n"))
    out = run_script("montecarlo", str(bad), "--out", str(tmp_path / "out"))
    assert out.returncode == 2
    assert "experiment.contact: the contact model is not batched" in out.stderr


def test_blocks_of_arms_give_the_whole_batchs_figures_to_the_bit():
    """The jobs of a study are blocks of arms: stepped apart, they give what one batch of
    every arm gives (each arm's arithmetic does not depend on the others)."""
    path = EXPERIMENTS / "deluca_energy_disturbed.yaml"
    s = mc.setup(path)
    p = mc.sample(s, 11, 0.2, seed=3)
    whole_run = mc.simulate(s, p, 0.3, 10)
    whole = mc.arm_metrics(s, whole_run)
    blocks = mc.split(p, 4)
    assert [a for a, _ in blocks] == [0, 4, 8]
    joined = mc.join([mc.run_arms(path, part, 0.3, 10) for _, part in blocks])
    assert set(joined["values"]) == set(whole)
    for key, value in whole.items():
        np.testing.assert_array_equal(joined["values"][key], value, err_msg=key)
    np.testing.assert_array_equal(joined["diverged_at"], whole_run["diverged_at"])
    assert joined["arm_steps"] == int(whole_run["arm_steps"])
