"""Flight records on the vehicle: the SIM_REC counter, waiting for a new record, fetching one over FTP."""
from __future__ import annotations

import io
import json

from tuner.link.ftp import FtpError
from tuner.link.link import LinkError


class Records:
    def __init__(self, link, commands, ftp):
        self.link = link
        self.commands = commands
        self.ftp = ftp

    def last_number(self) -> int:
        """Number of the last closed flight record (0: none yet)."""
        m = self.commands.request_message("NAMED_VALUE_INT")
        self.link.record_counter(m.value)
        return m.value

    def wait_new(self, after: int, timeout_s: float = 600.0) -> int:
        """Wait until a flight record newer than ``after`` is closed; returns its number."""
        link = self.link
        if link.records_closed is not None and link.records_closed > after:
            return link.records_closed
        deadline = link.clock() + timeout_s
        poll_every = 0.25
        next_poll = link.clock() + poll_every
        unanswered = 0
        while link.clock() < deadline:
            for _ in link.messages(0.05):
                if link.records_closed is not None and link.records_closed > after:
                    return link.records_closed
            if link.clock() > next_poll:  # the announcement is a UDP packet too: ask now and then
                poll_every = min(2.0, 2.0 * poll_every)  # a long flight is not polled at 4 Hz
                next_poll = link.clock() + poll_every
                try:
                    if self.last_number() > after:
                        return link.records_closed
                    unanswered = 0
                except LinkError:
                    # A poll is only a second way to learn of the record: one that a vehicle too busy
                    # for a few seconds (a loaded machine) leaves unanswered is waited past; a second
                    # in a row means the vehicle is gone.
                    unanswered += 1
                    if unanswered > 1:
                        raise
        raise LinkError(f"no flight record after {after} within {timeout_s:g} s")

    def index(self) -> dict:
        """records/index.json: {'last_flight': n, 'records': [{flight, file, size, crc32, ...}]}."""
        return json.loads(self.ftp.fetch("records/index.json"))

    def fetch(self, flight: int | None = None, fields: tuple[str, ...] | None = None):
        """The flight record (default: the newest) as a FlightRecord, transfer verified.

        ``fields``: only these arrays (and the meta), fewer bytes over the link.
        """
        from sitl.sim.record import FlightRecord

        if flight is None:
            flight = self.last_number()
            if flight == 0:
                raise FtpError("no flight record on the vehicle yet")
        query = f"?fields={','.join(fields)}" if fields else ""
        data = self.ftp.fetch(f"records/flight_{int(flight):04d}.npz{query}")
        return FlightRecord.load(io.BytesIO(data))
