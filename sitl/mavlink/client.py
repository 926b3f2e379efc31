"""Client side of the SITL vehicle for the tuner (or any script): one synchronous link.

Every exchange is a small transaction with a timeout and retries, as the MAVLink protocols
prescribe; the helpers raise :class:`LinkError` (no answer), :class:`CommandError` (a
COMMAND_ACK other than ACCEPTED), :class:`ParamRefused` or :class:`MissionRefused` with the
vehicle's reason, and :class:`~sitl.mavlink.ftp_client.FtpError` for a transfer that could
not be verified.

The evaluation the tuner runs (:meth:`SitlClient.fly`)::

    with SitlClient("127.0.0.1:14550") as link:      # sitl --udp 14550 --speedup max
        link.quiet()                                 # no telemetry it does not need
        record = link.fly(mission, params={"MC_ROLLRATE_P": 0.12}, seed=3, time_limit_s=150)

``fly`` = reset (MAV_CMD_USER_1: seed, time limit) -> set the parameters (echo-checked)
-> upload the mission -> arm -> MAV_CMD_MISSION_START -> wait for the flight-record
counter (NAMED_VALUE_INT "SIM_REC") to step -> fetch ``records/flight_NNNN.npz`` over
MAVLink FTP (size + CRC-32 verified) -> :class:`~sitl.sim.record.FlightRecord`. Started
right after the reset at ``--speedup max``, the record equals ``sitl.simulate`` row for row.
"""
from __future__ import annotations

import io
import json
import math
import select
import socket
import struct
import time
from collections import deque

from sitl.mavlink import px4_modes as PX4
from sitl.mavlink.command_service import FORCE_MAGIC, MAV_CMD_SITL_RESET
from sitl.mavlink.dialect import mavlink
from sitl.mavlink.ftp_client import FtpClient, FtpError
from sitl.mavlink.mission_items import MavItem, items_from_mission
from sitl.mavlink.rtt import Resends, RttEstimator
from sitl.mavlink.telemetry import RECORD_COUNTER_NAME, STREAM_BY_NAME, STREAMS
from sitl.mavlink.wire import (MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, decode_param_bytes, param_id_str,
                               param_set_message, param_value_bytes, raw_payload, setup_signing)
from sitl.params.table import PARAMS

M = mavlink
RESULT_NAMES = {M.MAV_RESULT_ACCEPTED: "ACCEPTED", M.MAV_RESULT_TEMPORARILY_REJECTED: "TEMPORARILY_REJECTED",
                M.MAV_RESULT_DENIED: "DENIED", M.MAV_RESULT_UNSUPPORTED: "UNSUPPORTED", M.MAV_RESULT_FAILED: "FAILED"}
__all__ = ["SitlClient", "LinkError", "CommandError", "ParamRefused", "MissionRefused", "FtpError"]


class LinkError(RuntimeError):
    """The vehicle did not answer."""


class CommandError(RuntimeError):
    def __init__(self, command: int, result: int, reason: str = ""):
        name = RESULT_NAMES.get(result, str(result))
        super().__init__(f"command {command}: {name}" + (f" ({reason})" if reason else ""))
        self.command = command
        self.result = result
        self.reason = reason


class ParamRefused(ValueError):
    """PARAM_SET not applied; ``refused`` maps name -> the vehicle's reason."""

    def __init__(self, refused: dict[str, str]):
        super().__init__("; ".join(f"{k}: {v}" for k, v in refused.items()))
        self.refused = refused


class MissionRefused(RuntimeError):
    def __init__(self, result: int, reason: str = ""):
        super().__init__(f"mission upload refused: MAV_MISSION_RESULT {result}" + (f" ({reason})" if reason else ""))
        self.result = result


def _address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host or "127.0.0.1", int(port)


class SitlClient:
    """A MAVLink link to one SITL vehicle ("HOST:PORT" of ``sitl --udp PORT``)."""

    def __init__(self, address: str = "127.0.0.1:14550", *, system_id: int = 245,
                 component_id: int = M.MAV_COMP_ID_MISSIONPLANNER, target_system: int = 1,
                 signing_key: bytes | None = None, timeout_s: float = 1.0, retries: int = 5):
        self.address = _address(address)
        self.system_id = system_id
        self.component_id = component_id
        self.target_system = target_system
        self.target_component = M.MAV_COMP_ID_AUTOPILOT1
        self.timeout_s = timeout_s
        self.retries = retries
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        except OSError:
            pass
        self.sock.bind(("127.0.0.1" if self.address[0].startswith("127.") else "0.0.0.0", 0))
        self.sock.setblocking(False)
        self.mav = M.MAVLink(None, system_id, component_id)
        self.mav.robust_parsing = True
        self.signing = signing_key is not None
        setup_signing(self.mav, signing_key, link_id=1)
        self.heartbeat = None  # last HEARTBEAT from the vehicle
        self.statustexts: deque = deque(maxlen=200)  # (wall time, severity, text), long texts reassembled
        self._chunks: dict[int, str] = {}
        self.records_closed = None  # last SIM_REC value seen
        self.reached: list[int] = []  # MISSION_ITEM_REACHED seqs, in order
        self.mission_current = None
        self.landed_state = None
        self._next_heartbeat = 0.0
        self._rx: deque = deque()  # datagrams received, not yet read
        self._msgq: deque = deque()  # messages parsed, not yet read
        # Resends wait about a round trip (sitl/mavlink/rtt.py); giving up still takes
        # (retries + 1) x timeout_s of silence.
        self.rtt = RttEstimator(max_s=timeout_s)
        self.ftp = FtpClient(self, timeout_s=0.3, retries=retries)

    # --- plumbing -------------------------------------------------------------------
    def __enter__(self) -> "SitlClient":
        self.wait_heartbeat()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.sock.close()

    def send(self, msg) -> None:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        try:
            self.sock.sendto(buf, self.address)
        except OSError:
            pass  # lost, as UDP loses packets; the transaction retries

    def _beat(self) -> None:
        now = time.monotonic()
        if now >= self._next_heartbeat:
            # 1 Hz once the vehicle is heard; faster before, so that it learns of us soon after it starts.
            self._next_heartbeat = now + (1.0 if self.heartbeat is not None else 0.1)
            self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE, 3))

    def _drain(self) -> None:
        while len(self._rx) < 4096:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                continue  # ICMP "port unreachable" from before the vehicle was up
            if addr == self.address:
                self._rx.append(data)

    def next_datagram(self, timeout_s: float) -> bytes | None:
        """The next datagram from the vehicle, waiting up to ``timeout_s``; None on timeout.

        Datagrams are taken one at a time from a queue, so a transaction that stops reading
        early leaves the rest for the next one.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            self._beat()
            if not self._rx:
                self._drain()
            if self._rx:
                return self._rx.popleft()
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            # Wake for our own HEARTBEAT too: it is how the vehicle learns where we are.
            select.select([self.sock], [], [], min(left, max(0.0, self._next_heartbeat - time.monotonic()) + 1e-3))

    def parse(self, data: bytes) -> list:
        try:
            msgs = self.mav.parse_buffer(data) or []
        except Exception:
            msgs = []
        self.mav.buf = bytearray()  # one datagram, one parse: junk cannot leak into the next
        self.mav.buf_index = 0
        self.mav.expected_length = M.HEADER_LEN_V1 + 2
        out = []
        for m in msgs:
            t = m.get_type()
            if t == "BAD_DATA" or t.startswith("UNKNOWN"):
                continue
            if m.get_srcSystem() != self.target_system:
                continue
            self._observe(m, t)
            out.append(m)
        return out

    def _observe(self, m, t: str) -> None:
        if t == "HEARTBEAT" and m.get_srcComponent() == self.target_component:
            self.heartbeat = m
        elif t == "STATUSTEXT":
            if not m.id:
                self.statustexts.append((time.monotonic(), m.severity, m.text))
            else:  # a chunk of a long text: the one shorter than 50 bytes ends it
                text = self._chunks.pop(m.id, "") + m.text
                if len(m.text) < 50 or m.chunk_seq >= 255:
                    self.statustexts.append((time.monotonic(), m.severity, text))
                else:
                    self._chunks[m.id] = text
        elif t == "NAMED_VALUE_INT" and m.name == RECORD_COUNTER_NAME.decode():
            self.records_closed = m.value if self.records_closed is None else max(self.records_closed, m.value)
        elif t == "MISSION_ITEM_REACHED":
            self.reached.append(m.seq)
        elif t == "MISSION_CURRENT":
            self.mission_current = m
        elif t == "EXTENDED_SYS_STATE":
            self.landed_state = m.landed_state

    def messages(self, timeout_s: float):
        """Messages from the vehicle until ``timeout_s`` passes (observed as they go by)."""
        deadline = time.monotonic() + timeout_s
        while True:
            while self._msgq:
                yield self._msgq.popleft()
            data = self.next_datagram(max(0.0, deadline - time.monotonic()))
            if data is None:
                return
            self._msgq.extend(self.parse(data))

    def recv_match(self, match, timeout_s: float | None = None):
        """The first message for which ``match(msg)`` is true (or whose type is in ``match``)."""
        if not callable(match):
            types = {match} if isinstance(match, str) else set(match)
            match = lambda m, _t=types: m.get_type() in _t  # noqa: E731
        for m in self.messages(self.timeout_s if timeout_s is None else timeout_s):
            if match(m):
                return m
        return None

    def wait_heartbeat(self, timeout_s: float = 30.0, ready: bool = True):
        """Wait for the vehicle's HEARTBEAT (``ready``: past MAV_STATE_BOOT, i.e. simulation loaded)."""
        self._next_heartbeat = 0.0
        m = self.recv_match(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == self.target_component
                            and (not ready or m.system_status != M.MAV_STATE_BOOT), timeout_s)
        if m is None:
            raise LinkError(f"no HEARTBEAT from {self.address[0]}:{self.address[1]} within {timeout_s:g} s")
        return m

    def _recent_text(self, since: float) -> str:
        return "; ".join(t for (w, _s, t) in self.statustexts if w >= since)

    # --- commands -------------------------------------------------------------------
    def command(self, command: int, *params: float, check: bool = True, timeout_s: float | None = None,
                reply: str | None = None):
        """COMMAND_LONG, re-sent until its COMMAND_ACK; returns the result, or (result, reply message).

        With ``reply`` the command is repeated until that message came too (it is sent
        right after the ACK, e.g. for MAV_CMD_REQUEST_MESSAGE). ``check``: raise
        CommandError, with the vehicle's STATUSTEXT reason, unless ACCEPTED.
        """
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        started = time.monotonic()
        sends = Resends(self.rtt, timeout_s, self.retries)
        for attempt, wait in sends:
            sent_at = time.monotonic()
            self.send(M.MAVLink_command_long_message(self.target_system, self.target_component, command,
                                                     min(attempt, 255), *p))
            ack = answer = None
            for m in self.messages(wait):
                t = m.get_type()
                if t == "COMMAND_ACK" and m.command == command and m.result != M.MAV_RESULT_IN_PROGRESS:
                    ack = m
                elif reply is not None and t == reply:
                    answer = m
                if ack is not None and (reply is None or answer is not None or ack.result != M.MAV_RESULT_ACCEPTED):
                    break
            if ack is None or (reply is not None and answer is None and ack.result == M.MAV_RESULT_ACCEPTED):
                continue
            sends.answered(attempt, sent_at)
            if check and ack.result != M.MAV_RESULT_ACCEPTED:
                for _ in self.messages(0.02):  # the STATUSTEXT with the reason follows the ACK
                    pass
                raise CommandError(command, ack.result, self._recent_text(started))
            return (ack.result, answer) if reply is not None else ack.result
        raise LinkError(f"command {command}: no COMMAND_ACK after {sends.tries} tries in {sends.elapsed_s():.1f} s")

    def request_message(self, name: str, timeout_s: float | None = None):
        """MAV_CMD_REQUEST_MESSAGE for message ``name`` (e.g. 'AUTOPILOT_VERSION'); returns it."""
        mid = getattr(M, "MAVLINK_MSG_ID_" + name)
        _, msg = self.command(M.MAV_CMD_REQUEST_MESSAGE, mid, reply=name, timeout_s=timeout_s)
        return msg

    def set_message_rate(self, message: int | str, rate_hz: float | None) -> None:
        """Stream ``message`` to this client at ``rate_hz`` (0: off, None: the vehicle's default)."""
        mid = STREAM_BY_NAME[message].msg_id if isinstance(message, str) else int(message)
        interval = 0.0 if rate_hz is None else (-1.0 if rate_hz <= 0 else 1e6 / rate_hz)
        self.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, mid, interval)

    def quiet(self, keep=("HEARTBEAT",)) -> None:
        """Turn off every stream except ``keep`` (events such as MISSION_ITEM_REACHED still come)."""
        for s in STREAMS.values():
            if s.name not in keep and s.default_hz > 0:
                self.set_message_rate(s.msg_id, 0)

    def arm(self, force: bool = False) -> None:
        self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, FORCE_MAGIC if force else 0)

    def disarm(self, force: bool = False) -> None:
        self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_MAGIC if force else 0)

    def set_mode(self, name: str) -> None:
        """PX4 mode by name: AUTO.MISSION, AUTO.LOITER, AUTO.RTL, AUTO.LAND, AUTO.TAKEOFF."""
        main, sub = PX4.NAME_TO_PX4[name]
        self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)

    def mission_start(self, first: int = 0) -> None:
        self.command(M.MAV_CMD_MISSION_START, first, 0)

    def takeoff(self, altitude_m: float | None = None, home_alt_m: float | None = None) -> None:
        """Take off to ``altitude_m`` above home (None: MIS_TAKEOFF_ALT)."""
        if altitude_m is None:
            amsl = math.nan
        else:
            if home_alt_m is None:
                home = self.request_message("HOME_POSITION")
                home_alt_m = home.altitude / 1000.0
            amsl = home_alt_m + altitude_m
        self.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, amsl)

    def land(self) -> None:
        self.command(M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)

    def rtl(self) -> None:
        self.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    def reset(self, seed: int | None = None, restore_params: bool = False, clear_mission: bool = False,
              time_limit_s: float | None = None) -> None:
        """The SITL reset (MAV_CMD_USER_1): on the ground at home, disarmed, time 0, empty record."""
        self.command(MAV_CMD_SITL_RESET, -1 if seed is None else int(seed), 1 if restore_params else 0,
                     1 if clear_mission else 0, 0 if time_limit_s is None else float(time_limit_s))
        self.reached.clear()

    # --- parameters -----------------------------------------------------------------
    def param_list(self, timeout_s: float = 5.0) -> dict[str, float]:
        """All parameters by index; checks count and index consistency, re-reads missing ones."""
        self.send(M.MAVLink_param_request_list_message(self.target_system, self.target_component))
        values: dict[int, tuple[str, float]] = {}
        count = None
        deadline = time.monotonic() + timeout_s
        quiet_until = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            got = False
            for m in self.messages(min(0.1, max(0.0, deadline - time.monotonic()))):
                if m.get_type() != "PARAM_VALUE":
                    continue
                name = param_id_str(m.param_id)
                if name == "_HASH_CHECK":
                    continue
                if count is None:
                    count = m.param_count
                elif m.param_count != count:
                    raise LinkError(f"param_count changed from {count} to {m.param_count}")
                if not 0 <= m.param_index < count:
                    raise LinkError(f"{name}: param_index {m.param_index} outside [0, {count})")
                prev = values.get(m.param_index)
                if prev is not None and prev[0] != name:
                    raise LinkError(f"index {m.param_index} is both {prev[0]} and {name}")
                values[m.param_index] = (name, decode_param_bytes(raw_payload(m)[0:4], m.param_type))
                got = True
                if len(values) == count:
                    break
            if count is not None and len(values) == count:
                break
            if got:
                quiet_until = time.monotonic() + self.timeout_s
            elif count is not None and time.monotonic() > quiet_until:
                for i in range(count):  # the list went quiet with gaps: read them one by one
                    if i not in values:
                        self.send(M.MAVLink_param_request_read_message(self.target_system, self.target_component,
                                                                       b"", i))
                quiet_until = time.monotonic() + self.timeout_s
        if count is None or len(values) != count:
            raise LinkError(f"parameter list incomplete: {len(values)} of {count}")
        names = [values[i][0] for i in range(count)]
        if len(set(names)) != count:
            raise LinkError("parameter list has duplicate names")
        return {values[i][0]: values[i][1] for i in range(count)}

    def param_get(self, name: str) -> float:
        for _ in range(self.retries + 1):
            self.send(M.MAVLink_param_request_read_message(self.target_system, self.target_component,
                                                           name.encode(), -1))
            m = self.recv_match(lambda m: m.get_type() == "PARAM_VALUE" and param_id_str(m.param_id) == name)
            if m is not None:
                return decode_param_bytes(raw_payload(m)[0:4], m.param_type)
        raise LinkError(f"no PARAM_VALUE for {name}")

    def param_set(self, name: str, value: float) -> float:
        return self.param_set_many({name: value})[name]

    def param_set_many(self, values: dict) -> dict[str, float]:
        """Set several parameters at once (pipelined); returns the echoed values.

        Raises ParamRefused listing every refused one (with the vehicle's STATUSTEXT reason);
        the accepted ones stay set.
        """
        pending: dict[str, bytes] = {}
        for name, value in values.items():
            d = PARAMS.get(name)
            if d is None:
                is_int = isinstance(value, int) and not isinstance(value, bool)
            else:
                is_int = d.is_int
            try:
                raw = param_value_bytes(value, is_int)
            except (OverflowError, ValueError, struct.error):
                raise ParamRefused({name: f"value {value!r} cannot be encoded"}) from None
            pending[name] = raw
        results: dict[str, float] = {}
        refused: dict[str, str] = {}
        started = time.monotonic()
        todo = dict(pending)
        sends = Resends(self.rtt, self.timeout_s, self.retries)
        for attempt, wait in sends:
            sent_at = time.monotonic()
            for name, raw in todo.items():
                is_int = PARAMS[name].is_int if name in PARAMS else False
                self.send(param_set_message(self.target_system, self.target_component, name, raw,
                                            MAV_PARAM_TYPE_INT32 if is_int else MAV_PARAM_TYPE_REAL32))
            first_echo = True
            for m in self.messages(wait):
                t = m.get_type()
                if t == "PARAM_VALUE":
                    name = param_id_str(m.param_id)
                    if name in todo:
                        if first_echo:
                            sends.answered(attempt, sent_at)
                            first_echo = False
                        got = raw_payload(m)[0:4]
                        results[name] = decode_param_bytes(got, m.param_type)
                        if got != todo.pop(name):
                            refused[name] = ""
                elif t == "STATUSTEXT":
                    if m.text.startswith("[pm] unknown param: "):
                        unknown = m.text.split(": ", 1)[1].strip()
                        if todo.pop(unknown, None) is not None:
                            refused[unknown] = m.text
                if not todo:
                    break
            if not todo:
                break
        if todo:
            raise LinkError(f"no PARAM_VALUE echo for {', '.join(todo)}")
        if refused:
            for _ in self.messages(0.02):  # the reasons follow the echoes
                pass
            texts = [t for (w, _s, t) in self.statustexts if w >= started]
            for name in refused:
                refused[name] = refused[name] or next((t for t in texts if name in t), "refused by the vehicle")
            raise ParamRefused(refused)
        return results

    # --- mission --------------------------------------------------------------------
    def mission_upload(self, mission, frame: str = "local") -> int:
        """Upload a Mission (``frame`` 'local' exact or 'global') or a list of MavItem; returns the count."""
        items = list(mission) if isinstance(mission, (list, tuple)) else items_from_mission(mission, frame=frame)
        started = time.monotonic()
        count = len(items)
        for _ in range(self.retries + 1):
            self.send(M.MAVLink_mission_count_message(self.target_system, self.target_component, count, 0))
            last = time.monotonic()
            answered = False
            sent = None  # the last item sent
            while time.monotonic() - last < 1.5:  # devguide default timeout
                m = self.recv_match(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"),
                                    min(0.25, self.rtt.rto()))
                if m is None:
                    if sent is not None:
                        # The item or the vehicle's answer was lost. A lost request is repeated by the
                        # vehicle, a lost final MISSION_ACK is not: it answers a repeat of the last item.
                        self.send(items[sent].to_message(self.target_system, self.target_component))
                    continue
                answered = True
                last = time.monotonic()
                if m.get_type() == "MISSION_ACK":
                    if getattr(m, "mission_type", 0) != 0:
                        continue
                    if m.type != M.MAV_MISSION_ACCEPTED:
                        for _ in self.messages(0.02):
                            pass
                        raise MissionRefused(m.type, self._recent_text(started))
                    return count
                if 0 <= m.seq < count:
                    self.send(items[m.seq].to_message(self.target_system, self.target_component))
                    sent = m.seq
            if answered:
                raise LinkError("mission upload: the vehicle stopped answering")
        raise LinkError("mission upload: no answer to MISSION_COUNT")

    def mission_download(self) -> list[MavItem]:
        count = None
        for _ in range(self.retries + 1):
            self.send(M.MAVLink_mission_request_list_message(self.target_system, self.target_component, 0))
            m = self.recv_match("MISSION_COUNT")
            if m is not None:
                count = m.count
                break
        if count is None:
            raise LinkError("mission download: no MISSION_COUNT")
        items = []
        for seq in range(count):
            for _ in range(self.retries + 1):
                self.send(M.MAVLink_mission_request_int_message(self.target_system, self.target_component, seq, 0))
                m = self.recv_match(lambda m, s=seq: m.get_type() == "MISSION_ITEM_INT" and m.seq == s, 0.25)
                if m is not None:
                    items.append(MavItem.from_message(m))
                    break
            else:
                raise LinkError(f"mission download: no item {seq}")
        self.send(M.MAVLink_mission_ack_message(self.target_system, self.target_component, M.MAV_MISSION_ACCEPTED, 0))
        return items

    def mission_clear(self) -> None:
        for _ in range(self.retries + 1):
            self.send(M.MAVLink_mission_clear_all_message(self.target_system, self.target_component, 0))
            m = self.recv_match("MISSION_ACK")
            if m is not None:
                if m.type != M.MAV_MISSION_ACCEPTED:
                    raise MissionRefused(m.type)
                return
        raise LinkError("mission clear: no MISSION_ACK")

    # --- flight records -------------------------------------------------------------
    def last_record_number(self) -> int:
        """Number of the last closed flight record (0: none yet)."""
        m = self.request_message("NAMED_VALUE_INT")
        self.records_closed = m.value if self.records_closed is None else max(self.records_closed, m.value)
        return m.value

    def wait_record(self, after: int, timeout_s: float = 600.0) -> int:
        """Wait until a flight record newer than ``after`` is closed; returns its number."""
        if self.records_closed is not None and self.records_closed > after:
            return self.records_closed
        deadline = time.monotonic() + timeout_s
        poll_every = 0.25
        next_poll = time.monotonic() + poll_every
        while time.monotonic() < deadline:
            for _ in self.messages(0.05):
                if self.records_closed is not None and self.records_closed > after:
                    return self.records_closed
            if time.monotonic() > next_poll:  # the announcement is a UDP packet too: ask now and then
                poll_every = min(2.0, 2.0 * poll_every)  # a long flight is not polled at 4 Hz
                next_poll = time.monotonic() + poll_every
                if self.last_record_number() > after:
                    return self.records_closed
        raise LinkError(f"no flight record after {after} within {timeout_s:g} s")

    def list_records(self) -> dict:
        """records/index.json: {'last_flight': n, 'records': [{flight, file, size, crc32, ...}]}."""
        return json.loads(self.ftp.fetch("records/index.json"))

    def fetch_record(self, flight: int | None = None):
        """The flight record (default: the newest) as a FlightRecord, transfer verified."""
        from sitl.sim.record import FlightRecord

        if flight is None:
            flight = self.last_record_number()
            if flight == 0:
                raise FtpError("no flight record on the vehicle yet")
        data = self.ftp.fetch(f"records/flight_{int(flight):04d}.npz")
        return FlightRecord.load(io.BytesIO(data))

    # --- the evaluation -------------------------------------------------------------
    def fly(self, mission, params: dict | None = None, seed: int | None = None, time_limit_s: float | None = None,
            frame: str = "local", timeout_s: float = 600.0, acoustics: str | None = None):
        """One evaluation flight from a reset; returns its FlightRecord (see the module docstring).

        ``mission``: a Mission (or list of MavItem); its ``time_limit_s`` applies unless given.
        ``acoustics``: "maps" or "source" adds the acoustic arrays here, as ``sitl.simulate``
        does in-process (a pure function of the record, so not sent over the link).
        """
        if time_limit_s is None:
            time_limit_s = getattr(mission, "time_limit_s", None)
        self.reset(seed=seed, time_limit_s=time_limit_s)
        if params:
            self.param_set_many(params)
        self.mission_upload(mission, frame=frame)
        before = self.last_record_number()
        self.arm()
        self.mission_start()
        number = self.wait_record(before, timeout_s)
        record = self.fetch_record(number)
        if acoustics:
            from sitl.sim.api import add_acoustics

            add_acoustics(record, maps=(acoustics == "maps"))
        return record
