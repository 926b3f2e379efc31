"""The abort criteria (the tuner's :class:`tuner.scoring.feasibility.AbortMonitor`), row by row, compiled.

A campaign checks every flight once per simulated second; in numpy each check cost
~160 us of array set-up on ~125 rows, about a fifth of the flight's own time over a
150-s mission. One pass over the rows in numba does the same checks for a few
microseconds. Imported on first use (the tuner's ``import tuner.scoring.feasibility`` stays free of numba).

:func:`fly_checked` flies a whole in-process flight in one call: the simulation kernel
chunk by chunk, each chunk's rows checked as they are written. Called from Python once
per chunk instead, the kernel's ~110 argument arrays are unboxed every time (~80-140 us
per call here, 27 calls per 150-s flight at 5-s checks: ~3 ms of a ~60-ms evaluation).
"""
from __future__ import annotations

import math

import sitl  # noqa: F401  (configures numba's cache directory before numba loads)
from sitl.control.nav_state import END_NONE
from sitl.jit import njit
from sitl.sim.kernel import run_steps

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


@njit(cache=True, nogil=True)
def fly_checked(n_steps, st, fp, bp, mission, surrogate, noise, imu_noise, rec, row0, scratch, full_record,
                chunk_steps, start_ned_m, targets_ned_m, d0_m, carry, no_movement_after_s, min_displacement_m,
                first_waypoint_timeout_s, diverge_margin_m):
    """``run_steps`` for up to n_steps in chunks of chunk_steps, :func:`first_failure` over each chunk.

    The arguments up to ``full_record`` are run_steps's (``sitl.sim.simulation.Simulation.step_checked``
    passes them), the rest first_failure's. Stops after the chunk in which a row fails, or when the
    flight ends: the rows flown and checked are those of the Python loop over chunks. Returns
    (steps run, failing row counted from row0 or -1, failure code).
    """
    done = 0
    while done < n_steps:
        n = min(chunk_steps, n_steps - done)
        r0 = row0 + done
        ran = run_steps(n, st, fp, bp, mission, surrogate, noise[done:done + n], imu_noise[done:done + n], rec, r0,
                        scratch, full_record)
        done += ran
        if ran > 0:
            r1 = r0 + ran
            row, code = first_failure(rec.t_s[r0:r1], rec.position_ned_m[r0:r1], rec.mission_item[r0:r1],
                                      start_ned_m, targets_ned_m, d0_m, carry, no_movement_after_s,
                                      min_displacement_m, first_waypoint_timeout_s, diverge_margin_m)
            if code != OK:
                return done, r0 - row0 + row, code
        if ran == 0 or st.nav.end != END_NONE:
            break
    return done, -1, OK
