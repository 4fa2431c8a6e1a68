"""The plugin API (pure): gains declared with gain() become parameter rows of every kind the
built-in laws need, and a plugin's setters and references are checked against its law."""

from dataclasses import dataclass

import numpy as np
import pytest

from flexlink_control.laws import plugins
from flexlink_control.laws.plugins import ControllerPlugin, PluginError, gain, parameters_of
from flexlink_control.laws.protocol import ControlOutput
from flexlink_msgs_py.parameters.table import NONNEGATIVE, Bound, PerJoint


@dataclass(frozen=True)
class Gains:
    kp: np.ndarray = gain(PerJoint((10.5, 15.5), 10.0), "1/s^2", "proportional")
    kd: np.ndarray = gain(0.5, "1/s", "derivative", NONNEGATIVE)
    iterations: int = gain(1, "", "iterations", Bound(1, 10), per_joint=False, field_default=1)
    shape: str = gain("sat", "", "switch", per_joint=False, choices=("sign", "sat"), field_default="sign")
    width: float = gain(0.05, "rad/s", "width", per_joint=False, field_default=0.05)


class Law:
    inputs = frozenset({"joints"})

    def __init__(self, gains: Gains):
        self.gains, self.level = gains, 0.0

    def reset(self) -> None:
        """Stateless."""

    def compute(self, sample, reference) -> ControlOutput:
        return ControlOutput(np.zeros(2))

    def set_level(self, value: float) -> None:
        self.level = value


def test_every_kind_of_gain_is_a_parameter_row():
    rows = {p.name: p for p in parameters_of(Gains)}
    assert rows["kp"].kind == "float_list"
    assert rows["kp"].default == PerJoint((10.5, 15.5), 10.0)
    assert rows["kp"].length == "n"
    assert rows["kp"].dynamic
    assert rows["kd"].default == PerJoint((0.5,))
    assert rows["kd"].bound == NONNEGATIVE
    assert (rows["iterations"].kind, rows["iterations"].default, rows["iterations"].bound) == (
        "int",
        1,
        Bound(1, 10),
    )
    assert (rows["shape"].kind, rows["shape"].default, rows["shape"].choices) == (
        "str",
        "sat",
        ("sign", "sat"),
    )
    assert (rows["width"].kind, rows["width"].default, rows["width"].units) == ("float", 0.05, "rad/s")
    assert all(r.dynamic for r in rows.values())


def test_the_field_default_is_the_gains_own_and_the_values_build_the_gains():
    g = Gains(np.ones(2), np.zeros(2))
    assert (g.iterations, g.shape, g.width) == (1, "sign", 0.05)  # in code: the field's default
    plugin = ControllerPlugin(name="unit_law", law=Law, gains_type=Gains)
    values = {"kp": [1.0, 2.0], "kd": [0.0, 0.1], "iterations": 3, "shape": "sat", "width": 0.1}
    built = plugin.gains(values)
    assert isinstance(built.kp, np.ndarray)
    assert built.kp.tolist() == [1.0, 2.0]
    assert (built.iterations, built.shape, built.width) == (3, "sat", 0.1)
    assert type(built.iterations) is int
    assert plugin.gain_names == frozenset(values)


def test_a_str_gain_needs_choices_holding_its_default():
    with pytest.raises(PluginError, match="choices"):
        gain("sat", "", "switch", per_joint=False)


def test_setters_and_references_name_methods_of_the_law_and_dynamic_rows():
    from flexlink_msgs_py.parameters.table import Param

    level = Param("level", "float", 0.0, "a level", dynamic=True)
    plugin = ControllerPlugin(
        name="unit_law",
        law=Law,
        gains_type=Gains,
        parameters=(level,),
        setters={"level": "set_level"},
        references={"force_reference": "set_level"},
    )
    assert plugin.subscribes == ("force_reference",)
    assert "level" not in plugin.gain_names  # a setter acts on the law, not on its gains
    with pytest.raises(PluginError, match="no method 'set_force'"):
        ControllerPlugin(
            name="unit_law", law=Law, gains_type=Gains, parameters=(level,), setters={"level": "set_force"}
        )
    with pytest.raises(PluginError, match="not dynamic rows"):
        ControllerPlugin(name="unit_law", law=Law, gains_type=Gains, setters={"nothing": "set_level"})


@pytest.mark.parametrize("name", ["inverse_dynamics", "energy", "sliding_mode", "force"])
def test_the_built_in_laws_are_plugins_with_their_gains_declared_beside_the_law(name):
    plugin = plugins.get(name)
    assert plugin.gains_type is not None
    assert plugin.gains_type.__module__ == plugin.law.__module__ == f"flexlink_control.laws.{name}"
    assert plugin.module == "flexlink_control.node.controller_node"
    assert plugin.cls == "PluginControllerNode"
