"""The simulation step loop: one compiled function that every caller runs.

Data flows one way each control step (dt = SIM_DT, 8 ms by default), one named step each:
flight stack (navigator -> position/velocity control -> attitude control -> rate control ->
allocation) -> wind -> rotor wrench (motors' rotor speeds -> rotor aerodynamics) -> rigid body
(RK4) and motors -> ground contact and crash -> stall -> record row. ``sitl.simulate``, the
MAVLink SITL and the tuner's in-process backend all call :func:`run_steps`; there is no other copy.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from sitl.aero.surrogate import surrogate_loads_batch_into
from sitl.aero.surrogate_network import surrogate_batch_work
from sitl.control.allocation import allocate
from sitl.control.attitude_control import attitude_control
from sitl.control.nav_state import (CRASH_IMPACT, CRASH_NAN, CRASH_TILT, END_COMPLETE, END_CRASH, END_NONE,
                                    END_STALLED, MODE_IDLE, MODE_MISSION)
from sitl.control.navigator import navigate
from sitl.control.position_control import position_control, thrust_to_attitude, velocity_control
from sitl.control.rate_control import rate_control
from sitl.frames import quat_to_dcm, quat_to_euler
from sitl.vehicle.dynamics import rk4_step
from sitl.vehicle.motors import motor_lag, rotor_speed_command
from sitl.units import rad_s_to_rpm
from sitl.wind.dryden_filter import dryden_step
from sitl.wind.dryden_parameters import mean_wind_m_s
from sitl.wind.rotor_gust import rotor_turbulence_thrust_N

_STILL_RADIUS_M = 0.1  # "has not moved": stays within this radius


class StepScratch(NamedTuple):
    """Per-step values handed from one step to the next inside run_steps (allocated once per call)."""

    vel_ff: np.ndarray  # (3,) navigator velocity feed-forward, NED m/s
    limits: np.ndarray  # (3,) speed limits xy, up, down, m/s
    wind_mean: np.ndarray  # (3,) mean wind, NED m/s
    turb: np.ndarray  # (3,) turbulence, NED m/s
    rbody: np.ndarray  # (3, 3) body -> NED rotation
    v_axial: np.ndarray  # (4,) rotor axial inflow, m/s (climb positive)
    rpm: np.ndarray  # (4,) rotor speeds, rpm
    thrust: np.ndarray  # (4,) rotor thrust, N
    torque: np.ndarray  # (4,) rotor torque, N m
    power: np.ndarray  # (4,) rotor power, W
    moment: np.ndarray  # (3,) body moments, N m
    h_rotor: np.ndarray  # (3,) rotor angular momentum, body, kg m^2/s
    aero_work: tuple  # surrogate_batch_work()


@njit(cache=True, inline="always")
def _reset_controllers(st):
    for i in range(3):
        st.vel_int[i] = 0.0
        st.rate_int[i] = 0.0


@njit(cache=True, inline="always")
def _level_on_ground(st):
    """Ground contact: stop, keep only the heading (landing gear holds the vehicle level)."""
    q = st.quat
    yaw = math.atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]))
    st.pos[2] = 0.0
    for i in range(3):
        st.vel[i] = 0.0
    q[0] = math.cos(0.5 * yaw)
    q[1] = 0.0
    q[2] = 0.0
    q[3] = math.sin(0.5 * yaw)
    for i in range(3):
        st.rate[i] = 0.0


@njit(cache=True, inline="always")
def _derivative_filters(st, fp, dt):
    """Numerical derivatives for the D terms, low-pass filtered (PX4 filters them too)."""
    for i in range(3):
        a = (st.vel[i] - st.vel_prev[i]) / dt
        st.vel_dot[i] += fp.veld_alpha * (a - st.vel_dot[i])
        st.vel_prev[i] = st.vel[i]
        w = (st.rate[i] - st.rate_prev[i]) / dt
        st.ang_acc[i] += fp.dgyro_alpha * (w - st.ang_acc[i])
        st.rate_prev[i] = st.rate[i]


@njit(cache=True, inline="always")
def flight_stack(st, fp, mission, dt, armed, contact, w):
    """Navigator -> position/velocity -> attitude -> rate control -> allocation: st.u and st.setpoint."""
    nav, sp = st.nav, st.setpoint
    disarm = navigate(nav, st.pos, st.vel, mission, fp, dt, sp.pos_ned_m, w.vel_ff, w.limits)
    if nav.item_changed:
        nav.still_t_s = 0.0
    sp.yaw_rad = nav.yaw_sp_rad
    _derivative_filters(st, fp, dt)
    if armed and nav.mode != MODE_IDLE:
        if contact:
            _reset_controllers(st)
        position_control(sp.pos_ned_m, w.vel_ff, st.pos, fp.pos_p, w.limits[0], w.limits[1], w.limits[2],
                         sp.vel_ned_m_s)
        velocity_control(sp.vel_ned_m_s, st.vel, st.vel_dot, st.vel_int, fp.vel_p, fp.vel_i, fp.vel_d,
                         fp.hover_thrust, fp.thr_min, fp.thr_max, fp.thr_xy_margin, fp.tilt_max_rad,
                         fp.g_m_s2, fp.vel_int_lim_xy, dt, sp.acc_ned_m_s2, sp.thrust_ned)
        sp.collective = thrust_to_attitude(sp.thrust_ned, sp.yaw_rad, sp.q_wxyz)
        attitude_control(st.quat, sp.q_wxyz, fp.att_p, fp.yaw_weight, fp.rate_max, sp.rate_body_rad_s)
        rate_control(st.rate, sp.rate_body_rad_s, st.ang_acc, fp.rate_p, fp.rate_i, fp.rate_d, fp.rate_ff,
                     fp.rate_int_lim, st.rate_int, st.sat_pos, st.sat_neg, dt, contact, sp.torque_norm)
        allocate(sp.torque_norm, sp.collective, fp.mix, st.u, st.sat_pos, st.sat_neg)
    else:
        sp.collective = 0.0
        _reset_controllers(st)
        for i in range(3):
            sp.vel_ned_m_s[i] = 0.0
            sp.acc_ned_m_s2[i] = 0.0
            sp.thrust_ned[i] = 0.0
            sp.rate_body_rad_s[i] = 0.0
            sp.torque_norm[i] = 0.0
        sp.q_wxyz[:] = st.quat
        for i in range(4):
            st.u[i] = 0.0
    if disarm:
        nav.armed = False


@njit(cache=True, inline="always")
def wind(st, fp, noise_k, dt, wind_dir_n, wind_dir_e, w):
    """Air velocity (NED) at the vehicle: mean wind from the log profile plus Dryden turbulence."""
    alt = max(-st.pos[2], 0.0)
    if fp.wind_on:
        wm = mean_wind_m_s(alt, fp.turb_w20_m_s)
        w.wind_mean[0] = wm * wind_dir_n
        w.wind_mean[1] = wm * wind_dir_e
        v = st.vel
        airspeed = math.sqrt((v[0] - w.wind_mean[0]) ** 2 + (v[1] - w.wind_mean[1]) ** 2 + v[2] ** 2)
        tu, tv, tw_up = dryden_step(st.wind_filter, noise_k, alt, fp.turb_w20_m_s, airspeed, dt, fp.turb_hdbk)
        w.turb[0] = tu
        w.turb[1] = tv
        w.turb[2] = -tw_up
    for i in range(3):
        st.wind_ned[i] = w.wind_mean[i] + w.turb[i]


@njit(cache=True, inline="always")
def rotor_wrench(st, fp, surrogate, w):
    """Rotor loads (surrogate) at the current rotor speeds -> total thrust (N), moments, rotor momentum.

    Returns (total thrust N, total power W); per-rotor loads in w.thrust/torque/power, w.moment, w.h_rotor.
    """
    rbody = w.rbody
    quat_to_dcm(st.quat, rbody)
    # Vehicle velocity relative to the mean wind, and the turbulence, in body axes (R^T v).
    v, wm, turb = st.vel, w.wind_mean, w.turb
    vr0, vr1, vr2 = v[0] - wm[0], v[1] - wm[1], v[2] - wm[2]
    vb2 = rbody[0, 2] * vr0 + rbody[1, 2] * vr1 + rbody[2, 2] * vr2
    gb0 = rbody[0, 0] * turb[0] + rbody[1, 0] * turb[1] + rbody[2, 0] * turb[2]
    gb1 = rbody[0, 1] * turb[0] + rbody[1, 1] * turb[1] + rbody[2, 1] * turb[2]
    gb2 = rbody[0, 2] * turb[0] + rbody[1, 2] * turb[1] + rbody[2, 2] * turb[2]
    p_, q_ = st.rate[0], st.rate[1]
    thrust_total = 0.0
    power = 0.0
    moment = w.moment
    moment[0] = 0.0
    moment[1] = 0.0
    moment[2] = 0.0
    hz = 0.0
    for i in range(4):
        rx, ry = fp.rotor_pos_m[i, 0], fp.rotor_pos_m[i, 1]
        # Axial inflow (climb positive): hub velocity along -z body, including omega x r.
        w.v_axial[i] = -(vb2 + p_ * ry - q_ * rx)
        w.rpm[i] = rad_s_to_rpm(st.omega_rotor[i])
    # The four rotors in one call (one pass of the batch evaluation, not four calls).
    surrogate_loads_batch_into(surrogate, w.rpm, w.v_axial, w.thrust, w.torque, w.power, w.aero_work)
    for i in range(4):
        om = st.omega_rotor[i]
        rx, ry = fp.rotor_pos_m[i, 0], fp.rotor_pos_m[i, 1]
        t_i, q_i, p_i = w.thrust[i], w.torque[i], w.power[i]
        if fp.wind_on:
            # Paper eq. (dryden_int) / T_turb: per-rotor thrust increment from the gust.
            t_i += rotor_turbulence_thrust_N(gb0, gb1, -gb2, om, fp.rotor_root_m, fp.rotor_tip_m,
                                             fp.rho_kg_m3, fp.rotor_blades, fp.rotor_mean_chord_m)
        w.thrust[i] = t_i
        thrust_total += t_i
        power += p_i
        moment[0] += -ry * t_i
        moment[1] += rx * t_i
        moment[2] += fp.rotor_spin[i] * q_i
        # Spin vector: CCW seen from above points up, i.e. -z body.
        hz += -fp.rotor_spin[i] * fp.rotor_inertia_kg_m2 * om
    w.h_rotor[0] = 0.0
    w.h_rotor[1] = 0.0
    w.h_rotor[2] = hz
    return thrust_total, power


@njit(cache=True, inline="always")
def rigid_body_and_motors(st, fp, bp, dt, thrust_total, w):
    """Rigid body (RK4) under the rotor wrench, then the motors' exact first-order lag; the clock."""
    rk4_step(st.x, dt, thrust_total, w.moment, w.h_rotor, st.wind_ned, bp, st.work)
    for i in range(4):
        st.omega_rotor[i] = motor_lag(st.omega_rotor[i], rotor_speed_command(st.u[i], fp.omega_max_rad_s),
                                      dt, fp.motor_tau_s)
    st.nav.time_s += dt
    st.nav.steps += 1


@njit(cache=True, inline="always")
def ground_and_crash(st, fp):
    """Ground contact (the vehicle rests level), crash detection and the end of a flight."""
    nav = st.nav
    finite = True
    for i in range(st.x.shape[0]):
        if not math.isfinite(st.x[i]):
            finite = False
    if not finite:
        nav.crash = CRASH_NAN
    elif st.pos[2] >= 0.0:
        if st.vel[2] > fp.crash_vz_m_s:
            nav.crash = CRASH_IMPACT
        _level_on_ground(st)
        nav.contact = True
    else:
        nav.contact = False
        q = st.quat
        if 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]) < fp.crash_cos_tilt:
            nav.crash = CRASH_TILT
    if nav.crash != 0:
        nav.end = END_CRASH
        nav.armed = False
    elif nav.done and nav.end == END_NONE:
        nav.end = END_COMPLETE


@njit(cache=True, inline="always")
def stall(st, fp, dt, armed):
    """The vehicle has not moved for stall_timeout_s while it still has somewhere to go: the flight ends."""
    nav, pos = st.nav, st.pos
    dn = pos[0] - nav.still_n
    de = pos[1] - nav.still_e
    dd = pos[2] - nav.still_d
    if dn * dn + de * de + dd * dd > _STILL_RADIUS_M * _STILL_RADIUS_M:
        nav.still_n = pos[0]
        nav.still_e = pos[1]
        nav.still_d = pos[2]
        nav.still_t_s = 0.0
    elif armed and nav.mode == MODE_MISSION and not nav.done and nav.hold_t_s == 0.0:
        nav.still_t_s += dt
        if nav.still_t_s >= fp.stall_timeout_s and nav.end == END_NONE:
            nav.end = END_STALLED


@njit(cache=True, inline="always")
def write_row(rec, r, st, w, thrust_total, power):
    """Record row r: state, setpoints, rotor loads, wind."""
    sp = st.setpoint
    rec.t_s[r] = st.nav.time_s
    for i in range(3):
        rec.position_ned_m[r, i] = st.pos[i]
        rec.velocity_ned_m_s[r, i] = st.vel[i]
        rec.rates_body_rad_s[r, i] = st.rate[i]
        rec.position_sp_ned_m[r, i] = sp.pos_ned_m[i]
        rec.velocity_sp_ned_m_s[r, i] = sp.vel_ned_m_s[i]
        rec.acceleration_sp_ned_m_s2[r, i] = sp.acc_ned_m_s2[i]
        rec.thrust_sp_ned[r, i] = sp.thrust_ned[i]
        rec.rates_sp_body_rad_s[r, i] = sp.rate_body_rad_s[i]
        rec.torque_sp_norm[r, i] = sp.torque_norm[i]
        rec.wind_ned_m_s[r, i] = st.wind_ned[i]
    for i in range(4):
        rec.quaternion_wxyz[r, i] = st.quat[i]
        rec.attitude_sp_wxyz[r, i] = sp.q_wxyz[i]
        rec.motor_cmd_norm[r, i] = st.u[i]
        rec.rotor_rpm[r, i] = w.rpm[i]
        rec.rotor_thrust_N[r, i] = w.thrust[i]
        rec.rotor_torque_Nm[r, i] = w.torque[i]
    ro, pi_, ya = quat_to_euler(st.quat)
    rec.euler_rad[r, 0] = ro
    rec.euler_rad[r, 1] = pi_
    rec.euler_rad[r, 2] = ya
    ro, pi_, ya = quat_to_euler(sp.q_wxyz)
    rec.euler_sp_rad[r, 0] = ro
    rec.euler_sp_rad[r, 1] = pi_
    rec.euler_sp_rad[r, 2] = ya
    rec.thrust_sp_norm[r] = sp.collective
    rec.thrust_total_N[r] = thrust_total
    rec.power_W[r] = power
    rec.mission_item[r] = st.nav.item
    rec.landed[r] = st.nav.contact


@njit(cache=True)
def run_steps(n_steps, st, fp, bp, mission, surrogate, noise, rec, row0):
    """Advance the simulation by up to n_steps control steps, writing record rows from row0.

    noise: (n_steps, 3) standard normals for the turbulence of these steps.
    Returns the number of steps taken (fewer when the flight ends and
    nav.stop_on_end is set: mission complete, crash or stall).
    """
    nav = st.nav
    dt = fp.dt_s
    w = StepScratch(np.empty(3), np.empty(3), np.zeros(3), np.zeros(3), np.empty((3, 3)), np.empty(4), np.empty(4),
                    np.empty(4), np.empty(4), np.empty(4), np.empty(3), np.empty(3), surrogate_batch_work())
    wind_dir_n = -math.cos(fp.wind_from_rad)
    wind_dir_e = -math.sin(fp.wind_from_rad)
    steps = 0
    for k in range(n_steps):
        if nav.stop_on_end and nav.end != END_NONE:
            break
        armed = nav.armed
        contact = nav.contact
        flight_stack(st, fp, mission, dt, armed, contact, w)
        wind(st, fp, noise[k], dt, wind_dir_n, wind_dir_e, w)
        thrust_total, power = rotor_wrench(st, fp, surrogate, w)
        rigid_body_and_motors(st, fp, bp, dt, thrust_total, w)
        ground_and_crash(st, fp)
        stall(st, fp, dt, armed)
        write_row(rec, row0 + k, st, w, thrust_total, power)
        steps += 1
    return steps
