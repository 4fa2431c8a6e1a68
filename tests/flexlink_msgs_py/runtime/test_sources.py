"""The rule that pins a node's inputs to their sources (pure: no ROS)."""

from __future__ import annotations

import pytest

from flexlink_msgs_py.parameters.table import ParameterError
from flexlink_msgs_py.runtime.sources import SourcePin, Verdict, describe_unnamed, parse_sources, sources_text

SIM, OTHER, INTRUDER = b"\x01" * 16, b"\x02" * 16, b"\x03" * 16


def listed(*gids: bytes):
    return lambda: set(gids)


def test_the_first_publisher_of_a_source_is_pinned_and_then_taken_at_once():
    pin = SourcePin("joint_states", ["/simulator"])
    assert pin.judge(SIM, "/simulator", listed(SIM)) is Verdict.PINNED
    assert pin.accepts(SIM)
    assert pin.judge(SIM, "/simulator", listed()) is Verdict.ACCEPT  # the graph is not asked
    assert pin.pinned == {"/simulator": SIM}
    assert pin.name_of(SIM) == "/simulator"
    assert pin.refused == {}


def test_anyone_else_is_refused_and_counted_by_name():
    pin = SourcePin("joint_states", ["/simulator"])
    pin.judge(SIM, "/simulator", listed(SIM))
    for _ in range(3):
        assert pin.judge(INTRUDER, "/spoofer", listed(SIM, INTRUDER)) is Verdict.REFUSE
    assert pin.refused == {"/spoofer": 3}
    assert pin.last_refused == "/spoofer"
    assert not pin.accepts(INTRUDER)


def test_a_second_publisher_under_a_source_name_is_refused_while_the_first_lives():
    """Anyone may start a node named /simulator: the first keeps the name while it is in
    the graph; when it has left (a restart), the new one takes it, and that is counted."""
    pin = SourcePin("joint_states", ["/simulator"])
    pin.judge(SIM, "/simulator", listed(SIM))
    assert pin.judge(OTHER, "/simulator", listed(SIM, OTHER)) is Verdict.REFUSE
    assert pin.refused == {f"a second publisher named /simulator (GID {OTHER.hex()})": 1}
    assert pin.changed_hands == 0
    assert pin.judge(OTHER, "/simulator", listed(OTHER)) is Verdict.PINNED  # the first left
    assert (pin.changed_hands, pin.accepts(OTHER), pin.accepts(SIM)) == (1, True, False)


def test_an_unnamed_publisher_is_neither_taken_nor_refused_yet():
    pin = SourcePin("joint_states", ["/simulator"])
    assert pin.judge(SIM, None, listed(SIM)) is Verdict.UNNAMED
    assert pin.refused == {}
    assert pin.judge(SIM, "/simulator", listed(SIM)) is Verdict.PINNED
    assert describe_unnamed(b"\xab\xcd") == "an unnamed publisher (GID abcd)"


def test_a_topic_without_sources_is_open():
    pin = SourcePin("joint_states", [])
    assert pin.open
    assert pin.judge(INTRUDER, None, listed()) is Verdict.ACCEPT


def test_several_sources_of_one_topic_are_each_pinned():
    pin = SourcePin("controller_handoff", ["/a_controller", "/b_controller"])
    assert pin.judge(SIM, "/a_controller", listed(SIM)) is Verdict.PINNED
    assert pin.judge(OTHER, "/b_controller", listed(SIM, OTHER)) is Verdict.PINNED
    assert pin.judge(INTRUDER, "/ghost", listed(SIM, OTHER, INTRUDER)) is Verdict.REFUSE


def test_the_parameter_is_parsed_per_topic_and_written_back_alike():
    entries = ["joint_states=/simulator", "", "controller_handoff=/ns/a", "controller_handoff=/ns/b"]
    sources = parse_sources(entries, ["joint_states", "controller_handoff"])
    assert sources == {"joint_states": {"/simulator"}, "controller_handoff": {"/ns/a", "/ns/b"}}
    assert sources_text(sources) == sorted(e for e in entries if e)


@pytest.mark.parametrize(
    "entry", ["joint_states", "joint_states=simulator", "strain=/simulator", "joint_states=/ns/"]
)
def test_a_bad_entry_is_one_line_naming_the_parameter(entry):
    with pytest.raises(ParameterError, match=r"parameter 'input_sources': .* is not 'topic=/ns/node'"):
        parse_sources([entry], ["joint_states"])
