"""Preset loading and validation: every error names the key at fault."""

import textwrap

import numpy as np
import pytest

from flexlink_sim.model.params import (
    DEFAULT_ACTUATOR_LIMIT,
    PRESETS,
    PresetError,
    effort_beyond_limit,
    load_preset,
    preset_path,
)

DELUCA = """
/**:
  ros__parameters:
    robot:
      model: assumed_modes
      mode_shapes: clamped_mass
      link_length: [0.5, 0.5]
      link_density: [0.2, 0.2]
      link_flexural_rigidity: [1.0, 1.0]
      modes_per_link: [2, 2]
      hub_inertia: [0.1, 0.1]
      hub_mass: [0.0, 1.0]
      payload_mass: 0.1
      payload_inertia: 0.0005
"""


def write(tmp_path, text, name="robot.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.mark.parametrize("name", PRESETS)
def test_shipped_presets_load(name):
    params = load_preset(name)
    assert params.name == name
    assert preset_path(name).is_file()


def test_presets_match_design():
    book = load_preset("book")
    assert book.model == "constant_inertia"
    assert [link.length for link in book.links] == [0.45, 0.45]
    assert book.constant is not None
    M = book.constant.inertia
    np.testing.assert_array_equal(M[:2, :2], [[1, 2], [2, 1]])
    np.testing.assert_array_equal(M[:2, 2:], [[1, 1, 0.2, 0.3], [0.5, 0.1, 2, 0.7]])
    np.testing.assert_array_equal(M[2:, :2], M[:2, 2:].T)
    np.testing.assert_array_equal(M[2:, 2:], np.eye(4))
    np.testing.assert_array_equal(np.diag(book.constant.damping), [0.04, 0.08, 0.03, 0.06])
    np.testing.assert_array_equal(np.diag(book.constant.stiffness), [0.02, 0.04, 0.03, 0.06])

    deluca = load_preset("deluca")
    assert [(lk.length, lk.density, lk.flexural_rigidity) for lk in deluca.links] == [(0.5, 0.2, 1.0)] * 2
    assert deluca.hub_inertia == (0.1, 0.1)
    assert deluca.hub_mass[1] == 1.0
    assert (deluca.payload_mass, deluca.payload_inertia, deluca.gravity) == (0.1, 0.0005, 0.0)
    assert deluca.mode_shapes == "clamped_mass"

    single = load_preset("single")
    assert single.n_links == 1
    link = single.links[0]
    assert (link.length, link.density, link.flexural_rigidity) == (0.419, 0.155, 0.186)
    assert single.hub_inertia == (0.00208,)
    assert single.payload_mass == 0.0


def test_dotted_keys_are_accepted(tmp_path):
    text = DELUCA.replace("    robot:\n", "").replace("      ", "    robot.")
    params = load_preset(write(tmp_path, text))
    assert params.links[1].length == 0.5
    assert params.name == "robot"  # from the file name when not given


def test_unknown_preset_name_lists_the_shipped_ones():
    with pytest.raises(PresetError, match="book, deluca, single"):
        load_preset("no_such_preset")


@pytest.mark.parametrize(
    ("edit", "key", "message"),
    [
        (("link_length: [0.5, 0.5]", "link_length: [0.5, -0.5]"), "robot.link_length[1]", ">= 0.001"),
        (("link_density: [0.2, 0.2]", "link_density: [0.2]"), "robot.link_density", "2 entries"),
        (
            ("link_flexural_rigidity: [1.0, 1.0]", "link_flexural_rigidity: [1.0, .nan]"),
            "robot.link_flexural_rigidity[1]",
            "finite",
        ),
        (("modes_per_link: [2, 2]", "modes_per_link: [2, 0]"), "robot.modes_per_link[1]", "integer >= 1"),
        (("modes_per_link: [2, 2]", "modes_per_link: [2, 1.5]"), "robot.modes_per_link[1]", "integer"),
        (("hub_mass: [0.0, 1.0]", "hub_mass: [0.0, -1.0]"), "robot.hub_mass[1]", ">= 0"),
        (("payload_mass: 0.1", "payload_mass: heavy"), "robot.payload_mass", "number"),
        (("payload_mass: 0.1", "payload_mas: 0.1"), "robot.payload_mas", "unknown key"),
        (("model: assumed_modes", "model: rigid"), "robot.model", "one of"),
        (("      link_density: [0.2, 0.2]\n", ""), "robot.link_density", "missing"),
        (("payload_inertia: 0.0005", "payload_inertia: .inf"), "robot.payload_inertia", "finite"),
        (("hub_inertia: [0.1, 0.1]", "hub_inertia: 0.1"), "robot.hub_inertia", "list"),
        (
            ("payload_mass: 0.1", "payload_mass: 0.1\n      actuator_limit: [5.0, 0.0]"),
            "robot.actuator_limit[1]",
            "> 0",
        ),
        (
            ("payload_mass: 0.1", "payload_mass: 0.1\n      actuator_limit: [5.0]"),
            "robot.actuator_limit",
            "2 entries",
        ),
        (
            ("payload_mass: 0.1", "payload_mass: 0.1\n      actuator_limit: [5.0, 1.0e+300]"),
            "robot.actuator_limit[1]",
            "<= 10000",
        ),
    ],
)
def test_invalid_values_name_the_key(tmp_path, edit, key, message):
    old, new = edit
    assert old in DELUCA
    path = write(tmp_path, DELUCA.replace(old, new))
    with pytest.raises(PresetError, match=message) as info:
        load_preset(path)
    assert info.value.key == key
    assert key in str(info.value)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a: [unclosed", "not valid YAML"),
        ("- just a list", "mapping"),
        ("/**:\n  other: 1\n", "ros__parameters"),
        ("/**:\n  ros__parameters:\n    simulator_rate: 5\n", "no 'robot' parameters"),
    ],
)
def test_malformed_files_are_rejected(tmp_path, text, message):
    with pytest.raises(PresetError, match=message):
        load_preset(write(tmp_path, text))


def test_missing_file_is_a_preset_error(tmp_path):
    with pytest.raises(PresetError, match="no such preset or file"):
        load_preset(tmp_path / "absent.yaml")


def test_constant_inertia_requires_symmetric_matrix(tmp_path):
    text = (
        preset_path("book")
        .read_text()
        .replace("0.2, 2.0, 0.0, 0.0, 1.0, 0.0", "0.2, 2.5, 0.0, 0.0, 1.0, 0.0")
    )
    with pytest.raises(PresetError, match="symmetric") as info:
        load_preset(write(tmp_path, text))
    assert info.value.key == "robot.inertia_matrix"


def test_constant_inertia_matrix_must_have_n_squared_entries(tmp_path):
    text = (
        preset_path("book").read_text().replace("0.3, 0.7, 0.0, 0.0, 0.0, 1.0]", "0.3, 0.7, 0.0, 0.0, 0.0]")
    )
    with pytest.raises(PresetError, match="36 entries"):
        load_preset(write(tmp_path, text))


def test_the_actuator_limit_tops_max_effort_per_joint(tmp_path):
    """``actuator_limit`` (per joint, N m) is read from the robot file, defaults to
    DEFAULT_ACTUATOR_LIMIT for each joint (the shipped presets state none), and a
    max_effort above it is named joint by joint."""
    assert all(
        load_preset(p).actuator_limit == (DEFAULT_ACTUATOR_LIMIT,) * load_preset(p).n_links for p in PRESETS
    )
    arm = load_preset(
        write(
            tmp_path,
            DELUCA.replace("payload_mass: 0.1", "payload_mass: 0.1\n      actuator_limit: [2.0, 1.5]"),
        )
    )
    assert arm.actuator_limit == (2.0, 1.5)
    assert effort_beyond_limit([2.0, 1.5], arm) is None
    assert effort_beyond_limit([1e308, 1.0], arm) == (
        "max_effort may not exceed the robot's actuator_limit (joint 1: 1e+308 > 2 N m)"
    )


def test_numbers_are_parsed_as_the_nodes_parse_them(tmp_path):
    """``2.0e0`` in a robot file: the node (yaml-cpp) took it, the loader said "must be a
    number"; now both read 2.0."""
    arm = load_preset(
        write(
            tmp_path,
            DELUCA.replace("link_flexural_rigidity: [1.0, 1.0]", "link_flexural_rigidity: [1.0e0, 2.0e0]"),
        )
    )
    assert [link.flexural_rigidity for link in arm.links] == [1.0, 2.0]


@pytest.mark.parametrize(
    ("edit", "key", "message"),
    [
        (("link_length: [0.5, 0.5]", "link_length: [1.0e-300, 0.5]"), "robot.link_length[0]", ">= 0.001"),
        (("link_length: [0.5, 0.5]", "link_length: [1.0e+200, 0.5]"), "robot.link_length[0]", "<= 100"),
        (("modes_per_link: [2, 2]", "modes_per_link: [200, 2]"), "robot.modes_per_link[0]", "<= 10"),
        (
            ("link_flexural_rigidity: [1.0, 1.0]", "link_flexural_rigidity: [1.0e+300, 1.0]"),
            "robot.link_flexural_rigidity[0]",
            r"<= 1e\+09",
        ),
        (("link_density: [0.2, 0.2]", "link_density: [1.0e+308, 0.2]"), "robot.link_density[0]", "<= 100000"),
        (("payload_mass: 0.1", "payload_mass: 1.0e+9"), "robot.payload_mass", "<= 10000"),
    ],
    ids=["tiny-link", "huge-link", "200-modes", "huge-EI", "huge-density", "huge-payload"],
)
def test_a_robot_beyond_the_physical_bounds_is_one_line_naming_the_key(tmp_path, edit, key, message):
    """Before: ZeroDivisionError, OverflowError, "Unable to allocate 92.1 GiB", or a run at
    modes of 1e150 Hz that ended in "integration stopped" with exit 0."""
    old, new = edit
    assert old in DELUCA
    with pytest.raises(PresetError, match=message) as info:
        load_preset(write(tmp_path, DELUCA.replace(old, new)))
    assert info.value.key == key


def test_every_bound_is_in_the_robot_key_reference():
    from flexlink_sim.model.params import PHYSICAL_BOUNDS, robot_keys

    keys = robot_keys()
    for key, (lo, hi) in PHYSICAL_BOUNDS.items():
        assert keys[key].endswith(f", in [{lo:g}, {hi:g}]"), key
    assert keys["modes_per_link"] == "per link, integer in [1, 10]"
