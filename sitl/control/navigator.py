"""Navigator: mission progress and flight modes -> position/velocity setpoints.

Like PX4's navigator + flight tasks, reduced to what the paper's missions and
the MAVLink modes need: take off, fly to waypoints (acceptance radius, hold
time, speed), land, loiter, return to launch. Writes NED setpoints; NaN in a
position component hands that axis to the velocity feed-forward.
"""
from __future__ import annotations

import math

from numba import njit

from sitl.mission.mission import (ITEM_ACC_RAD, ITEM_CMD, ITEM_D, ITEM_E, ITEM_HOLD, ITEM_N, ITEM_SPEED,
                                  ITEM_YAW, MAV_CMD_NAV_LAND, MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_NAV_TAKEOFF,
                                  MAV_CMD_NAV_WAYPOINT)
from sitl.sim.state import (MODE_LAND, MODE_LOITER, MODE_MISSION, MODE_RTL, MODE_TAKEOFF, NAV_ANCHOR_E,
                            NAV_ANCHOR_N, NAV_CONTACT, NAV_DONE, NAV_HOLD_D, NAV_HOLD_E, NAV_HOLD_N, NAV_HOLD_T,
                            NAV_ITEM, NAV_ITEM_CHANGED, NAV_ANCHORED, NAV_MODE, NAV_REACHED, NAV_RTL_PHASE,
                            NAV_YAW_SP)

_LAND_SLOW_ALT_M = 10.0  # below this height a landing descends at MPC_LAND_SPEED


@njit(cache=True)
def set_hold_here(nav, x):
    nav[NAV_HOLD_N] = x[0]
    nav[NAV_HOLD_E] = x[1]
    nav[NAV_HOLD_D] = x[2]


@njit(cache=True)
def _land(nav, x, fp, n, e, pos_sp, vel_ff):
    """Descend over (n, e) (NaN: where the landing started); True once on the ground."""
    if nav[NAV_ANCHORED] == 0.0:
        nav[NAV_ANCHORED] = 1.0
        nav[NAV_ANCHOR_N] = x[0] if math.isnan(n) else n
        nav[NAV_ANCHOR_E] = x[1] if math.isnan(e) else e
    pos_sp[0] = nav[NAV_ANCHOR_N]
    pos_sp[1] = nav[NAV_ANCHOR_E]
    pos_sp[2] = math.nan
    vel_ff[2] = fp.land_speed if -x[2] < _LAND_SLOW_ALT_M else fp.vel_max_dn
    return nav[NAV_CONTACT] != 0.0 and x[5] > -0.1


@njit(cache=True)
def navigate(nav, x, mission, fp, dt, pos_sp, vel_ff, limits):
    """Update mission/mode state and write pos_sp, vel_ff (3,) and limits (xy, up, dn).

    Returns True when the vehicle should disarm (a landing has touched down).
    """
    for i in range(3):
        vel_ff[i] = 0.0
    limits[0] = fp.vel_max_xy
    limits[1] = fp.vel_max_up
    limits[2] = fp.vel_max_dn
    nav[NAV_ITEM_CHANGED] = 0.0
    mode = int(nav[NAV_MODE])
    disarm = False
    if mode == MODE_MISSION and _at_item(nav, mission, MAV_CMD_NAV_RETURN_TO_LAUNCH):
        nav[NAV_MODE] = MODE_RTL  # PX4: a Return item flies the RTL mode; it is reached at touchdown
        nav[NAV_RTL_PHASE] = 0.0
        nav[NAV_ANCHORED] = 0.0
        mode = MODE_RTL

    if mode == MODE_MISSION:
        idx = int(nav[NAV_ITEM])
        n_items = mission.shape[0]
        if idx >= n_items or mission[0, ITEM_CMD] < 0.0:
            nav[NAV_DONE] = 1.0
            nav[NAV_MODE] = MODE_LOITER
            mode = MODE_LOITER
        else:
            it = mission[idx]
            cmd = int(it[ITEM_CMD])
            reached = False
            if cmd == MAV_CMD_NAV_TAKEOFF:
                if nav[NAV_ANCHORED] == 0.0:
                    nav[NAV_ANCHOR_N] = x[0] if math.isnan(it[ITEM_N]) else it[ITEM_N]
                    nav[NAV_ANCHOR_E] = x[1] if math.isnan(it[ITEM_E]) else it[ITEM_E]
                    nav[NAV_ANCHORED] = 1.0
                pos_sp[0] = nav[NAV_ANCHOR_N]
                pos_sp[1] = nav[NAV_ANCHOR_E]
                pos_sp[2] = it[ITEM_D]
                limits[1] = min(fp.tko_speed, fp.vel_max_up)
                reached = abs(x[2] - it[ITEM_D]) < it[ITEM_ACC_RAD]
            elif cmd == MAV_CMD_NAV_LAND:
                reached = _land(nav, x, fp, it[ITEM_N], it[ITEM_E], pos_sp, vel_ff)
                if reached:
                    disarm = True
            else:  # MAV_CMD_NAV_WAYPOINT
                pos_sp[0] = it[ITEM_N]
                pos_sp[1] = it[ITEM_E]
                pos_sp[2] = it[ITEM_D]
                limits[0] = min(it[ITEM_SPEED], fp.vel_max_xy)
                dn = x[0] - it[ITEM_N]
                de = x[1] - it[ITEM_E]
                dd = x[2] - it[ITEM_D]
                reached = dn * dn + de * de + dd * dd < it[ITEM_ACC_RAD] * it[ITEM_ACC_RAD]
            if not math.isnan(it[ITEM_YAW]):
                nav[NAV_YAW_SP] = it[ITEM_YAW]
            if reached or nav[NAV_HOLD_T] > 0.0:
                # Once accepted, an item's hold time runs even if the vehicle drifts out.
                nav[NAV_HOLD_T] += dt
                if nav[NAV_HOLD_T] >= it[ITEM_HOLD] + 1e-12 or it[ITEM_HOLD] <= 0.0:
                    nav[NAV_REACHED] += 1.0
                    nav[NAV_ITEM] = idx + 1
                    nav[NAV_HOLD_T] = 0.0
                    nav[NAV_ANCHORED] = 0.0
                    nav[NAV_ITEM_CHANGED] = 1.0
                    if cmd == MAV_CMD_NAV_WAYPOINT or cmd == MAV_CMD_NAV_TAKEOFF:
                        nav[NAV_HOLD_N] = pos_sp[0]
                        nav[NAV_HOLD_E] = pos_sp[1]
                        nav[NAV_HOLD_D] = pos_sp[2]
                    else:
                        set_hold_here(nav, x)
                    if idx + 1 >= n_items:
                        nav[NAV_DONE] = 1.0
                        nav[NAV_MODE] = MODE_LOITER
            return disarm

    if mode == MODE_TAKEOFF:
        if nav[NAV_ANCHORED] == 0.0:
            nav[NAV_ANCHOR_N] = x[0]
            nav[NAV_ANCHOR_E] = x[1]
            nav[NAV_HOLD_D] = x[2] - fp.takeoff_alt_m
            nav[NAV_ANCHORED] = 1.0
        pos_sp[0] = nav[NAV_ANCHOR_N]
        pos_sp[1] = nav[NAV_ANCHOR_E]
        pos_sp[2] = nav[NAV_HOLD_D]
        limits[1] = min(fp.tko_speed, fp.vel_max_up)
        if abs(x[2] - nav[NAV_HOLD_D]) < 0.5:
            nav[NAV_HOLD_N] = nav[NAV_ANCHOR_N]
            nav[NAV_HOLD_E] = nav[NAV_ANCHOR_E]
            nav[NAV_ANCHORED] = 0.0
            nav[NAV_MODE] = MODE_LOITER
        return False

    if mode == MODE_LOITER:
        pos_sp[0] = nav[NAV_HOLD_N]
        pos_sp[1] = nav[NAV_HOLD_E]
        pos_sp[2] = nav[NAV_HOLD_D]
        return False

    if mode == MODE_LAND:
        return _land(nav, x, fp, math.nan, math.nan, pos_sp, vel_ff)

    if mode == MODE_RTL:
        return _rtl(nav, x, mission, fp, dt, pos_sp, vel_ff, limits)

    # MODE_IDLE: hold where we are
    pos_sp[0] = x[0]
    pos_sp[1] = x[1]
    pos_sp[2] = x[2]
    return False


@njit(cache=True)
def _at_item(nav, mission, command):
    idx = int(nav[NAV_ITEM])
    return mission[0, ITEM_CMD] >= 0.0 and idx < mission.shape[0] and int(mission[idx, ITEM_CMD]) == command


@njit(cache=True)
def _rtl(nav, x, mission, fp, dt, pos_sp, vel_ff, limits):
    """PX4's Return: climb to RTL_RETURN_ALT, fly home, descend to RTL_DESCEND_ALT, wait
    RTL_LAND_DELAY, land (phases 0-4 in NAV_RTL_PHASE). True at touchdown (disarm)."""
    alt = max(fp.rtl_alt_m, -x[2])
    phase = int(nav[NAV_RTL_PHASE])
    if phase == 0:  # climb to the return altitude over the current position
        if nav[NAV_ANCHORED] == 0.0:
            nav[NAV_ANCHOR_N] = x[0]
            nav[NAV_ANCHOR_E] = x[1]
            nav[NAV_HOLD_D] = -alt
            nav[NAV_ANCHORED] = 1.0
        pos_sp[0] = nav[NAV_ANCHOR_N]
        pos_sp[1] = nav[NAV_ANCHOR_E]
        pos_sp[2] = nav[NAV_HOLD_D]
        if abs(x[2] - nav[NAV_HOLD_D]) < 1.0:
            nav[NAV_RTL_PHASE] = 1.0
    elif phase == 1:  # return over home
        pos_sp[0] = 0.0
        pos_sp[1] = 0.0
        pos_sp[2] = nav[NAV_HOLD_D]
        limits[0] = min(fp.cruise_m_s, fp.vel_max_xy)
        if x[0] * x[0] + x[1] * x[1] < 1.0:
            nav[NAV_RTL_PHASE] = 2.0
            nav[NAV_HOLD_D] = max(nav[NAV_HOLD_D], -fp.rtl_descend_alt_m)
    elif phase <= 3:  # descend over home, then wait RTL_LAND_DELAY (< 0: for ever)
        pos_sp[0] = 0.0
        pos_sp[1] = 0.0
        pos_sp[2] = nav[NAV_HOLD_D]
        if phase == 2 and abs(x[2] - nav[NAV_HOLD_D]) < 1.0:
            nav[NAV_RTL_PHASE] = 3.0
            nav[NAV_HOLD_T] = 0.0
        elif phase == 3:
            nav[NAV_HOLD_T] += dt
            if fp.rtl_land_delay_s >= 0.0 and nav[NAV_HOLD_T] >= fp.rtl_land_delay_s:
                nav[NAV_RTL_PHASE] = 4.0
                nav[NAV_HOLD_T] = 0.0
                nav[NAV_ANCHORED] = 0.0  # let the landing latch home as its anchor
    elif _land(nav, x, fp, 0.0, 0.0, pos_sp, vel_ff):
        if _at_item(nav, mission, MAV_CMD_NAV_RETURN_TO_LAUNCH):  # the mission's Return item is done
            nav[NAV_REACHED] += 1.0
            nav[NAV_ITEM] += 1.0
            nav[NAV_ITEM_CHANGED] = 1.0
            if int(nav[NAV_ITEM]) >= mission.shape[0]:
                nav[NAV_DONE] = 1.0
        return True
    return False
