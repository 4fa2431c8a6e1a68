"""The suite's YAML files: numbers as the nodes read them, one line per error."""

from __future__ import annotations

import math
from collections.abc import Iterator
from functools import partial

import pytest
from rclpy.node import Node
from ros_harness import RosHarness

from flexlink_msgs_py.yaml_files import YamlFileError, parse_yaml, read_yaml


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    harness = RosHarness()
    yield harness
    harness.close()


#: plain values and their type in a ROS parameter file (rcl_yaml_param_parser, glibc)
NUMBERS = [
    ("2.0e0", 2.0),  # YAML 1.1 (PyYAML): a string
    ("1e5", 1e5),
    ("-3E-2", -0.03),
    (".5e1", 5.0),
    ("-.5", -0.5),  # YAML 1.1: a string
    ("1.", 1.0),
    ("1.0e+300", 1e300),
    ("1.5e308", 1.5e308),
    ("5", 5),
    ("+5", 5),
    ("-0", 0),
    ("017", 15),  # strtol base 0: octal
    ("08", 8.0),  # not octal, so strtod's
    ("0x1F", 31),
    ("0x1p3", 8.0),
    ("0X.8", 0.5),
    ("9223372036854775807", 2**63 - 1),
    ("9223372036854775808", 9.223372036854776e18),  # beyond int64: a double
    ("0.25", 0.25),
    ("0e-400", 0.0),
    ("2.2250738585072014e-308", 2.2250738585072014e-308),
    ("0x1p-1074", 5e-324),  # an exact subnormal: no range error
    ("inf", math.inf),
    ("-Infinity", -math.inf),
    (".inf", math.inf),
    ("-.INF", -math.inf),
    ("y", True),
    ("Off", False),
    ("TRUE", True),
    ("1_000", "1_000"),  # YAML 1.1: 1000
    ("1:20", "1:20"),  # YAML 1.1: 80 (sexagesimal)
    ("~", "~"),  # YAML: null
    ("1e400", "1e400"),  # strtod's range error: a string
    ("5e-324", "5e-324"),  # rounded into the subnormals: a range error
    ("1e", "1e"),
    ("e5", "e5"),
    ("v1e5", "v1e5"),
    ("0o17", "0o17"),
    ("0b101", "0b101"),
    ("tRue", "tRue"),
    ("'2.0'", "2.0"),  # quoted: a string
]


def _same(a, b):
    return type(a) is type(b) and (a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)))


@pytest.mark.parametrize(("text", "value"), NUMBERS, ids=[t for t, _ in NUMBERS])
def test_values_are_read_as_the_nodes_read_them(text, value):
    got = parse_yaml(f"x: {text}", "t.yaml")["x"]
    assert _same(got, value), got


def test_keys_stay_strings_and_tags_and_empty_values_are_kept():
    doc = parse_yaml("y: 1\nn: [no, !!str 5, !!float 2]\nempty:\n", "t.yaml")
    assert doc == {"y": 1, "n": [False, "5", 2.0], "empty": None}


@pytest.mark.parametrize("text", ["1e-99999999", "0x1p-99999999", "1e99999999", "0x1p99999999"])
def test_huge_exponents_are_read_at_once(text):
    assert parse_yaml(f"x: {text}", "t.yaml")["x"] == text  # strtod's range error


def test_a_bags_metadata_is_plain_yaml():
    assert parse_yaml("a: ~\nb: 1_000\nc: 1e5\n", "metadata.yaml", scalars="yaml") == {
        "a": None,
        "b": 1000,
        "c": 1e5,
    }
    assert parse_yaml("c: 1e5\nd: y\n", "exp", scalars="pyyaml") == {"c": "1e5", "d": "y"}


def test_a_node_reads_every_value_as_the_loader_does(ros, tmp_path):
    """The same file as a node's ``--params-file``: rclpy's value of each parameter is the
    loader's, type and all."""
    file = tmp_path / "numbers.yaml"
    lines = "".join(f"    p{i}: {text}\n" for i, (text, _) in enumerate(NUMBERS))
    file.write_text(f"/**:\n  ros__parameters:\n{lines}")
    node = ros.add(
        partial(Node, "numbers"),
        cli_args=["--ros-args", "--params-file", str(file)],
        automatically_declare_parameters_from_overrides=True,
    )
    loaded = read_yaml(file)["/**"]["ros__parameters"]
    for i, (text, value) in enumerate(NUMBERS):
        got = node.get_parameter(f"p{i}").value
        assert _same(got, loaded[f"p{i}"]), (text, got, loaded[f"p{i}"])
        assert _same(got, value), (text, got)


def test_a_yaml_error_is_one_line_with_the_line_and_the_column():
    with pytest.raises(YamlFileError) as info:
        parse_yaml("a: 1\nb: [unclosed\nc: 3\n", "exp.yaml")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("exp.yaml: line 3, column 2: not valid YAML: ")
    assert info.value.source == "exp.yaml"


@pytest.mark.parametrize(
    ("make", "detail"),
    [
        (lambda p: p.mkdir(), "is a directory, not a file"),
        (
            lambda p: p.write_bytes(b"experiment:\n  name: \xff\xfe\x00"),
            "not a text file (byte 20 is not UTF-8)",
        ),
        (lambda p: None, "no such file"),
    ],
    ids=["directory", "binary", "missing"],
)
def test_a_file_that_is_not_yaml_text_is_one_line(tmp_path, make, detail):
    path = tmp_path / "x.yaml"
    make(path)
    with pytest.raises(YamlFileError) as info:
        read_yaml(path)
    assert str(info.value) == f"{path}: {detail}"
