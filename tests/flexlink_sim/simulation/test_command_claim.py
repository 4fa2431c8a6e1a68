"""The command claim (pure): who may command the arm, and how the claim moves."""

from __future__ import annotations

from flexlink_msgs_py.codec.handoff_status import ControllerStatus
from flexlink_sim.simulation.command_claim import CommandClaim, Verdict

A, B, X = "/inverse_dynamics_controller", "/sliding_mode_controller", "/intruder"


def test_a_node_named_at_launch_holds_the_claim_for_good():
    claim = CommandClaim("/outside_pd")
    assert claim.judge("/outside_pd") is Verdict.ACCEPT
    assert not claim.on_status(ControllerStatus(A, True, -1, "inverse_dynamics"))  # no hand-over moves it
    assert claim.judge(A) is Verdict.REFUSE
    assert claim.judge(X) is Verdict.REFUSE
    assert (claim.holder, claim.how) == ("/outside_pd", "named at launch")


def test_without_a_hand_over_the_first_node_to_command_claims_and_keeps_it():
    claim = CommandClaim()
    assert claim.judge(None) is Verdict.HOLD  # the graph has not named it yet
    assert claim.judge("/my_node") is Verdict.ACCEPT
    assert claim.judge(X) is Verdict.REFUSE
    assert claim.refuse(X)
    assert not claim.refuse(X)  # only the first is news
    assert claim.refused == {X: 2}
    # a hand-over controller saying "active" takes it over
    assert claim.on_status(ControllerStatus(A, True, -1))
    assert claim.judge("/my_node") is Verdict.SUPERSEDED


def test_a_switch_moves_the_claim_and_loses_no_answer_whatever_the_order():
    claim = CommandClaim()
    claim.on_status(ControllerStatus(A, True, -1))
    claim.on_status(ControllerStatus(B, False, -1))  # B standing by
    assert claim.judge(A, 100) is Verdict.ACCEPT
    assert claim.judge(B, 101) is Verdict.HOLD  # its "active" may be on its way
    assert claim.judge(X, 101) is Verdict.REFUSE  # not part of the hand-over
    # B's "active" comes before A's "inactive" (two writers: any order)
    assert claim.on_status(ControllerStatus(B, True, -1))
    assert claim.judge(A, 100) is Verdict.HOLD  # A's last answer is not known yet
    claim.on_status(ControllerStatus(A, False, 100))  # A stopped after answering 100
    assert (claim.holder, claim.moves) == (B, 1)
    assert claim.judge(B, 101) is Verdict.ACCEPT
    assert claim.judge(A, 100) is Verdict.ACCEPT  # its own answer, arrived after the switch
    assert claim.judge(A, 101) is Verdict.SUPERSEDED  # past its last one
    assert claim.judge(A) is Verdict.SUPERSEDED  # unstamped: cannot be placed
    # and back
    claim.on_status(ControllerStatus(B, False, 299))
    assert claim.on_status(ControllerStatus(A, True, 100))
    assert claim.judge(A, 300) is Verdict.ACCEPT
    assert claim.judge(B, 300) is Verdict.SUPERSEDED
    assert claim.moves == 2


def test_a_status_that_is_not_active_moves_nothing():
    claim = CommandClaim()
    assert not claim.on_status(ControllerStatus(A, False, -1))
    assert claim.holder is None
    assert claim.judge(A) is Verdict.ACCEPT  # the first to command, then


def test_a_hand_over_holder_that_left_leaves_nobody_holding_the_claim():
    claim = CommandClaim("handoff")
    claim.on_status(ControllerStatus(A, True, -1))
    assert claim.judge(A, 100) is Verdict.ACCEPT
    text = claim.depart()
    assert f"the claim holder {A} has left the graph; nobody holds the claim" in text
    assert (claim.holder, claim.departures, claim.ready) == (None, 1, False)
    assert claim.judge(A, 101) is Verdict.HOLD  # a late answer: held until a status decides
    assert claim.judge(X, 101) is Verdict.HOLD  # the hand-over's to give: nobody takes it
    assert claim.on_status(ControllerStatus(B, True, -1))  # a switch, or the restarted node
    assert claim.judge(B, 102) is Verdict.ACCEPT
    assert claim.moves == 0  # nobody held it when B took it
    assert claim.on_status(ControllerStatus(A, True, -1))  # A back under its name, its own "active"
    assert claim.holder == A


def test_without_a_hand_over_the_next_node_to_command_claims_when_the_holder_left():
    claim = CommandClaim()
    assert claim.judge("/spoofer") is Verdict.ACCEPT  # the first to command
    assert claim.judge("/my_node") is Verdict.REFUSE
    claim.depart()
    assert claim.judge("/my_node") is Verdict.ACCEPT
    assert (claim.holder, claim.how) == ("/my_node", "the first node to command")
    assert claim.judge("/spoofer") is Verdict.REFUSE


def test_a_node_named_at_launch_keeps_the_claim_while_it_is_gone():
    claim = CommandClaim("/outside_pd")
    assert claim.judge("/outside_pd") is Verdict.ACCEPT
    assert "it keeps the claim (named at launch)" in claim.depart()
    assert claim.absent
    assert claim.holder == "/outside_pd"
    assert claim.judge(X) is Verdict.REFUSE
    assert claim.judge("/outside_pd") is Verdict.ACCEPT  # back
    assert not claim.absent


def test_every_command_not_applied_is_counted_per_publisher_and_reason():
    claim = CommandClaim()
    claim.on_status(ControllerStatus(A, True, -1))
    claim.refuse(X)
    claim.refuse(X)
    claim.supersede(B, 3)
    claim.drop(A, "stale")
    claim.drop(A, "expired", 2)
    assert claim.dropped == {X: {"refused": 2}, B: {"superseded": 3}, A: {"stale": 1, "expired": 2}}
    assert claim.superseded == 3
    assert claim.dropped_text() == f"{X} refused 2, {A} expired 2 stale 1, {B} superseded 3"
