"""Navigator: mission progress and flight modes -> position/velocity setpoints.

Like PX4's navigator + flight tasks, reduced to what the paper's missions and
the MAVLink modes need: take off, fly to waypoints (acceptance radius, hold
time, speed), land, loiter, return to launch. Writes the goal of PX4's auto
trajectory (previous/target/next waypoint in NED, speed limits) that
sitl.control.trajectory_smoothing turns into setpoints; a NaN target z hands
the vertical axis to the velocity feed-forward (landing).
"""
from __future__ import annotations

import math

from sitl.jit import njit

from sitl.mission.mission import (ITEM_ACC_RAD, ITEM_CMD, ITEM_D, ITEM_E, ITEM_HOLD, ITEM_N, ITEM_SPEED,
                                  ITEM_YAW, MAV_CMD_NAV_LAND, MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_NAV_TAKEOFF,
                                  MAV_CMD_NAV_WAYPOINT)
from sitl.control.nav_state import MODE_LAND, MODE_LOITER, MODE_MISSION, MODE_RTL, MODE_TAKEOFF
from sitl.control.trajectory_smoothing import GOAL_ACC_RAD, GOAL_ACC_UP, GOAL_CRUISE, GOAL_DN, GOAL_PIN_Z, GOAL_UP

@njit(cache=True, _nrt=False, inline="always")
def set_hold_here(nav, pos):
    """Loiter where the vehicle is (pos: NED, m)."""
    nav.hold_n = pos[0]
    nav.hold_e = pos[1]
    nav.hold_d = pos[2]


@njit(cache=True, _nrt=False, inline="always")
def _goal(wp, n, e, d):
    """Fly to (n, e, d) and stop there: previous, target and next waypoint all the same point."""
    for r in range(3):
        wp[r, 0] = n
        wp[r, 1] = e
        wp[r, 2] = d


@njit(cache=True, _nrt=False, inline="always")
def _takeoff_limits(pos, fp, goal):
    """PX4: below MPC_LAND_ALT1 a take-off climbs at MPC_TKO_SPEED, accelerating over MPC_TKO_RAMP_T."""
    if -pos[2] < fp.land_alt1_m:
        goal[GOAL_UP] = min(fp.tko_speed, fp.vel_max_up)
        if fp.tko_ramp_s > 0.0:
            goal[GOAL_ACC_UP] = min(fp.acc_up, fp.tko_speed / fp.tko_ramp_s)
        goal[GOAL_PIN_Z] = 1.0


@njit(cache=True, _nrt=False, inline="always")
def _land(nav, pos, vel, fp, n, e, wp, vel_ff):
    """Descend over (n, e) (NaN: where the landing started); True once on the ground."""
    if not nav.anchored:
        nav.anchored = True
        nav.anchor_n = pos[0] if math.isnan(n) else n
        nav.anchor_e = pos[1] if math.isnan(e) else e
    _goal(wp, nav.anchor_n, nav.anchor_e, math.nan)
    # PX4: MPC_Z_VEL_MAX_DN above MPC_LAND_ALT1, MPC_LAND_SPEED below MPC_LAND_ALT2, linear between
    # (the trajectory then caps it at MPC_Z_V_AUTO_DN).
    h = -pos[2]
    lo, hi = fp.land_alt2_m, fp.land_alt1_m
    if h <= lo:
        vel_ff[2] = fp.land_speed
    elif h >= hi:
        vel_ff[2] = fp.vel_max_dn
    else:
        vel_ff[2] = fp.land_speed + (h - lo) / (hi - lo) * (fp.vel_max_dn - fp.land_speed)
    return nav.contact and vel[2] > -0.1


@njit(cache=True, _nrt=False, inline="always")
def navigate(nav, pos, vel, mission, fp, dt, wp, vel_ff, goal):
    """Update mission/mode state and write the trajectory's goal for this step.

    wp (3, 3): previous waypoint, target, next waypoint (NED, m; target z NaN: descend at vel_ff[2]);
    vel_ff (3,): feed-forward velocity (NaN: none); goal: sitl.control.trajectory_smoothing GOAL_*.
    Returns True when the vehicle should disarm (a landing has touched down).
    """
    for i in range(3):
        vel_ff[i] = math.nan
    goal[GOAL_CRUISE] = min(fp.cruise_m_s, fp.vel_max_xy)
    goal[GOAL_UP] = fp.vel_auto_up
    goal[GOAL_DN] = fp.vel_auto_dn
    goal[GOAL_ACC_UP] = fp.acc_up
    goal[GOAL_ACC_RAD] = fp.acc_rad_m
    goal[GOAL_PIN_Z] = 0.0
    nav.item_changed = False
    mode = nav.mode
    disarm = False
    if mode == MODE_MISSION and _at_item(nav, mission, MAV_CMD_NAV_RETURN_TO_LAUNCH):
        nav.mode = MODE_RTL  # PX4: a Return item flies the RTL mode; it is reached at touchdown
        nav.rtl_phase = 0
        nav.anchored = False
        mode = MODE_RTL

    if mode == MODE_MISSION:
        idx = nav.mission_item
        n_items = mission.shape[0]
        if idx >= n_items or mission[0, ITEM_CMD] < 0.0:
            nav.done = True
            nav.mode = MODE_LOITER
            mode = MODE_LOITER
        else:
            it = mission[idx]
            cmd = int(it[ITEM_CMD])
            reached = False
            if cmd == MAV_CMD_NAV_TAKEOFF:
                if not nav.anchored:
                    nav.anchor_n = pos[0] if math.isnan(it[ITEM_N]) else it[ITEM_N]
                    nav.anchor_e = pos[1] if math.isnan(it[ITEM_E]) else it[ITEM_E]
                    nav.anchored = True
                _goal(wp, nav.anchor_n, nav.anchor_e, it[ITEM_D])
                _takeoff_limits(pos, fp, goal)
                reached = abs(pos[2] - it[ITEM_D]) < it[ITEM_ACC_RAD]
            elif cmd == MAV_CMD_NAV_LAND:
                reached = _land(nav, pos, vel, fp, it[ITEM_N], it[ITEM_E], wp, vel_ff)
                if reached:
                    disarm = True
            else:  # MAV_CMD_NAV_WAYPOINT
                if not nav.anchored:  # the leg starts at the previous waypoint (or where the vehicle is)
                    nav.anchored = True
                    prev_cmd = int(mission[idx - 1, ITEM_CMD]) if idx > 0 else -1
                    if prev_cmd == MAV_CMD_NAV_WAYPOINT or prev_cmd == MAV_CMD_NAV_TAKEOFF:
                        nav.anchor_n, nav.anchor_e, nav.anchor_d = nav.hold_n, nav.hold_e, nav.hold_d
                    else:
                        nav.anchor_n, nav.anchor_e, nav.anchor_d = pos[0], pos[1], pos[2]
                _goal(wp, it[ITEM_N], it[ITEM_E], it[ITEM_D])
                wp[0, 0], wp[0, 1], wp[0, 2] = nav.anchor_n, nav.anchor_e, nav.anchor_d
                if idx + 1 < n_items and int(mission[idx + 1, ITEM_CMD]) == MAV_CMD_NAV_WAYPOINT:
                    for i in range(3):
                        wp[2, i] = mission[idx + 1, ITEM_N + i]
                # The item's speed is the mission's DO_CHANGE_SPEED, else MPC_XY_CRUISE (filled in by to_array).
                goal[GOAL_CRUISE] = min(it[ITEM_SPEED], fp.vel_max_xy)
                goal[GOAL_ACC_RAD] = it[ITEM_ACC_RAD]
                dn = pos[0] - it[ITEM_N]
                de = pos[1] - it[ITEM_E]
                dd = pos[2] - it[ITEM_D]
                reached = dn * dn + de * de + dd * dd < it[ITEM_ACC_RAD] * it[ITEM_ACC_RAD]
            if not math.isnan(it[ITEM_YAW]):
                nav.yaw_sp_rad = it[ITEM_YAW]
            if reached or nav.hold_t_s > 0.0:
                # Once accepted, an item's hold time runs even if the vehicle drifts out.
                nav.hold_t_s += dt
                if nav.hold_t_s >= it[ITEM_HOLD] + 1e-12 or it[ITEM_HOLD] <= 0.0:
                    nav.reached += 1
                    nav.mission_item = idx + 1
                    nav.hold_t_s = 0.0
                    nav.anchored = False
                    nav.item_changed = True
                    if cmd == MAV_CMD_NAV_WAYPOINT or cmd == MAV_CMD_NAV_TAKEOFF:
                        nav.hold_n = wp[1, 0]
                        nav.hold_e = wp[1, 1]
                        nav.hold_d = wp[1, 2]
                    else:
                        set_hold_here(nav, pos)
                    if idx + 1 >= n_items:
                        nav.done = True
                        nav.mode = MODE_LOITER
            return disarm

    if mode == MODE_TAKEOFF:
        if not nav.anchored:
            nav.anchor_n = pos[0]
            nav.anchor_e = pos[1]
            nav.hold_d = pos[2] - fp.takeoff_alt_m
            nav.anchored = True
        _goal(wp, nav.anchor_n, nav.anchor_e, nav.hold_d)
        _takeoff_limits(pos, fp, goal)
        if abs(pos[2] - nav.hold_d) < 0.5:
            nav.hold_n = nav.anchor_n
            nav.hold_e = nav.anchor_e
            nav.anchored = False
            nav.mode = MODE_LOITER
        return False

    if mode == MODE_LOITER:
        _goal(wp, nav.hold_n, nav.hold_e, nav.hold_d)
        return False

    if mode == MODE_LAND:
        return _land(nav, pos, vel, fp, math.nan, math.nan, wp, vel_ff)

    if mode == MODE_RTL:
        return _rtl(nav, pos, vel, mission, fp, dt, wp, vel_ff)

    # MODE_IDLE: hold where we are
    _goal(wp, pos[0], pos[1], pos[2])
    return False


@njit(cache=True, _nrt=False, inline="always")
def _at_item(nav, mission, command):
    idx = int(nav.mission_item)
    return mission[0, ITEM_CMD] >= 0.0 and idx < mission.shape[0] and int(mission[idx, ITEM_CMD]) == command


@njit(cache=True, _nrt=False, inline="always")
def _rtl(nav, pos, vel, mission, fp, dt, wp, vel_ff):
    """PX4's Return: climb to RTL_RETURN_ALT, fly home, descend to RTL_DESCEND_ALT, wait
    RTL_LAND_DELAY, land (phases 0-4 in nav.rtl_phase). True at touchdown (disarm)."""
    alt = max(fp.rtl_alt_m, -pos[2])
    phase = nav.rtl_phase
    if phase == 0:  # climb to the return altitude over the current position
        if not nav.anchored:
            nav.anchor_n = pos[0]
            nav.anchor_e = pos[1]
            nav.hold_d = -alt
            nav.anchored = True
        _goal(wp, nav.anchor_n, nav.anchor_e, nav.hold_d)
        if abs(pos[2] - nav.hold_d) < 1.0:
            nav.rtl_phase = 1
    elif phase == 1:  # return over home
        _goal(wp, 0.0, 0.0, nav.hold_d)
        wp[0, 0], wp[0, 1] = nav.anchor_n, nav.anchor_e  # the leg from over the RTL start
        if pos[0] * pos[0] + pos[1] * pos[1] < 1.0:
            nav.rtl_phase = 2
            nav.hold_d = max(nav.hold_d, -fp.rtl_descend_alt_m)
    elif phase <= 3:  # descend over home, then wait RTL_LAND_DELAY (< 0: for ever)
        _goal(wp, 0.0, 0.0, nav.hold_d)
        if phase == 2 and abs(pos[2] - nav.hold_d) < 1.0:
            nav.rtl_phase = 3
            nav.hold_t_s = 0.0
        elif phase == 3:
            nav.hold_t_s += dt
            if fp.rtl_land_delay_s >= 0.0 and nav.hold_t_s >= fp.rtl_land_delay_s:
                nav.rtl_phase = 4
                nav.hold_t_s = 0.0
                nav.anchored = False  # let the landing latch home as its anchor
    elif _land(nav, pos, vel, fp, 0.0, 0.0, wp, vel_ff):
        if _at_item(nav, mission, MAV_CMD_NAV_RETURN_TO_LAUNCH):  # the mission's Return item is done
            nav.reached += 1
            nav.mission_item += 1
            nav.item_changed = True
            if int(nav.mission_item) >= mission.shape[0]:
                nav.done = True
        return True
    return False
