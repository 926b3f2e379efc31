"""Waiting for a flight record: an unanswered poll is not the end of the wait (tuner.link.records)."""
import pytest

from tuner.link.link import LinkError
from tuner.link.records import Records


class _Link:
    def __init__(self):
        self.t = 0.0
        self.records_closed = 0

    def clock(self):
        return self.t

    def messages(self, timeout_s):
        self.t += timeout_s
        return ()

    def record_counter(self, value):
        self.records_closed = max(self.records_closed, value)


class _Commands:
    """The vehicle's answers to SIM_REC polls: none for the first ``silent`` polls, then record 1."""

    def __init__(self, link, silent):
        self.link, self.silent, self.polls = link, silent, 0

    def request_message(self, name):
        self.polls += 1
        if self.polls <= self.silent:
            self.link.t += 3.5  # ten unanswered tries
            raise LinkError("command 512: no COMMAND_ACK after 10 tries in 3.5 s")
        return type("Msg", (), {"value": 1})()


def test_an_unanswered_poll_is_waited_past_and_the_record_found():
    link = _Link()
    cmds = _Commands(link, silent=1)
    assert Records(link, cmds, None).wait_new(0, timeout_s=60.0) == 1
    assert cmds.polls == 2


def test_a_vehicle_that_leaves_two_polls_in_a_row_unanswered_is_gone():
    link = _Link()
    cmds = _Commands(link, silent=2)
    with pytest.raises(LinkError, match="no COMMAND_ACK"):
        Records(link, cmds, None).wait_new(0, timeout_s=60.0)
    assert cmds.polls == 2
