"""Flight records as ULog (PX4's log format), written with pyulog.

QGroundControl's log download, Flight Review, PlotJuggler and pyulog read ULog; the
record's arrays go out under PX4's topic and field names (uORB msg definitions) where PX4
has the quantity, one sample per control step, ``timestamp`` in microseconds of
simulation time:

===============================  =============================================================
vehicle_attitude                 q (body FRD -> NED, w x y z)
vehicle_angular_velocity         xyz (body rates, rad/s)
vehicle_local_position           x y z, vx vy vz (NED m, m/s), heading (rad), *_valid
vehicle_local_position_setpoint  x y z, vx vy vz, acceleration[3], thrust[3] (NaN: unset)
vehicle_attitude_setpoint        q_d, thrust_body[3] (collective along -z body)
vehicle_rates_setpoint           roll pitch yaw (rad/s), thrust_body[3]
actuator_motors                  control[12] (first four: motor commands, 0..1; NaN unused)
battery_status                   connected, voltage_v, current_a, discharged_mah (an ideal
                                 pack at BAT1_N_CELLS x BAT1_V_CHARGED: the rotor model's
                                 shaft power, no battery model)
rotor_acoustics (ours)           swl_db, swl_dba (source level, dB re 1 pW), rpm[4]
===============================  =============================================================

The parameters of the flight go in as ULog parameters (INT32 as int32_t, REAL32 as float),
the record's end reason and mission as info messages. pyulog writes the file from a ULog
object; it has no public constructor for one built from arrays, so :func:`ulog_bytes`
fills the same fields its reader fills (pinned pyulog 1.3). pyulog writes the definitions
and subscriptions; the data messages, one per topic per step, are packed here with numpy
in the same layout (pyulog packs them field by field: ~100x slower for a 150-s flight).
"""
from __future__ import annotations

import io
import struct

import numpy as np

from sitl.params.table import PARAMS

_MOTOR_SLOTS = 12  # actuator_motors.control[NUM_CONTROLS]


def _topics(rec, swl_db, swl_dba) -> dict:
    """topic -> (format string of its fields, {field: column array})."""
    t_us = np.round(rec.t_s * 1e6).astype(np.uint64)
    n = len(t_us)
    pos, vel = rec.position_ned_m, rec.velocity_ned_m_s
    valid = np.ones(n, dtype=np.uint8)
    collective = rec.thrust_sp_norm
    thrust_body = {"thrust_body[0]": np.zeros(n), "thrust_body[1]": np.zeros(n), "thrust_body[2]": -collective}
    p = rec.meta.get("params", {})
    volts = float(p.get("BAT1_N_CELLS", PARAMS["BAT1_N_CELLS"].default)) * \
        float(p.get("BAT1_V_CHARGED", PARAMS["BAT1_V_CHARGED"].default))
    current = rec.power_W / volts
    dt_h = np.diff(rec.t_s, prepend=rec.t_s[0] - rec.meta.get("dt_s", 0.0)) / 3600.0
    motors = {f"control[{i}]": rec.motor_cmd_norm[:, i] if i < rec.motor_cmd_norm.shape[1] else np.full(n, np.nan)
              for i in range(_MOTOR_SLOTS)}
    vec = lambda name, a: {f"{name}[{i}]": a[:, i] for i in range(a.shape[1])}  # noqa: E731
    common = {"timestamp": t_us}
    sample = {"timestamp_sample": t_us}
    return {
        "vehicle_attitude": (
            "uint64_t timestamp;uint64_t timestamp_sample;float[4] q;",
            {**common, **sample, **vec("q", rec.quaternion_wxyz)}),
        "vehicle_angular_velocity": (
            "uint64_t timestamp;uint64_t timestamp_sample;float[3] xyz;",
            {**common, **sample, **vec("xyz", rec.rates_body_rad_s)}),
        "vehicle_local_position": (
            "uint64_t timestamp;uint64_t timestamp_sample;float x;float y;float z;float vx;float vy;float vz;"
            "float heading;bool xy_valid;bool z_valid;bool v_xy_valid;bool v_z_valid;",
            {**common, **sample, "x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "vx": vel[:, 0], "vy": vel[:, 1],
             "vz": vel[:, 2], "heading": rec.euler_rad[:, 2], "xy_valid": valid, "z_valid": valid,
             "v_xy_valid": valid, "v_z_valid": valid}),
        "vehicle_local_position_setpoint": (
            "uint64_t timestamp;float x;float y;float z;float vx;float vy;float vz;float[3] acceleration;"
            "float[3] thrust;",
            {**common, "x": rec.position_sp_ned_m[:, 0], "y": rec.position_sp_ned_m[:, 1],
             "z": rec.position_sp_ned_m[:, 2], "vx": rec.velocity_sp_ned_m_s[:, 0],
             "vy": rec.velocity_sp_ned_m_s[:, 1], "vz": rec.velocity_sp_ned_m_s[:, 2],
             **vec("acceleration", rec.acceleration_sp_ned_m_s2), **vec("thrust", rec.thrust_sp_ned)}),
        "vehicle_attitude_setpoint": (
            "uint64_t timestamp;float[4] q_d;float[3] thrust_body;",
            {**common, **vec("q_d", rec.attitude_sp_wxyz), **thrust_body}),
        "vehicle_rates_setpoint": (
            "uint64_t timestamp;float roll;float pitch;float yaw;float[3] thrust_body;",
            {**common, "roll": rec.rates_sp_body_rad_s[:, 0], "pitch": rec.rates_sp_body_rad_s[:, 1],
             "yaw": rec.rates_sp_body_rad_s[:, 2], **thrust_body}),
        "actuator_motors": (
            "uint64_t timestamp;uint64_t timestamp_sample;uint16_t reversible_flags;float[12] control;",
            {**common, **sample, "reversible_flags": np.zeros(n, dtype=np.uint16), **motors}),
        "battery_status": (
            "uint64_t timestamp;bool connected;float voltage_v;float current_a;float discharged_mah;",
            {**common, "connected": valid, "voltage_v": np.full(n, volts), "current_a": current,
             "discharged_mah": np.cumsum(current * dt_h) * 1000.0}),
        "rotor_acoustics": (
            "uint64_t timestamp;float swl_db;float swl_dba;float[4] rpm;",
            {**common, "swl_db": swl_db, "swl_dba": swl_dba, **vec("rpm", rec.rotor_rpm)}),
    }


def _source_levels(rec):
    """Per-step source SWL (dB, dBA): the record's own, else the acoustic model's."""
    if "source_swl_dB" in rec.arrays:
        return rec.arrays["source_swl_dB"], rec.arrays["source_swl_dBA"]
    from sitl.sim.api import add_acoustics
    from sitl.sim.record import FlightRecord

    copy = FlightRecord(dict(rec.arrays), dict(rec.meta))
    add_acoustics(copy, maps=False)
    return copy.arrays["source_swl_dB"], copy.arrays["source_swl_dBA"]


def ulog_bytes(rec, acoustics: bool = True) -> bytes:
    """The flight record as a ULog file (bytes); acoustics=False leaves rotor_acoustics NaN."""
    from pyulog import ULog

    n = len(rec)
    swl = _source_levels(rec) if acoustics and n else (np.full(n, np.nan), np.full(n, np.nan))
    u = ULog(None)
    u._file_version = 1
    u._start_timestamp = int(round(rec.t_s[0] * 1e6)) if n else 0
    row_layout, payloads = [], []
    for msg_id, (name, (fmt, columns)) in enumerate(_topics(rec, *swl).items()):
        u._message_formats[name] = ULog.MessageFormat(f"{name}:{fmt}".encode(), None)
        logged = ULog._MessageAddLogged(struct.pack("<BH", 0, msg_id) + name.encode(), None, u._message_formats)
        u._data_list.append(ULog.Data(logged))  # no samples: subscription only
        arr = np.zeros(n, dtype=logged.dtype)
        for field in arr.dtype.names:
            arr[field] = columns[field]
        # a ULog data message: uint16 size, uint8 'D', uint16 msg_id, the fields (packed)
        row_layout += [(f"size{msg_id}", "<u2"), (f"type{msg_id}", "u1"), (f"id{msg_id}", "<u2"),
                       (f"data{msg_id}", arr.dtype)]
        payloads.append((msg_id, arr))
    rows = np.zeros(n, dtype=row_layout)  # one step's messages side by side: sorted by timestamp
    for msg_id, arr in payloads:
        rows[f"size{msg_id}"] = 2 + arr.dtype.itemsize
        rows[f"type{msg_id}"] = ord("D")
        rows[f"id{msg_id}"] = msg_id
        rows[f"data{msg_id}"] = arr
    meta = rec.meta
    info = {"sys_name": "sitl", "ver_hw": "SITL", "sys_toolchain": "numba",
            "sim_mission": str(meta.get("mission", "")), "sim_end_reason": str(meta.get("record_closed_by",
                                                                                       meta.get("end_reason", "")))}
    for key, value in info.items():
        u._msg_info_dict[key] = value
        u._msg_info_dict_types[key] = f"char[{len(value.encode())}]"
    for name, value in meta.get("params", {}).items():
        d = PARAMS.get(name)
        if d is not None:
            u._initial_parameters[name] = int(value) if d.is_int else float(value)
    buf = io.BytesIO()
    u.write_ulog(buf)
    buf.write(rows.tobytes())
    return buf.getvalue()
