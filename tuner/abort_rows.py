"""The abort criteria of :class:`tuner.feasibility.AbortMonitor`, row by row, compiled.

A campaign checks every flight once per simulated second; in numpy each check cost
~160 us of array set-up on ~125 rows, about a fifth of the flight's own time over a
150-s mission. One pass over the rows in numba does the same checks for a few
microseconds. Imported on first use (``import tuner.feasibility`` stays free of numba).
"""
from __future__ import annotations

import math

import sitl  # noqa: F401  (configures numba's cache directory before numba loads)
from sitl.jit import njit

# Failure codes; at one row several may fire, and the name first in alphabetical order is the
# reason (as min() over (row, name) pairs would pick).
OK, DIVERGED, FIRST_WAYPOINT_TIMEOUT, NO_MOVEMENT = 0, 1, 2, 3
REASONS = {DIVERGED: "diverged", FIRST_WAYPOINT_TIMEOUT: "first_waypoint_timeout", NO_MOVEMENT: "no_movement"}


@njit(cache=True)
def first_failure(t_s, pos_ned_m, mission_item, start_ned_m, targets_ned_m, d0_m, carry, no_movement_after_s,
                  min_displacement_m, first_waypoint_timeout_s, diverge_margin_m):
    """(row, code) of the first failing row of the block, (-1, OK) if none.

    ``d0_m[j]``: distance to target j when item j became active (NaN until then; set here);
    ``carry``: [largest displacement from the start so far, 1.0 once the first item was reached],
    updated here so the next block continues from this one.
    """
    n_targets = targets_ned_m.shape[0]
    max_disp = carry[0]
    reached = carry[1] != 0.0
    for r in range(t_s.shape[0]):
        t = t_s[r]
        v = mission_item[r]
        item = int(v) if math.isfinite(v) else 0
        code = OK
        if 0 <= item < n_targets:
            dx = pos_ned_m[r, 0] - targets_ned_m[item, 0]
            dy = pos_ned_m[r, 1] - targets_ned_m[item, 1]
            dz = pos_ned_m[r, 2] - targets_ned_m[item, 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            if math.isnan(d0_m[item]):
                d0_m[item] = d
            if d > d0_m[item] + diverge_margin_m:
                code = DIVERGED
        if item >= 1:
            reached = True
        elif code == OK and not reached and t > first_waypoint_timeout_s:
            code = FIRST_WAYPOINT_TIMEOUT
        if max_disp < min_displacement_m:
            sx = pos_ned_m[r, 0] - start_ned_m[0]
            sy = pos_ned_m[r, 1] - start_ned_m[1]
            sz = pos_ned_m[r, 2] - start_ned_m[2]
            max_disp = max(max_disp, math.sqrt(sx * sx + sy * sy + sz * sz))
            if code == OK and t >= no_movement_after_s and max_disp < min_displacement_m:
                code = NO_MOVEMENT
        if code != OK:
            carry[0] = max_disp
            carry[1] = 1.0 if reached else 0.0
            return r, code
    carry[0] = max_disp
    carry[1] = 1.0 if reached else 0.0
    return -1, OK
