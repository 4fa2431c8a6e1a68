"""The suite's YAML files: numbers as the nodes read them, one line per error."""

from __future__ import annotations

import pytest

from flexlink_msgs_py.yaml_files import YamlFileError, parse_yaml, read_yaml


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("2.0e0", 2.0),  # YAML 1.1 (PyYAML): a string; yaml-cpp (a ROS parameter file): 2.0
        ("1e5", 1e5),
        ("-3E-2", -0.03),
        (".5e1", 5.0),
        ("1.0e+300", 1e300),
        ("5", 5),
        ("0.25", 0.25),
        ("1e", "1e"),
        ("e5", "e5"),
        ("v1e5", "v1e5"),
    ],
)
def test_numbers_are_read_as_the_nodes_read_them(text, value):
    got = parse_yaml(f"x: {text}", "t.yaml")["x"]
    assert got == value
    assert type(got) is type(value)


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
