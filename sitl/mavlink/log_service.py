"""Log protocol (LOG_REQUEST_LIST / LOG_REQUEST_DATA), the way QGroundControl downloads PX4 logs.

The logs are the stored flight records (their number is the log id) served as ULog files
(:mod:`sitl.sim.ulog`: PX4's topics, readable by Flight Review, PlotJuggler and pyulog; the
``.npz`` record stays on MAVLink FTP, the fast path). LOG_REQUEST_LIST is answered with one
LOG_ENTRY per record in the asked id range; when the range holds none (no records, start >
end, unknown ids) with one empty LOG_ENTRY (id 0, size 0, num_logs and last_log_num as they
are), as PX4 does. LOG_REQUEST_DATA streams LOG_DATA (90 bytes each) over the asked byte
range, paced at ``rate_pps`` packets per second in bursts of at most ``burst`` so that no
socket buffer on the way overflows and a multi-megabyte log arrives whole, ending with a
short (possibly empty) packet at the end of the file; LOG_REQUEST_END stops it; LOG_ERASE
drops all records. LOG_ENTRY.time_utc is the wall-clock time the record was closed: it
dates a file, and simulation time restarts at every reset.
"""
from __future__ import annotations

import struct
import time

from sitl.mavlink.dialect import mavlink
from sitl.mavlink.wire import RawMessage

M = mavlink
LOG_DATA_MAX = 90
ALL = 0xFFFFFFFF


class _LogDataTemplate:
    id = M.MAVLINK_MSG_ID_LOG_DATA
    crc_extra = M.MAVLink_log_data_message.crc_extra

    @staticmethod
    def get_type() -> str:
        return "LOG_DATA"


class LogService:
    def __init__(self, records, send, system_id: int = 1, component_id: int = 1, rate_pps: float = 4000.0,
                 burst: int = 64, wall=time.monotonic):
        self.records = records
        self.send = send
        self.system_id = system_id
        self.component_id = component_id
        self.rate_pps = float(rate_pps)
        self.burst = int(burst)
        self.wall = wall
        self._streams: dict = {}  # peer -> [log id, data, next offset, end offset]
        self._credit = 0.0  # packets that may go now (token bucket)
        self._credit_at = wall()
        # the class, not an instance: LOG_DATA has a field named ``id`` that shadows the message id
        self._template = _LogDataTemplate

    def handle(self, peer, msg) -> None:
        if msg.target_system not in (0, self.system_id) or msg.target_component not in (0, self.component_id):
            return
        t = msg.get_type()
        if t == "LOG_REQUEST_LIST":
            stored = self.records.entries()
            entries = [e for e in stored if msg.start <= e.number <= msg.end]
            last = self.records.last_number if stored else 0
            if not entries:
                self.send(M.MAVLink_log_entry_message(0, len(stored), last, 0, 0), peer)
            for e in entries:
                self.send(M.MAVLink_log_entry_message(e.number, len(stored), last, int(e.created_unix_s),
                                                      len(self.records.ulog(e.number))), peer)
        elif t == "LOG_REQUEST_DATA":
            data = self.records.ulog(msg.id)
            if data is None:
                self.send(M.MAVLink_log_data_message(msg.id, msg.ofs, 0, [0] * LOG_DATA_MAX), peer)
                return
            end = len(data) if msg.count == ALL else min(len(data), msg.ofs + msg.count)
            if not self._streams:
                self._credit, self._credit_at = float(self.burst), self.wall()
            self._streams[peer] = [msg.id, data, msg.ofs, end]
        elif t == "LOG_REQUEST_END":
            self._streams.pop(peer, None)
        elif t == "LOG_ERASE":
            self.records.clear()
            self._streams.clear()

    def next_due_s(self) -> float:
        """Wall seconds until the next LOG_DATA may go (inf: no transfer running)."""
        if not self._streams:
            return float("inf")
        return max(0.0, (1.0 - self._credit) / self.rate_pps)

    def poll(self) -> bool:
        """Send the LOG_DATA packets due now; True while a transfer could send more at once."""
        if not self._streams:
            return False
        now = self.wall()
        self._credit = min(float(self.burst), self._credit + (now - self._credit_at) * self.rate_pps)
        self._credit_at = now
        for peer, st in list(self._streams.items()):
            log_id, data, ofs, end = st
            share = int(self._credit / len(self._streams))
            self._credit -= share
            for _ in range(share):
                chunk = data[ofs:min(end, ofs + LOG_DATA_MAX)]
                # packed directly (wire order ofs, id, count, data), as FTP's bursts: ~10x cheaper
                payload = struct.pack("<IHB", ofs, log_id, len(chunk)) + chunk.ljust(LOG_DATA_MAX, b"\x00")
                self.send(RawMessage(self._template, payload), peer)
                ofs += len(chunk)
                if len(chunk) < LOG_DATA_MAX or ofs >= end:
                    del self._streams[peer]
                    break
            else:
                st[2] = ofs
        return bool(self._streams) and self._credit >= 1.0

    def forget(self, peer) -> None:
        self._streams.pop(peer, None)
