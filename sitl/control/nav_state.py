"""The flight stack's scalar state: mode, arming, mission progress, flight end, hold and anchor points.

One numpy record (``NAV_DTYPE``) that the navigator and the kernel read and write by field name in
numba, and the Python side (``Simulation``, the MAVLink vehicle) by attribute. It lives here, below
the simulation, because the navigator needs it; positions are NED (m), times in s.
"""
from __future__ import annotations

import numpy as np

# Flight modes (PX4 has more; these are the ones this vehicle flies).
MODE_IDLE, MODE_MISSION, MODE_LOITER, MODE_RTL, MODE_LAND, MODE_TAKEOFF = range(6)
MODE_NAMES = ("IDLE", "MISSION", "LOITER", "RTL", "LAND", "TAKEOFF")

# Why a flight ended (``end``) and why it crashed (``crash``).
END_NONE, END_COMPLETE, END_CRASH, END_STALLED = range(4)
CRASH_NONE, CRASH_NAN, CRASH_TILT, CRASH_IMPACT = range(4)

NAV_DTYPE = np.dtype([
    ("time_s", np.float64),  # simulated time
    ("steps", np.int64),  # control steps flown
    ("mode", np.int64),  # MODE_*
    ("armed", np.bool_),
    ("mission_item", np.int64),  # mission item being flown (not "item": np.record has an item() method)
    ("hold_t_s", np.float64),  # time spent at the accepted item
    ("reached", np.int64),  # mission items reached
    ("contact", np.bool_),  # on the ground
    ("crash", np.int64),  # CRASH_*
    ("end", np.int64),  # END_*
    ("done", np.bool_),  # mission complete
    ("still_t_s", np.float64),  # time without moving (stall detection)
    ("still_n", np.float64), ("still_e", np.float64), ("still_d", np.float64),  # where it last moved
    ("hold_n", np.float64), ("hold_e", np.float64), ("hold_d", np.float64),  # loiter point
    ("yaw_sp_rad", np.float64),  # heading the mission asks for
    ("yaw_cmd_rad", np.float64),  # heading setpoint flown: yaw_sp_rad at most MPC_YAWRAUTO_MAX away per s
    ("rtl_phase", np.int64),  # 0 climb, 1 return, 2 land
    ("anchored", np.bool_),  # anchor latched for the current take-off, landing or leg
    ("anchor_n", np.float64), ("anchor_e", np.float64), ("anchor_d", np.float64),  # anchor_d: a leg's start
    ("stop_on_end", np.bool_),  # run_steps returns when the flight ends
    ("item_changed", np.bool_),  # the navigator moved on this step
], align=True)


# Read one field of a nav record from Python: numpy.record's attribute access runs ~5 us of
# Python (numpy/_core/records.py), the structured scalar's own item access ~1 us, and the
# MAVLink vehicle reads armed/landed/mode/time some thousand times per evaluation.
nav_field = np.void.__getitem__


def new_nav() -> np.record:
    """Landed, disarmed, idle at home; the kernel stops when the flight ends."""
    nav = np.zeros(1, dtype=NAV_DTYPE).view(np.recarray)[0]
    nav.contact = True
    nav.stop_on_end = True
    return nav
