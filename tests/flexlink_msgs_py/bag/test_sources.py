"""Command publishers' spans (pure) and the message-info callback wrapper."""

from __future__ import annotations

import inspect

import pytest

from flexlink_msgs_py.bag.sources import (
    CommandSources,
    SourcesError,
    Span,
    changed_hands,
    dump_spans,
    load_spans,
)

MS = 1_000_000


def test_a_hand_over_gives_one_span_each_in_order():
    src = CommandSources()
    for k in range(10):
        assert src.observe("joint_command", "aa", k * MS) == (k == 0)
    for k in range(10, 20):
        src.observe("joint_command", "bb", k * MS)
    src.name("aa", "/inverse_dynamics_controller")
    assert src.resolved() == [
        Span("joint_command", "/inverse_dynamics_controller", 0, 9 * MS, 10, "aa"),
        Span("joint_command", "gid:bb", 10 * MS, 19 * MS, 10, "bb"),  # never named by the graph
    ]


def test_the_gids_are_kept_and_a_name_two_publishers_had_is_found():
    """The report's provenance: each span keeps its publisher's GID; a hosted node has
    none; a name under two GIDs changed hands (a restart, or a process that took it)."""
    src = CommandSources()
    src.observe("joint_command", "aa", 0)
    src.observe("joint_command", "hosted:/energy_controller", MS)
    src.observe("joint_command", "cc", 2 * MS)
    src.name("aa", "/energy_controller")
    src.name("hosted:/energy_controller", "/energy_controller")
    src.name("cc", "/energy_controller")
    spans = src.resolved()
    assert [s.gid for s in spans] == ["aa", "", "cc"]
    assert changed_hands((s.publisher, s.gid) for s in spans) == {"/energy_controller": ["aa", "cc"]}
    assert changed_hands([("/a", "aa"), ("/a", "aa"), ("/b", "bb"), ("/c", "")]) == {}
    # a bag recorded before the GIDs were kept reads with none
    old = '[{"topic": "t", "publisher": "/a", "first_ns": 0, "last_ns": 1, "count": 2}]'
    assert load_spans(old) == [Span("t", "/a", 0, 1, 2, "")]


def test_two_publishers_at_once_overlap_and_a_silence_starts_a_new_span():
    src = CommandSources(gap_ns=100 * MS)
    for k in range(5):
        src.observe("effort_controller/commands", "aa", k * MS)
        src.observe("effort_controller/commands", "bb", k * MS)
    assert not src.observe("effort_controller/commands", "aa", 500 * MS)  # known, but after a silence
    spans = [(s.publisher, s.first_ns, s.last_ns, s.count) for s in src.spans]
    assert spans == [("aa", 0, 4 * MS, 5), ("bb", 0, 4 * MS, 5), ("aa", 500 * MS, 500 * MS, 1)]


def test_topics_are_kept_apart():
    src = CommandSources()
    src.observe("joint_command", "aa", 0)
    assert src.observe("effort_controller/commands", "aa", 1)
    assert [s.topic for s in src.spans] == ["joint_command", "effort_controller/commands"]


def test_spans_round_trip_and_bad_metadata_is_refused():
    spans = [Span("joint_command", "/a", 0, 5, 6, "aa"), Span("joint_command", "/b", 6, 9, 4)]
    assert load_spans(dump_spans(spans)) == spans
    backwards = '[{"topic": "t", "publisher": "p", "first_ns": 5, "last_ns": 1, "count": 1}]'
    for text in ("{", "{}", '[{"topic": "x"}]', backwards):
        with pytest.raises(SourcesError, match="flexlink/command_sources"):
            load_spans(text)
    with pytest.raises(ValueError, match="gap_ns must be positive"):
        CommandSources(gap_ns=0)


def test_the_message_info_wrapper_takes_both_calling_conventions():
    """rclpy gives message info to a callback that binds two arguments and not one; the
    EventsExecutor then passes one (message, info) tuple, the single-threaded executor two."""
    from flexlink_msgs_py.runtime.publishers import gid_key, with_message_info

    got = []
    cb = with_message_info(lambda m, i: got.append((m, gid_key(i))))
    sig = inspect.signature(cb)
    with pytest.raises(TypeError):
        sig.bind(object())
    sig.bind(object(), object())
    info = {"publisher_gid": {"implementation_identifier": "rmw_fastrtps_cpp", "data": b"\x01\x0f"}}
    cb((b"m1", info))
    cb(b"m2", info)
    cb(b"m3", {"publisher_gid": None})
    assert got == [(b"m1", "010f"), (b"m2", "010f"), (b"m3", "")]
