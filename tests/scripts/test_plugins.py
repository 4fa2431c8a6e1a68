"""Controller plugins: the built-in laws and the example package register
through the entry-point group; a plugin runs through launch.py; a broken plugin and bad
gains are refused before anything starts, naming the package and the reason."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from ros_harness import fresh_domain_id

from flexlink_control.laws import plugins
from flexlink_control.laws.energy import EnergyController
from flexlink_control.laws.plugins import ControllerPlugin, PluginError
from flexlink_msgs_py.bag.reader import read_run
from flexlink_msgs_py.parameters.table import NONNEGATIVE, POSITIVE, Param

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ("-m", "flexlink_control.cli.launch")
EXAMPLE = ROOT / "examples" / "flexlink_example_pd"


def launch(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, *LAUNCH, *args, "--domain-id", str(fresh_domain_id())],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
        env=env,
    )


def test_the_built_in_laws_and_the_example_are_registered_the_same_way():
    assert sorted(plugins.builtin()) == [
        "energy",
        "excitation",
        "force",
        "inverse_dynamics",
        "joint_pd",
        "lqr",
        "policy",
        "sliding_mode",
    ]
    assert {p.package for p in plugins.builtin().values()} == {"flexlink_control"}
    example = plugins.get("example_pd")
    assert example.package == "flexlink-example-pd"
    assert example.node == "example_pd_controller"
    assert example.inputs == frozenset({"joints"})
    assert plugins.broken() == {}


def test_the_example_plugin_is_about_thirty_lines():
    code = [
        line
        for line in (EXAMPLE / "flexlink_example_pd" / "__init__.py").read_text().splitlines()
        if line.strip() and not line.lstrip().startswith("#")
    ]
    assert len(code) <= 30, len(code)


def test_a_gains_dataclass_gives_the_parameters_with_their_descriptors_and_builds_the_gains():
    from flexlink_example_pd import PDGains

    example = plugins.get("example_pd")
    assert example.gains_type is PDGains
    kp, kd = example.parameters
    assert (kp.name, kp.kind, kp.units, kp.description) == (
        "kp",
        "float_list",
        "N m/rad",
        "K_p of the joint PD",
    )
    assert (kd.name, kd.units, kd.bound) == ("kd", "N m s/rad", POSITIVE)
    assert kp.dynamic
    assert kp.length == "n"
    assert kp.default_value({"n": 3}) == [1.0, 1.0, 1.0]
    gains = example.gains({"kp": [1.9, 0.3], "kd": [1.5, 0.08]})
    assert isinstance(gains, PDGains)
    np.testing.assert_array_equal(gains.kd, [1.5, 0.08])


@dataclass(frozen=True)
class _Checked:
    k: np.ndarray = plugins.gain((1.0, 2.0), "1/s", "a gain", NONNEGATIVE)
    limit: float = plugins.gain(3.0, "N m", "a scalar", per_joint=False)

    def __post_init__(self):
        if self.limit > 10.0:
            raise ValueError(f"limit {self.limit} > 10")


def test_a_gains_dataclass_may_refuse_values_and_scalars_are_floats():
    plugin = ControllerPlugin(
        name="checked", law=type("L", (), {"inputs": frozenset({"joints"})}), gains_type=_Checked
    )
    k, limit = plugin.parameters
    assert (k.bound, k.default_value({"n": 3})) == (NONNEGATIVE, [1.0, 2.0, 2.0])
    assert (limit.kind, limit.default, limit.length) == ("float", 3.0, None)
    assert plugin.gains({"k": [0.0, 1.0], "limit": 4}).limit == 4.0
    with pytest.raises(PluginError, match=r"controller 'checked' \(\): bad gains: limit 11.0 > 10"):
        plugin.gains({"k": [0.0, 1.0], "limit": 11.0})


@dataclass
class _Plain:
    k: float = 1.0


class _NoInputs:
    def __init__(self, gains: object):
        self.gains = gains


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"law": _NoInputs}, "must declare inputs"),
        ({"name": "my-pd"}, "is not an identifier"),
        ({"parameters": ("kp",)}, "must be flexlink_msgs_py.parameters.table.Param rows"),
        ({"make_gains": None}, r"make_gains must be callable \(or give gains_type\)"),
        ({"gains_type": int}, "gains_type must be a dataclass"),
        ({"gains_type": _Plain}, r"_Plain.k is not declared with flexlink_control.laws.plugins.gain\(\)"),
        (
            {"gains_type": _Checked, "parameters": (Param("k", "float", 1.0, "k"),)},
            "are fields of gains_type too",
        ),
        (
            {"strain_gauges": "gauges", "law": type("J", (), {"inputs": frozenset({"joints"})})},
            "strain input",
        ),
    ],
)
def test_a_malformed_plugin_is_refused_with_the_reason(change, message):
    base = {
        "name": "my_pd",
        "law": EnergyController,
        "parameters": (Param("kp", "float_list", (1.0,), "gain"),),
        "make_gains": lambda v: np.array(v["kp"]),
    }
    with pytest.raises(PluginError, match=message):
        ControllerPlugin(**{**base, **change})


def test_an_unknown_controller_lists_the_registered_ones():
    with pytest.raises(PluginError, match=r"unknown controller 'my_pd' \(registered: energy, example_pd"):
        plugins.get("my_pd")


@pytest.fixture
def broken_env(tmp_path) -> dict[str, str]:
    """A package whose entry point names a module that does not exist, on the path."""
    dist = tmp_path / "site" / "broken_plugin-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[flexlink.controllers]\nbroken_pd = no_such_module:PLUGIN\n")
    import os

    return {**os.environ, "PYTHONPATH": str(tmp_path / "site")}


def test_a_broken_plugin_is_refused_at_start_naming_its_package(broken_env):
    exp = ROOT / "experiments" / "deluca_inverse_dynamics.yaml"
    out = launch(str(exp), "--lockstep", "--controller", "broken_pd", env=broken_env)
    assert out.returncode == 2, out.stdout + out.stderr
    (line,) = out.stderr.strip().splitlines()
    assert "controller plugin 'broken_pd' of package broken-plugin" in line
    assert "ModuleNotFoundError: No module named 'no_such_module'" in line
    # the node that would host it says the same, in one line, exit 2
    node = subprocess.run(
        [
            sys.executable,
            "-m",
            "flexlink_control.node.controller_node",
            "--ros-args",
            "-p",
            "controller:=broken_pd",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        env=broken_env,
    )
    assert node.returncode == 2, node.stderr
    assert "package broken-plugin" in node.stderr.strip().splitlines()[-1]
    # and the other controllers still run
    ok = launch(str(exp), "--lockstep", "--form", "host", "--duration", "0.05", env=broken_env)
    assert ok.returncode == 0, ok.stderr


def test_bad_plugin_gains_are_refused_before_anything_starts(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        (EXAMPLE / "deluca_example_pd.yaml").read_text().replace("kp: [1.9, 0.3]", "kp: [-1.0, 0.3]")
    )
    for form in (["--form", "processes"], ["--form", "host"]):
        out = launch(str(bad), "--lockstep", *form)
        assert out.returncode == 2, out.stdout + out.stderr
        (line,) = out.stderr.strip().splitlines()
        assert line == "launch: example_pd_controller: parameter 'kp[0]' must be > 0, got -1.0"


@pytest.mark.parametrize("form", [["--form", "processes"], ["--form", "host"]], ids=["processes", "host"])
def test_the_example_plugin_drives_the_arm_in_lockstep_through_launch(tmp_path, form):
    bag = tmp_path / "bag"
    out = launch(
        str(EXAMPLE / "deluca_example_pd.yaml"), "--lockstep", "--duration", "2", "--bag", str(bag), *form
    )
    assert out.returncode == 0, out.stdout + out.stderr
    run = read_run(bag)
    assert run.command.shape == (2001, 2)  # every step answered once
    assert run.experiment["controller"]["name"] == "example_pd"
    # the law: τ = Kp (θd − θ) − Kd θ̇ on the measured joints, before saturation
    joints = run.true_state.position[:, :2]
    assert np.all(np.abs(joints[-1] - [0.2, 0.3]) < np.abs(joints[0] - [0.2, 0.3]))  # on its way
