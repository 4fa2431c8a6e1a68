"""The parameter table: one row states a parameter's type, default, bound and length, and
the same row judges every value given at start or on a set (no ROS needed)."""

from __future__ import annotations

import math

import pytest

from flexlink_msgs_py.errors import ConfigurationError
from flexlink_msgs_py.parameters.table import (
    NONNEGATIVE,
    POSITIVE,
    Bound,
    Param,
    ParameterError,
    ParamTable,
    PerJoint,
    markdown,
)

SIZES = {"n": 2, "modes": 4}


@pytest.mark.parametrize(
    ("bound", "inside", "outside", "text"),
    [
        (POSITIVE, [1e-300, 1.0, 1e300], [0.0, -1.0, math.inf, math.nan], "> 0"),
        (NONNEGATIVE, [0.0, 5.0], [-1e-12, math.nan], ">= 0"),
        (Bound(1.0, 20000.0), [1.0, 20000.0, 500.0], [0.999, 20000.5], "in [1, 20000]"),
        (Bound(0.0, 1.0, hi_open=True), [0.0, 0.5], [1.0], "in [0, 1)"),
        (Bound(), [-1e300, 0.0], [math.inf, -math.inf, math.nan], "finite"),
    ],
)
def test_a_bound_says_what_it_holds(bound, inside, outside, text):
    assert all(bound.contains(x) for x in inside)
    assert not any(bound.contains(x) for x in outside)
    assert bound.text == text


def test_only_closed_finite_bounds_become_ros_ranges():
    assert Bound(1.0, 2.0).closed_finite == (1.0, 2.0)
    assert POSITIVE.closed_finite is None
    assert Bound(0.0, 1.0, hi_open=True).closed_finite is None


def test_a_float_row_takes_integers_and_refuses_bools_strings_and_out_of_range():
    row = Param("rate_hz", "float", 1000.0, "rate", "Hz", Bound(1.0, 20000.0))
    assert row.validate(500, SIZES) == 500.0
    assert isinstance(row.validate(500, SIZES), float)
    for bad, why in ((True, "a number"), ("1000", "a number"), (0.5, r"in \[1, 20000\]"), (math.nan, "in")):
        with pytest.raises(ParameterError, match=f"'rate_hz' must be {why}"):
            row.validate(bad, SIZES)


def test_an_int_row_refuses_floats():
    row = Param("substeps", "int", 1, "RK4 steps", bound=Bound(1, 1000))
    assert row.validate(7, SIZES) == 7
    with pytest.raises(ParameterError, match="'substeps' must be an integer"):
        row.validate(7.0, SIZES)


def test_a_list_row_checks_its_length_and_names_the_bad_entry():
    row = Param("max_effort", "float_list", PerJoint((100.0,)), "limit", "N m", POSITIVE, length="n")
    assert row.validate([1, 2.5], SIZES) == [1.0, 2.5]
    with pytest.raises(ParameterError, match="'max_effort' must have 2 entries, got 3"):
        row.validate([1.0, 2.0, 3.0], SIZES)
    with pytest.raises(ParameterError, match=r"'max_effort\[1\]' must be > 0, got -1"):
        row.validate([1.0, -1], SIZES)
    with pytest.raises(ParameterError, match="must be a list"):
        row.validate("1, 2", SIZES)


def test_a_length_can_follow_an_earlier_list_and_an_index_the_arm():
    table = ParamTable(
        "sim",
        (
            Param("gauge_links", "int_list", lambda s: list(range(s["n"])), "links", index_of="n"),
            Param(
                "gauge_positions",
                "float_list",
                lambda s: [0.0] * s["n"],
                "x",
                "m",
                NONNEGATIVE,
                length="gauge_links",
            ),
        ),
    )
    assert table.validate({"gauge_links": [1, 1, 0], "gauge_positions": [0.1, 0.2, 0.0]}, SIZES)[
        "gauge_links"
    ] == [1, 1, 0]
    with pytest.raises(ParameterError, match="'gauge_positions' must have 3 entries"):
        table.validate({"gauge_links": [1, 1, 0]}, SIZES)
    with pytest.raises(ParameterError, match=r"'gauge_links\[0\]' must be in \[0, 1\], got 2"):
        table.validate({"gauge_links": [2], "gauge_positions": [0.0]}, SIZES)


def test_choices_and_bools():
    mode = Param("mode", "str", "realtime", "timing", choices=("realtime", "lockstep"))
    flag = Param("contact_enabled", "bool", False, "surface")
    assert mode.validate("lockstep", SIZES) == "lockstep"
    with pytest.raises(ParameterError, match="one of realtime, lockstep, got 'fast'"):
        mode.validate("fast", SIZES)
    with pytest.raises(ParameterError, match="true or false"):
        flag.validate(1, SIZES)


def test_defaults_follow_the_arm():
    per_joint = Param("kp", "float_list", PerJoint((10.5, 15.5), 10.0), "K_p", length="n")
    assert per_joint.default_value({"n": 1}) == [10.5]
    assert per_joint.default_value({"n": 4}) == [10.5, 15.5, 10.0, 10.0]
    assert Param("p", "float_list", (0.6, 0.0), "point", length=2).default_value(SIZES) == [0.6, 0.0]


def test_a_table_refuses_unknown_names_and_an_update_is_all_or_nothing():
    table = ParamTable(
        "ctrl",
        (
            Param("setpoint", "float_list", PerJoint((0.0,)), "θ_d", "rad", length="n", dynamic=True),
            Param(
                "max_effort",
                "float_list",
                PerJoint((100.0,)),
                "limit",
                "N m",
                POSITIVE,
                length="n",
                dynamic=True,
            ),
        ),
    )
    values = table.validate({}, SIZES)
    assert values == {"setpoint": [0.0, 0.0], "max_effort": [100.0, 100.0]}
    with pytest.raises(ParameterError, match="unknown parameter 'kp'"):
        table.validate({"kp": [1.0, 1.0]}, SIZES)
    with pytest.raises(ParameterError):
        table.validate_update({"setpoint": [1.0, 1.0], "max_effort": [0.0, 1.0]}, values, SIZES)
    assert values == {"setpoint": [0.0, 0.0], "max_effort": [100.0, 100.0]}
    assert table.validate_update({"setpoint": [1, 2]}, values, SIZES) == {"setpoint": [1.0, 2.0]}
    assert table.dynamic == {"setpoint", "max_effort"}


def test_a_parameter_error_is_a_configuration_error():
    assert issubclass(ParameterError, ConfigurationError)


def test_the_markdown_table_has_one_row_per_parameter_with_its_constraint():
    table = ParamTable(
        "estimator",
        (
            Param("r_position", "float", 1e-3, "joint angle noise std", "rad", POSITIVE),
            Param("measurements", "str", "joints", "what it measures", choices=("joints", "joints+strain")),
        ),
    )
    text = markdown([table])
    assert "## `estimator`" in text
    assert "| `r_position` | float | `0.001` | rad | > 0 |  | joint angle noise std |" in text
    assert "one of joints \\| joints+strain" in text
