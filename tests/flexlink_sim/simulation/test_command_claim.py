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
