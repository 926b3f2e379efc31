"""What both ends of the link agree on beyond the dialect: this SITL's own command and names,
the telemetry stream table, and the MAVLink FTP payload format.

The vehicle's services (``command_service``, ``telemetry``, ``ftp_service``, ``server``)
and the ground side (:mod:`tuner.link`) import these from here, so the ground side never
imports a service module. With ``dialect``, ``wire``, ``rtt``, ``mission_items`` and
``px4_modes`` this is the protocol layer of :mod:`sitl.mavlink`.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from sitl.mavlink.dialect import mavlink as M

# --- this SITL's additions ----------------------------------------------------------
MAV_CMD_SITL_RESET = M.MAV_CMD_USER_1  # p1 seed, p2 restore launch params, p3 clear mission, p4 time limit s
MAV_CMD_SITL_DATAGRAMS = M.MAV_CMD_USER_2  # p1 largest datagram this client reads, bytes (0/NaN: the default)
FORCE_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM p2: force (PX4's value)
RECORD_COUNTER_NAME = b"SIM_REC"  # NAMED_VALUE_INT: number of the last closed flight record


# --- telemetry streams (PX4 "normal" mode defaults, see sitl.mavlink.telemetry) -------
@dataclass(frozen=True)
class Stream:
    msg_id: int
    name: str
    default_hz: float


STREAMS: dict[int, Stream] = {s.msg_id: s for s in (
    Stream(M.MAVLINK_MSG_ID_HEARTBEAT, "HEARTBEAT", 1.0),
    Stream(M.MAVLINK_MSG_ID_SYS_STATUS, "SYS_STATUS", 1.0),
    Stream(M.MAVLINK_MSG_ID_SYSTEM_TIME, "SYSTEM_TIME", 1.0),
    Stream(M.MAVLINK_MSG_ID_ATTITUDE, "ATTITUDE", 15.0),
    Stream(M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, "ATTITUDE_QUATERNION", 10.0),
    Stream(M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, "LOCAL_POSITION_NED", 1.0),
    Stream(M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, "GLOBAL_POSITION_INT", 5.0),
    Stream(M.MAVLINK_MSG_ID_GPS_RAW_INT, "GPS_RAW_INT", 1.0),
    Stream(M.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION", 0.5),
    Stream(M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, "EXTENDED_SYS_STATE", 1.0),
    Stream(M.MAVLINK_MSG_ID_BATTERY_STATUS, "BATTERY_STATUS", 0.5),
    Stream(M.MAVLINK_MSG_ID_ESC_STATUS, "ESC_STATUS", 1.0),
    Stream(M.MAVLINK_MSG_ID_VFR_HUD, "VFR_HUD", 4.0),
    Stream(M.MAVLINK_MSG_ID_MISSION_CURRENT, "MISSION_CURRENT", 1.0),
    Stream(M.MAVLINK_MSG_ID_TIMESYNC, "TIMESYNC", 0.0),
    Stream(M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, "NAMED_VALUE_FLOAT", 1.0),
    Stream(M.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY, "DEBUG_FLOAT_ARRAY", 1.0),
    Stream(M.MAVLINK_MSG_ID_NAMED_VALUE_INT, "NAMED_VALUE_INT", 1.0),
)}
STREAM_BY_NAME = {s.name: s for s in STREAMS.values()}


# --- MAVLink FTP: opcodes, NAK codes, the 251-byte payload ------------------------------
OP_NONE, OP_TERMINATE, OP_RESET, OP_LIST, OP_OPEN_RO, OP_READ, OP_CREATE, OP_WRITE, OP_REMOVE_FILE, \
    OP_MKDIR, OP_RMDIR, OP_OPEN_WO, OP_TRUNCATE, OP_RENAME, OP_CRC32, OP_BURST = range(16)
OP_ACK, OP_NAK = 128, 129
ERR_NONE, ERR_FAIL, ERR_FAIL_ERRNO, ERR_INVALID_SIZE, ERR_INVALID_SESSION, ERR_NO_SESSIONS, ERR_EOF, \
    ERR_UNKNOWN_COMMAND, ERR_FILE_EXISTS, ERR_FILE_PROTECTED, ERR_FILE_NOT_FOUND = range(11)
NAK_TEXT = {ERR_FAIL: "fail", ERR_FAIL_ERRNO: "fail (errno)", ERR_INVALID_SIZE: "invalid data size",
            ERR_INVALID_SESSION: "invalid session", ERR_NO_SESSIONS: "no sessions available", ERR_EOF: "end of file",
            ERR_UNKNOWN_COMMAND: "unknown command", ERR_FILE_EXISTS: "file exists",
            ERR_FILE_PROTECTED: "file protected", ERR_FILE_NOT_FOUND: "file not found"}

DATA_MAX = 239
FTP_HEADER = struct.Struct("<HBBBBBBI")  # seq, session, opcode, size, req_opcode, burst_complete, padding, offset


def pack_ftp(seq: int, session: int, opcode: int, req_opcode: int, offset: int = 0, data: bytes = b"",
             burst_complete: int = 0) -> bytes:
    """The 251-byte FTP payload (header + data, zero padded)."""
    head = FTP_HEADER.pack(seq & 0xFFFF, session, opcode, len(data), req_opcode, burst_complete, 0,
                           offset & 0xFFFFFFFF)
    return (head + data).ljust(251, b"\x00")


def unpack_ftp(payload: bytes) -> tuple:
    """(seq, session, opcode, size, req_opcode, burst_complete, offset, data)."""
    seq, session, opcode, size, req_op, burst, _pad, offset = FTP_HEADER.unpack_from(payload, 0)
    size = min(size, DATA_MAX)
    return seq, session, opcode, size, req_op, burst, offset, bytes(payload[12:12 + size])
