"""The simulation step loop: one compiled function that every caller runs.

Data flows one way each control step (dt = SIM_DT, 8 ms by default):
navigator -> position/velocity control -> attitude control -> rate control ->
allocation -> motors -> wind -> rotor aerodynamics -> rigid-body RK4 -> ground
contact and crash checks -> record row. ``sitl.simulate``, the MAVLink SITL and
the tuner's in-process backend all call :func:`run_steps`; there is no other copy.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sitl.aero.surrogate import surrogate_batch_work, surrogate_loads_batch_into
from sitl.control.allocation import allocate
from sitl.control.attitude_control import attitude_control
from sitl.control.navigator import navigate, set_hold_here
from sitl.control.position_control import position_control, thrust_to_attitude, velocity_control
from sitl.control.rate_control import rate_control
from sitl.frames import quat_to_dcm, quat_to_euler
from sitl.sim.state import (CRASH_IMPACT, CRASH_NAN, CRASH_TILT, END_COMPLETE, END_CRASH, END_STALLED,
                            MODE_IDLE, MODE_MISSION, NAV_ARMED, NAV_CONTACT, NAV_CRASH, NAV_DONE, NAV_END, NAV_HOLD_T, NAV_ITEM,
                            NAV_ITEM_CHANGED, NAV_MODE, NAV_STEPS, NAV_STILL_D, NAV_STILL_E, NAV_STILL_N,
                            NAV_STILL_T, NAV_STOP_ON_END, NAV_TIME, NAV_YAW_SP, SP_COLLECTIVE, SP_YAW)
from sitl.vehicle.dynamics import rk4_step
from sitl.vehicle.motors import RPM_PER_RAD_S, motor_lag, rotor_speed_command
from sitl.wind.dryden_filter import dryden_step
from sitl.wind.dryden_parameters import mean_wind_m_s
from sitl.wind.rotor_gust import rotor_turbulence_thrust_N

_STILL_RADIUS_M = 0.1  # "has not moved": stays within this radius


@njit(cache=True)
def _reset_controllers(st):
    for i in range(3):
        st.vel_int[i] = 0.0
        st.rate_int[i] = 0.0


@njit(cache=True)
def _level_on_ground(x):
    """Ground contact: stop, keep only the heading (landing gear holds the vehicle level)."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    x[2] = 0.0
    for i in range(3, 6):
        x[i] = 0.0
    x[6] = math.cos(0.5 * yaw)
    x[7] = 0.0
    x[8] = 0.0
    x[9] = math.sin(0.5 * yaw)
    for i in range(10, 13):
        x[i] = 0.0


@njit(cache=True)
def run_steps(n_steps, st, fp, bp, mission, surrogate, noise, rec, row0):
    """Advance the simulation by up to n_steps control steps, writing record rows from row0.

    noise: (n_steps, 3) standard normals for the turbulence of these steps.
    Returns the number of steps taken (fewer when the flight ends and
    nav[NAV_STOP_ON_END] is set: mission complete, crash or stall).
    """
    x = st.x
    nav = st.nav
    sp = st.sp
    dt = fp.dt_s
    pos_sp = np.empty(3)
    vel_ff = np.empty(3)
    limits = np.empty(3)
    vel_sp = np.empty(3)
    acc_sp = np.empty(3)
    thr_sp = np.empty(3)
    q_sp = np.empty(4)
    rate_sp = np.empty(3)
    torque_sp = np.zeros(3)
    moment = np.empty(3)
    h_rotor = np.empty(3)
    thrust_i = np.empty(4)
    torque_i = np.empty(4)
    rpm_i = np.empty(4)
    power_i = np.empty(4)
    rbody = np.empty((3, 3))
    turb = np.zeros(3)
    aero_work = surrogate_batch_work()
    v_axial_i = np.empty(4)
    wind_mean = np.zeros(3)
    wind_dir_n = -math.cos(fp.wind_from_rad)
    wind_dir_e = -math.sin(fp.wind_from_rad)

    steps = 0
    for k in range(n_steps):
        if nav[NAV_STOP_ON_END] != 0.0 and nav[NAV_END] != 0.0:
            break
        armed = nav[NAV_ARMED] != 0.0
        contact = nav[NAV_CONTACT] != 0.0
        q = x[6:10]

        # --- navigator -> setpoints
        disarm = navigate(nav, x, mission, fp, dt, pos_sp, vel_ff, limits)
        if nav[NAV_ITEM_CHANGED] != 0.0:
            nav[NAV_STILL_T] = 0.0
        yaw_sp = nav[NAV_YAW_SP]

        # --- numerical derivatives for the D terms (PX4 filters them too)
        for i in range(3):
            a = (x[3 + i] - st.vel_prev[i]) / dt
            st.vel_dot[i] += fp.veld_alpha * (a - st.vel_dot[i])
            st.vel_prev[i] = x[3 + i]
            w = (x[10 + i] - st.rate_prev[i]) / dt
            st.ang_acc[i] += fp.dgyro_alpha * (w - st.ang_acc[i])
            st.rate_prev[i] = x[10 + i]

        if armed and int(nav[NAV_MODE]) != MODE_IDLE:
            if contact:
                _reset_controllers(st)
            position_control(pos_sp, vel_ff, x[0:3], fp.pos_p, limits[0], limits[1], limits[2], vel_sp)
            velocity_control(vel_sp, x[3:6], st.vel_dot, st.vel_int, fp.vel_p, fp.vel_i, fp.vel_d,
                             fp.hover_thrust, fp.thr_min, fp.thr_max, fp.thr_xy_margin, fp.tilt_max_rad,
                             fp.g_m_s2, fp.vel_int_lim_xy, dt, acc_sp, thr_sp)
            collective = thrust_to_attitude(thr_sp, yaw_sp, q_sp)
            attitude_control(q, q_sp, fp.att_p, fp.yaw_weight, fp.rate_max, rate_sp)
            rate_control(x[10:13], rate_sp, st.ang_acc, fp.rate_p, fp.rate_i, fp.rate_d, fp.rate_ff,
                         fp.rate_int_lim, st.rate_int, st.sat_pos, st.sat_neg, dt, contact, torque_sp)
            allocate(torque_sp, collective, fp.mix, st.u, st.sat_pos, st.sat_neg)
        else:
            collective = 0.0
            _reset_controllers(st)
            for i in range(3):
                vel_sp[i] = 0.0
                acc_sp[i] = 0.0
                thr_sp[i] = 0.0
                rate_sp[i] = 0.0
                torque_sp[i] = 0.0
            q_sp[:] = q
            for i in range(4):
                st.u[i] = 0.0
        if disarm:
            nav[NAV_ARMED] = 0.0

        # --- wind (NED): mean wind from the log profile plus Dryden turbulence
        alt = max(-x[2], 0.0)
        if fp.wind_on:
            wm = mean_wind_m_s(alt, fp.turb_w20_m_s)
            wind_mean[0] = wm * wind_dir_n
            wind_mean[1] = wm * wind_dir_e
            airspeed = math.sqrt((x[3] - wind_mean[0]) ** 2 + (x[4] - wind_mean[1]) ** 2 + x[5] ** 2)
            tu, tv, tw_up = dryden_step(st.wind_filter, noise[k], alt, fp.turb_w20_m_s, airspeed, dt, fp.turb_hdbk)
            turb[0] = tu
            turb[1] = tv
            turb[2] = -tw_up
        for i in range(3):
            st.wind_ned[i] = wind_mean[i] + turb[i]

        # --- rotor aerodynamics (surrogate) with the current rotor speeds
        quat_to_dcm(x[6:10], rbody)
        # Vehicle velocity relative to the mean wind, and the turbulence, in body axes (R^T v).
        vr0, vr1, vr2 = x[3] - wind_mean[0], x[4] - wind_mean[1], x[5] - wind_mean[2]
        vb0 = rbody[0, 0] * vr0 + rbody[1, 0] * vr1 + rbody[2, 0] * vr2
        vb1 = rbody[0, 1] * vr0 + rbody[1, 1] * vr1 + rbody[2, 1] * vr2
        vb2 = rbody[0, 2] * vr0 + rbody[1, 2] * vr1 + rbody[2, 2] * vr2
        gb0 = rbody[0, 0] * turb[0] + rbody[1, 0] * turb[1] + rbody[2, 0] * turb[2]
        gb1 = rbody[0, 1] * turb[0] + rbody[1, 1] * turb[1] + rbody[2, 1] * turb[2]
        gb2 = rbody[0, 2] * turb[0] + rbody[1, 2] * turb[1] + rbody[2, 2] * turb[2]
        p_, q_, r_ = x[10], x[11], x[12]
        thrust_total = 0.0
        power = 0.0
        moment[0] = 0.0
        moment[1] = 0.0
        moment[2] = 0.0
        hz = 0.0
        for i in range(4):
            rx, ry = fp.rotor_pos_m[i, 0], fp.rotor_pos_m[i, 1]
            # Axial inflow (climb positive): hub velocity along -z body, including omega x r.
            v_axial_i[i] = -(vb2 + p_ * ry - q_ * rx)
            rpm_i[i] = st.omega_rotor[i] * RPM_PER_RAD_S
        # The four rotors in one call (one pass of the batch evaluation, not four calls).
        surrogate_loads_batch_into(surrogate, rpm_i, v_axial_i, thrust_i, torque_i, power_i, aero_work)
        for i in range(4):
            om = st.omega_rotor[i]
            rx, ry = fp.rotor_pos_m[i, 0], fp.rotor_pos_m[i, 1]
            t_i, q_i, p_i = thrust_i[i], torque_i[i], power_i[i]
            if fp.wind_on:
                # Paper eq. (dryden_int) / T_turb: per-rotor thrust increment from the gust.
                t_i += rotor_turbulence_thrust_N(gb0, gb1, -gb2, om, fp.rotor_root_m, fp.rotor_tip_m,
                                                 fp.rho_kg_m3, fp.rotor_blades, fp.rotor_mean_chord_m)
            thrust_i[i] = t_i
            thrust_total += t_i
            power += p_i
            moment[0] += -ry * t_i
            moment[1] += rx * t_i
            moment[2] += fp.rotor_spin[i] * q_i
            # Spin vector: CCW seen from above points up, i.e. -z body.
            hz += -fp.rotor_spin[i] * fp.rotor_inertia_kg_m2 * om
        h_rotor[0] = 0.0
        h_rotor[1] = 0.0
        h_rotor[2] = hz

        # --- rigid body (RK4) and motors (exact first-order lag)
        rk4_step(x, dt, thrust_total, moment, h_rotor, st.wind_ned, bp, st.work)
        for i in range(4):
            st.omega_rotor[i] = motor_lag(st.omega_rotor[i], rotor_speed_command(st.u[i], fp.omega_max_rad_s),
                                          dt, fp.motor_tau_s)
        nav[NAV_TIME] += dt
        nav[NAV_STEPS] += 1.0

        # --- ground contact and crash detection
        finite = True
        for i in range(13):
            if not math.isfinite(x[i]):
                finite = False
        if not finite:
            nav[NAV_CRASH] = CRASH_NAN
        elif x[2] >= 0.0:
            if x[5] > fp.crash_vz_m_s:
                nav[NAV_CRASH] = CRASH_IMPACT
            _level_on_ground(x)
            nav[NAV_CONTACT] = 1.0
        else:
            nav[NAV_CONTACT] = 0.0
            if 1.0 - 2.0 * (x[7] * x[7] + x[8] * x[8]) < fp.crash_cos_tilt:
                nav[NAV_CRASH] = CRASH_TILT
        if nav[NAV_CRASH] != 0.0:
            nav[NAV_END] = END_CRASH
            nav[NAV_ARMED] = 0.0
        elif nav[NAV_DONE] != 0.0 and nav[NAV_END] == 0.0:
            nav[NAV_END] = END_COMPLETE

        # --- stall: the vehicle has not moved for stall_timeout_s while it still has somewhere to go
        dn = x[0] - nav[NAV_STILL_N]
        de = x[1] - nav[NAV_STILL_E]
        dd = x[2] - nav[NAV_STILL_D]
        if dn * dn + de * de + dd * dd > _STILL_RADIUS_M * _STILL_RADIUS_M:
            nav[NAV_STILL_N] = x[0]
            nav[NAV_STILL_E] = x[1]
            nav[NAV_STILL_D] = x[2]
            nav[NAV_STILL_T] = 0.0
        elif armed and int(nav[NAV_MODE]) == MODE_MISSION and nav[NAV_DONE] == 0.0 and nav[NAV_HOLD_T] == 0.0:
            nav[NAV_STILL_T] += dt
            if nav[NAV_STILL_T] >= fp.stall_timeout_s and nav[NAV_END] == 0.0:
                nav[NAV_END] = END_STALLED

        # --- record row
        r = row0 + k
        rec.t_s[r] = nav[NAV_TIME]
        for i in range(3):
            rec.position_ned_m[r, i] = x[i]
            rec.velocity_ned_m_s[r, i] = x[3 + i]
            rec.rates_body_rad_s[r, i] = x[10 + i]
            rec.position_sp_ned_m[r, i] = pos_sp[i]
            rec.velocity_sp_ned_m_s[r, i] = vel_sp[i]
            rec.acceleration_sp_ned_m_s2[r, i] = acc_sp[i]
            rec.thrust_sp_ned[r, i] = thr_sp[i]
            rec.rates_sp_body_rad_s[r, i] = rate_sp[i]
            rec.torque_sp_norm[r, i] = torque_sp[i]
            rec.wind_ned_m_s[r, i] = st.wind_ned[i]
        for i in range(4):
            rec.quaternion_wxyz[r, i] = x[6 + i]
            rec.attitude_sp_wxyz[r, i] = q_sp[i]
            rec.motor_cmd_norm[r, i] = st.u[i]
            rec.rotor_rpm[r, i] = rpm_i[i]
            rec.rotor_thrust_N[r, i] = thrust_i[i]
            rec.rotor_torque_Nm[r, i] = torque_i[i]
        ro, pi_, ya = quat_to_euler(x[6:10])
        rec.euler_rad[r, 0] = ro
        rec.euler_rad[r, 1] = pi_
        rec.euler_rad[r, 2] = ya
        ro, pi_, ya = quat_to_euler(q_sp)
        rec.euler_sp_rad[r, 0] = ro
        rec.euler_sp_rad[r, 1] = pi_
        rec.euler_sp_rad[r, 2] = ya
        rec.thrust_sp_norm[r] = collective
        rec.thrust_total_N[r] = thrust_total
        rec.power_W[r] = power
        rec.mission_item[r] = nav[NAV_ITEM]
        rec.landed[r] = nav[NAV_CONTACT]
        sp[0:3] = pos_sp
        sp[3:6] = vel_sp
        sp[6:9] = acc_sp
        sp[9:12] = thr_sp
        sp[12:16] = q_sp
        sp[16:19] = rate_sp
        sp[19:22] = torque_sp
        sp[SP_COLLECTIVE] = collective
        sp[SP_YAW] = yaw_sp
        steps += 1
    return steps
