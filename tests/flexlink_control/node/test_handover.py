"""The hand-over ledger: a switch never answers a stamp twice nor skips one, whatever
order the statuses arrive in (no ROS)."""

from __future__ import annotations

from flexlink_control.node.handover import HandoverLedger
from flexlink_msgs_py.codec.handoff_status import ControllerStatus

ID, SMC = "/inverse_dynamics_controller", "/sliding_mode_controller"


def test_alone_a_controller_answers_every_new_stamp():
    ledger = HandoverLedger(ID)
    assert not ledger.activate()
    assert ledger.may_answer(0)
    ledger.answered(0)
    assert not ledger.may_answer(0)
    assert ledger.may_answer(1)
    assert ledger.status() == ControllerStatus(ID, True, 0)


def test_activated_beside_an_active_peer_it_waits_then_answers_after_the_peers_last_stamp():
    new = HandoverLedger(SMC)
    new.on_peer(ControllerStatus(ID, True, 41))
    assert new.activate()  # must wait for the peer's "inactive"
    assert not new.may_answer(42)
    double, complete = new.on_peer(ControllerStatus(ID, False, 42))
    assert (double, complete) == (False, True)
    assert new.floor() == 42
    assert not new.may_answer(42)  # the peer answered it
    assert new.may_answer(43)


def test_a_peer_answering_what_we_answered_is_a_double_answer():
    ledger = HandoverLedger(SMC)
    ledger.activate()
    ledger.answered(10)
    double, _ = ledger.on_peer(ControllerStatus(ID, True, 10))
    assert double
    assert ledger.double_answers == 1


def test_our_own_status_echoed_back_is_ignored():
    ledger = HandoverLedger(ID)
    ledger.activate()
    assert ledger.on_peer(ControllerStatus(ID, True, 5)) == (False, False)
    assert ledger.peers == {}


def test_after_a_clock_jump_every_stamp_is_new_again():
    ledger = HandoverLedger(SMC)
    ledger.on_peer(ControllerStatus(ID, False, 5_000))
    ledger.activate()
    ledger.answered(6_000)
    ledger.forget()
    assert ledger.floor() == -1
    assert ledger.may_answer(1)
    assert ledger.peers[ID].last_answered_ns == -1


def test_deactivated_it_answers_nothing():
    ledger = HandoverLedger(ID)
    ledger.activate()
    ledger.deactivate()
    assert not ledger.may_answer(100)
    assert ledger.status().active is False
