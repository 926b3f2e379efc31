"""The simulation step loop: one compiled function that every caller runs.

Data flows one way each physics step: navigator -> jerk-limited trajectory -> position/velocity
control -> IMU and PX4's gyro filter chain -> attitude control -> rate control -> allocation ->
motors -> wind -> rotor aerodynamics -> rigid-body RK4 -> ground contact and crash checks. A control
step (dt = SIM_DT, 8 ms by default) is SIM_SUBSTEPS physics steps and writes one record row.
The loops run at PX4's rates, each every ``*_div`` physics steps: the rate and attitude loops at the
gyro's publication rate (IMU_GYRO_RATEMAX), the navigator and position/velocity loops at SIM_MPC_RATE
(mc_pos_control's 50 Hz); a slower loop's setpoints are held between its runs. The turbulence is
drawn, and the rotor surrogate evaluated, once per control step (between, the rotor loads scale with
the rotor speed: at 400-Hz physics the composite mission's energy moves by 1e-5, its track by 2 mm). With one physics step per control step and every loop at it (the
paper preset), the step is the single-rate loop this was before, operation for operation.
``sitl.simulate``, the MAVLink SITL and the tuner's in-process backend all call :func:`run_steps`;
there is no other copy.

The steps stay in one loop body, marked by section comments: moved into functions of their own
(inlined or not) each costs numba array hand-over work per step, measured
+8 % per flight for ground/crash and stall alone (issue 9 report), so the loop keeps them inline.

The loop and every function it calls are compiled without numba's reference counting (``_nrt=False``):
the atomic increments and decrements numba emits for arrays handed between functions, and the
small arrays the controllers allocated, were half of the step time (perf: NRT_incref/NRT_decref
50 % of the samples; 4.7 -> 1.9 us/step). So nothing on the step path allocates: scratch comes
from :class:`sitl.sim.state.StepScratch`, once per vehicle, and small results are tuples. Each function says
``_nrt=False`` itself, rather than inheriting it from this loop, so the machine code does not
depend on which caller compiled a function first.

The step's callees with the loop's own compile options (the controllers, allocation, navigator,
motors, wind, frames, rigid body) are ``inline="always"``: a call that is not inlined passes each
array as ~7 words and each NamedTuple field by field on the stack (pushes were 41 % of this loop's
own samples and 39 % of rk4_step's, perf). Inlined, the composite mission flies in 34-36 ms
instead of 44-46 (interleaved runs), with the same bits. Numba inlines at its own IR level,
compiling the callee with the caller's options, so callees with other options stay calls: the
trajectory smoother (numpy's error model) and the rotor surrogate (FMA contraction) would fly
different numbers inlined.
"""
from __future__ import annotations

import math

from sitl.jit import njit

from sitl.aero.surrogate import surrogate_loads_batch_into
from sitl.control.allocation import allocate
from sitl.control.attitude_control import attitude_control
from sitl.control.gyro_filters import gyro_chain_step
from sitl.control.navigator import navigate
from sitl.control.position_control import position_control, thrust_to_attitude, velocity_control
from sitl.control.rate_control import rate_control
from sitl.control.thrust_model import thrust_model_signal
from sitl.control.trajectory_smoothing import limit_yaw_rate, reset_trajectory, smooth_setpoints
from sitl.control.nav_state import (CRASH_IMPACT, CRASH_NAN, CRASH_NONE, CRASH_TILT, END_COMPLETE, END_CRASH, END_NONE,
                                    END_STALLED, MODE_IDLE, MODE_MISSION)
from sitl.frames import quat_to_dcm, quat_to_euler, quat_to_yaw
from sitl.units import rad_s_to_rpm
from sitl.vehicle.dynamics import STATE_SIZE, rk4_step
from sitl.vehicle.electrics import battery_current, battery_open_circuit_V, electric_motor_update_held
from sitl.vehicle.imu import accel_sample, advance_rotor_phases, gyro_sample
from sitl.vehicle.motors import motor_lag_decay, motor_lag_up_down_held, rotor_speed_command
from sitl.wind.dryden_filter import dryden_step
from sitl.wind.dryden_parameters import mean_wind_m_s
from sitl.wind.rotor_gust import rotor_turbulence_thrust_N

_STILL_RADIUS_M = 0.1  # "has not moved": stays within this radius


@njit(cache=True, _nrt=False, inline="always")
def _reset_controllers(st):
    for i in range(3):
        st.vel_int[i] = 0.0
        st.rate_ctl.integral[i] = 0.0


@njit(cache=True, _nrt=False, inline="always")
def _level_on_ground(pos, vel, quat, rate):
    """Ground contact: stop, keep only the heading (landing gear holds the vehicle level)."""
    yaw = quat_to_yaw(quat)
    pos[2] = 0.0
    for i in range(3):
        vel[i] = 0.0
    quat[0] = math.cos(0.5 * yaw)
    quat[1] = 0.0
    quat[2] = 0.0
    quat[3] = math.sin(0.5 * yaw)
    for i in range(3):
        rate[i] = 0.0


@njit(cache=True, _nrt=False, inline="always")
def _hold_rotor_coefficients(omega, thrust, torque, power, hold):
    """The surrogate's loads as coefficients of the rotor speed: T/w^2, Q/w^2, P/w^3 (0 for a stopped rotor).

    The surrogate runs once per control step; the physics steps between scale its loads with the
    rotor speed as a rotor at a fixed advance ratio does (the inflow changes over tens of ms, the
    rotor speed over the motor's few ms): a quarter of the surrogate evaluations at 400 Hz physics."""
    for i in range(4):
        om = omega[i]
        if om > 0.0:
            w2 = 1.0 / (om * om)
            hold[i, 0] = thrust[i] * w2
            hold[i, 1] = torque[i] * w2
            hold[i, 2] = power[i] * w2 / om
        else:
            hold[i, 0] = 0.0
            hold[i, 1] = 0.0
            hold[i, 2] = 0.0


@njit(cache=True, _nrt=False, inline="always")
def _scale_rotor_loads(omega, hold, thrust, torque, power):
    for i in range(4):
        om = omega[i]
        w2 = om * om
        thrust[i] = hold[i, 0] * w2
        torque[i] = hold[i, 1] * w2
        power[i] = hold[i, 2] * w2 * om


@njit(cache=True, _nrt=False, nogil=True)
def run_steps(n_steps, st, fp, bp, mission, surrogate, noise, imu_noise, rec, row0, scratch, full_record):
    """Advance the simulation by up to n_steps control steps, writing record rows from row0.

    noise: (n_steps, 3) standard normals for the turbulence of these steps; imu_noise: when the IMU has
    noise (fp.imu.noise_on), (n_steps, sitl.vehicle.imu.noise_columns) standard normals, 3 for the
    accelerometer and 3 per physics step for the gyro (not read otherwise: any 2-D array);
    scratch: sitl.sim.state.StepScratch, the vehicle's own from its reset on; full_record False: only the
    lean fields are written (the rest of each row is left as it was; 10 % of the step's time, measured).
    st.excitation (n, 6), when it has rows: row j is added in the control step counted j since the reset
    (nav.steps), at each rate-loop run in it: columns 0-2 to the rate controller's torque output (the
    plant input, normalised) and 3-5 to the body-rate setpoint (rad/s); the record holds the setpoints
    with them added.
    fp.loop_delay_steps (SIM_LOOP_DELAY) more physics steps pass between the allocation and the motors;
    the record's motor commands are the allocated ones.
    Returns the number of control steps taken (fewer when the flight ends and
    nav.stop_on_end is set: mission complete, crash or stall).
    """
    x, pos, vel, quat, rate = st.x, st.pos, st.vel, st.quat, st.rate
    nav = st.nav
    dt = fp.dt_s
    n_sub = fp.substeps
    dt_phys = fp.dt_phys_s
    rate_div = fp.rate_div
    pos_div = fp.pos_div
    dt_rate = rate_div * dt_phys
    dt_pos = pos_div * dt_phys
    multi_rate = pos_div > 1 or rate_div > 1
    (wp, goal, pos_sp, vel_ff, vel_traj, acc_traj, vel_sp, acc_sp, thr_sp, q_sp, rate_sp, torque_sp, moment, h_rotor,
     thrust_i, torque_i, rpm_i, power_i, rbody, turb, aero_work, v_axial_i, wind_mean) = scratch
    for i in range(3):
        turb[i] = 0.0
        wind_mean[i] = 0.0
    excitation = st.excitation
    n_excite = excitation.shape[0]
    u_delay = st.u_delay
    delay = fp.loop_delay_steps
    wind_dir_n = -math.cos(fp.wind_from_rad)
    wind_dir_e = -math.sin(fp.wind_from_rad)
    collective = st.hold[0]
    thrust_total = 0.0
    power = 0.0
    mot = fp.motor
    react = mot.react
    electric = mot.electric
    v_open = v_bus = p_bus = 0.0
    # the motor lag's factor per direction: the physics step is fixed, so one exp each per call, not per rotor-step
    decay_up = motor_lag_decay(dt_phys, mot.tau_up_s)
    decay_down = motor_lag_decay(dt_phys, mot.tau_down_s)

    steps = 0
    for k in range(n_steps):
        if nav.stop_on_end and nav.end != END_NONE:
            break
        j = nav.steps  # this control step's excitation row
        excite = j < n_excite
        # where the physics steps since the reset stand in each loop's period: counted on, not divided per step
        pos_phase = 0
        rate_phase = 0
        if multi_rate:
            tick0 = nav.steps * n_sub
            pos_phase = tick0 % pos_div
            rate_phase = tick0 % rate_div
        for sub in range(n_sub):
            pos_tick = True
            rate_tick = True
            if multi_rate:
                pos_tick = pos_phase == 0
                rate_tick = rate_phase == 0
                pos_phase = pos_phase + 1 if pos_phase + 1 < pos_div else 0
                rate_phase = rate_phase + 1 if rate_phase + 1 < rate_div else 0
            armed = nav.armed
            contact = nav.contact

            # --- navigator -> goal -> jerk-limited trajectory (PX4 FlightTaskAuto) -> setpoints
            disarm = False
            if pos_tick:
                disarm = navigate(nav, pos, vel, mission, fp, dt_pos, wp, vel_ff, goal)
                if nav.item_changed:
                    nav.still_t_s = 0.0
                if armed and nav.mode != MODE_IDLE:
                    smooth_setpoints(st.traj, pos, wp, vel_ff, goal, fp.smooth, dt_pos, pos_sp, vel_traj, acc_traj)
                    nav.yaw_cmd_rad = limit_yaw_rate(nav.yaw_cmd_rad, nav.yaw_sp_rad, fp.yawrate_auto, dt_pos)
                else:  # on the next arming the trajectory starts where the vehicle is
                    reset_trajectory(st.traj, pos, vel)
                    for i in range(3):
                        pos_sp[i] = wp[1, i]
                    nav.yaw_cmd_rad = quat_to_yaw(quat)
                # the velocity derivative for the velocity loop's D term (PX4 filters it too)
                for i in range(3):
                    a = (vel[i] - st.vel_prev[i]) / dt_pos
                    st.vel_dot[i] += fp.veld_alpha * (a - st.vel_dot[i])
                    st.vel_prev[i] = vel[i]
            yaw_sp = nav.yaw_cmd_rad

            # --- the gyro sample through PX4's filter chain: the filtered rate and its filtered derivative
            gyro_sample(fp.imu, rate, st.rotor_phase, st.omega_rotor, imu_noise, k, 3 + 3 * sub, st.gyro)
            gyro_chain_step(fp.gyro, st.gyro_z, st.gyro, dt_phys, st.rate_f, st.rate_prev, st.ang_acc)

            if armed and nav.mode != MODE_IDLE:
                if contact:
                    _reset_controllers(st)
                if pos_tick:
                    position_control(pos_sp, vel_traj, pos, fp.pos_p, fp.vel_max_xy, fp.vel_max_up, fp.vel_ctl_dn,
                                     vel_sp)
                    velocity_control(vel_sp, vel, st.vel_dot, st.vel_int, acc_traj, fp.vel, fp.thrust, fp.g_m_s2,
                                     dt_pos, acc_sp, thr_sp)
                    collective = thrust_to_attitude(thr_sp, yaw_sp, q_sp)
                if rate_tick:
                    attitude_control(quat, q_sp, fp.att, rate_sp)
                    # Loop-break excitation (system identification, as PX4's mc_autotune_attitude_control):
                    # flag-guarded, so a flight without it runs the same operations (adding 0.0 would turn
                    # -0.0 into 0.0).
                    if excite:
                        for i in range(3):
                            rate_sp[i] += excitation[j, 3 + i]
                    rate_control(st.rate_f, rate_sp, st.ang_acc, fp.rate, st.rate_ctl, dt_rate, contact, torque_sp)
                    if excite:
                        for i in range(3):
                            torque_sp[i] += excitation[j, i]
                    allocate(torque_sp, collective, fp.mix, st.u, st.rate_ctl.sat_pos, st.rate_ctl.sat_neg)
            else:
                collective = 0.0
                _reset_controllers(st)
                for i in range(3):
                    vel_sp[i] = 0.0
                    acc_sp[i] = 0.0
                    thr_sp[i] = 0.0
                    rate_sp[i] = 0.0
                    torque_sp[i] = 0.0
                for i in range(4):
                    q_sp[i] = quat[i]
                    st.u[i] = 0.0
            st.hold[0] = collective
            if disarm:
                nav.armed = False

            # --- wind (NED): mean wind from the log profile plus Dryden turbulence, once per control step
            if sub == 0:
                alt = max(-pos[2], 0.0)
                if fp.wind_on:
                    wm = mean_wind_m_s(alt, fp.turb_w20_m_s)
                    wind_mean[0] = wm * wind_dir_n
                    wind_mean[1] = wm * wind_dir_e
                    airspeed = math.sqrt((vel[0] - wind_mean[0]) ** 2 + (vel[1] - wind_mean[1]) ** 2 + vel[2] ** 2)
                    tu, tv, tw_up = dryden_step(st.wind_filter, noise[k], alt, fp.turb_w20_m_s, airspeed, dt,
                                                fp.turb_hdbk)
                    turb[0] = tu
                    turb[1] = tv
                    turb[2] = -tw_up
                for i in range(3):
                    st.wind_ned[i] = wind_mean[i] + turb[i]

            # --- rotor aerodynamics (surrogate) with the current rotor speeds
            quat_to_dcm(quat, rbody)
            # Vehicle velocity relative to the mean wind, and the turbulence, in body axes (R^T v).
            vr0, vr1, vr2 = vel[0] - wind_mean[0], vel[1] - wind_mean[1], vel[2] - wind_mean[2]
            vb0 = rbody[0, 0] * vr0 + rbody[1, 0] * vr1 + rbody[2, 0] * vr2
            vb1 = rbody[0, 1] * vr0 + rbody[1, 1] * vr1 + rbody[2, 1] * vr2
            vb2 = rbody[0, 2] * vr0 + rbody[1, 2] * vr1 + rbody[2, 2] * vr2
            gb0 = rbody[0, 0] * turb[0] + rbody[1, 0] * turb[1] + rbody[2, 0] * turb[2]
            gb1 = rbody[0, 1] * turb[0] + rbody[1, 1] * turb[1] + rbody[2, 1] * turb[2]
            gb2 = rbody[0, 2] * turb[0] + rbody[1, 2] * turb[1] + rbody[2, 2] * turb[2]
            p_, q_, r_ = rate[0], rate[1], rate[2]
            thrust_total = 0.0
            power = 0.0
            m0 = m1 = m2 = 0.0  # the body moments, summed in locals (stored once: moment may alias)
            hz = 0.0
            if sub == 0 or sub == n_sub - 1:  # the surrogate's inputs, and the record's rotor speeds
                for i in range(4):
                    rx, ry = fp.rotor_pos_m[i, 0], fp.rotor_pos_m[i, 1]
                    # Axial inflow (climb positive): hub velocity along -z body, including omega x r.
                    v_axial_i[i] = -(vb2 + p_ * ry - q_ * rx)
                    rpm_i[i] = rad_s_to_rpm(st.omega_rotor[i])
            if sub == 0:
                # The four rotors in one call (one pass of the batch evaluation, not four calls).
                surrogate_loads_batch_into(surrogate, rpm_i, v_axial_i, thrust_i, torque_i, power_i, aero_work)
                if n_sub > 1:
                    _hold_rotor_coefficients(st.omega_rotor, thrust_i, torque_i, power_i, st.aero_hold)
            else:  # the control step's rotor coefficients at this physics step's rotor speeds
                _scale_rotor_loads(st.omega_rotor, st.aero_hold, thrust_i, torque_i, power_i)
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
                m0 += -ry * t_i
                m1 += rx * t_i
                m2 += fp.rotor_spin[i] * q_i
                if react:  # the motor's torque on the body also accelerates the rotor: + J_r dΩ/dt (spin axis)
                    m2 += fp.rotor_spin[i] * fp.rotor_inertia_kg_m2 * st.omega_dot[i]
                # Spin vector: CCW seen from above points up, i.e. -z body.
                hz += -fp.rotor_spin[i] * fp.rotor_inertia_kg_m2 * om
            moment[0] = m0
            moment[1] = m1
            moment[2] = m2
            h_rotor[0] = 0.0
            h_rotor[1] = 0.0
            h_rotor[2] = hz

            # --- rigid body (RK4) and motors: PX4's thrust model on the outputs, the ESC's speed target, the
            # up/down lag; with the electrical model the current (limited) and the power drawn from the pack
            v_n0, v_e0, v_d0 = vel[0], vel[1], vel[2]
            rk4_step(x, dt_phys, thrust_total, moment, h_rotor, st.wind_ned, bp, st.work)
            if electric:
                v_open = battery_open_circuit_V(st.battery[0], mot.cells, mot.v_cell_full_V, mot.v_cell_empty_V,
                                                mot.capacity_As)
                v_bus = v_open - st.battery[1] * mot.r_pack_ohm
                p_bus = 0.0
            for i in range(4):
                u_i = st.u[i]
                if delay > 0:  # SIM_LOOP_DELAY: the command allocated `delay` steps ago reaches the motor now
                    u_i = u_delay[delay - 1, i]
                    for m in range(delay - 1, 0, -1):
                        u_delay[m, i] = u_delay[m - 1, i]
                    u_delay[0, i] = st.u[i]
                u_i = thrust_model_signal(u_i, fp.thr_mdl_fac)
                om = st.omega_rotor[i]
                if electric:
                    w_new, _, p_esc = electric_motor_update_held(u_i, om, torque_i[i], v_bus, dt_phys, mot,
                                                                 fp.rotor_inertia_kg_m2, fp.omega_max_rad_s,
                                                                 decay_up, decay_down)
                    p_bus += p_esc
                else:
                    w_new = motor_lag_up_down_held(om, rotor_speed_command(u_i, fp.omega_max_rad_s), decay_up, decay_down)
                if react:
                    st.omega_dot[i] = (w_new - om) / dt_phys
                st.omega_rotor[i] = w_new
            if electric:  # the row's power: the pack's terminal power (what a PX4 power module measures)
                i_pack = battery_current(p_bus, v_open, mot.r_pack_ohm)
                st.battery[0] += i_pack * dt_phys
                st.battery[1] = i_pack
                power = p_bus
            if fp.imu.vib_on:
                advance_rotor_phases(st.rotor_phase, st.omega_rotor, dt_phys)
            nav.time_s += dt_phys

            # --- ground contact and crash detection
            finite = True
            for i in range(STATE_SIZE):
                if not math.isfinite(x[i]):
                    finite = False
            if not finite:
                nav.crash = CRASH_NAN
            elif pos[2] >= 0.0:
                if vel[2] > fp.crash_vz_m_s:
                    nav.crash = CRASH_IMPACT
                _level_on_ground(pos, vel, quat, rate)
                nav.contact = True
            else:
                nav.contact = False
                if 1.0 - 2.0 * (quat[1] * quat[1] + quat[2] * quat[2]) < fp.crash_cos_tilt:
                    nav.crash = CRASH_TILT
            if nav.crash != CRASH_NONE:
                nav.end = END_CRASH
                nav.armed = False
            elif nav.done and nav.end == END_NONE:
                nav.end = END_COMPLETE

            # --- stall: the vehicle has not moved for stall_timeout_s while it still has somewhere to go
            dn = pos[0] - nav.still_n
            de = pos[1] - nav.still_e
            dd = pos[2] - nav.still_d
            if dn * dn + de * de + dd * dd > _STILL_RADIUS_M * _STILL_RADIUS_M:
                nav.still_n = pos[0]
                nav.still_e = pos[1]
                nav.still_d = pos[2]
                nav.still_t_s = 0.0
            elif armed and nav.mode == MODE_MISSION and not nav.done and nav.hold_t_s == 0.0:
                nav.still_t_s += dt_phys
                if nav.still_t_s >= fp.stall_timeout_s and nav.end == END_NONE:
                    nav.end = END_STALLED
            if full_record and sub == n_sub - 1:  # the accelerometer's input: this physics step's acceleration
                st.acc_ned[0] = (vel[0] - v_n0) / dt_phys
                st.acc_ned[1] = (vel[1] - v_e0) / dt_phys
                st.acc_ned[2] = (vel[2] - v_d0) / dt_phys
        nav.steps += 1

        # --- record row: the lean fields (sitl.sim.record.LEAN_FIELDS), then the rest for a full record
        r = row0 + k
        rec.t_s[r] = nav.time_s
        for i in range(3):
            rec.position_ned_m[r, i] = pos[i]
            rec.rates_body_rad_s[r, i] = rate[i]
            rec.rates_sp_body_rad_s[r, i] = rate_sp[i]
        for i in range(4):
            rec.quaternion_wxyz[r, i] = quat[i]
            rec.rotor_rpm[r, i] = rpm_i[i]
            rec.rotor_thrust_N[r, i] = thrust_i[i]
            rec.rotor_torque_Nm[r, i] = torque_i[i]
            rec.motor_cmd_norm[r, i] = st.u[i]
        ro, pi_, ya = quat_to_euler(quat)
        rec.euler_rad[r, 0] = ro
        rec.euler_rad[r, 1] = pi_
        rec.euler_rad[r, 2] = ya
        rec.thrust_sp_norm[r] = collective
        rec.power_W[r] = power
        rec.mission_item[r] = nav.mission_item
        for i in range(3):
            rec.velocity_ned_m_s[r, i] = vel[i]
            rec.acceleration_sp_ned_m_s2[r, i] = acc_sp[i]
            rec.torque_sp_norm[r, i] = torque_sp[i]
        if full_record:
            for i in range(3):
                rec.position_sp_ned_m[r, i] = pos_sp[i]
                rec.velocity_sp_ned_m_s[r, i] = vel_sp[i]
                rec.thrust_sp_ned[r, i] = thr_sp[i]
                rec.wind_ned_m_s[r, i] = st.wind_ned[i]
            for i in range(4):
                rec.attitude_sp_wxyz[r, i] = q_sp[i]
            ro, pi_, ya = quat_to_euler(q_sp)
            rec.euler_sp_rad[r, 0] = ro
            rec.euler_sp_rad[r, 1] = pi_
            rec.euler_sp_rad[r, 2] = ya
            rec.thrust_total_N[r] = thrust_total
            rec.landed[r] = nav.contact
            # the accelerometer: specific force (acceleration less gravity) in body axes, noise and vibration
            quat_to_dcm(quat, rbody)
            f0, f1, f2 = st.acc_ned[0], st.acc_ned[1], st.acc_ned[2] - fp.g_m_s2
            for i in range(3):
                st.accel[i] = rbody[0, i] * f0 + rbody[1, i] * f1 + rbody[2, i] * f2
            accel_sample(fp.imu, st.accel, st.rotor_phase, st.omega_rotor, imu_noise, k, 0, st.accel)
            for i in range(3):
                rec.gyro_body_rad_s[r, i] = st.gyro[i]
                rec.rates_filtered_rad_s[r, i] = st.rate_f[i]
                rec.ang_acc_rad_s2[r, i] = st.ang_acc[i]
                rec.accel_body_m_s2[r, i] = st.accel[i]
        steps += 1
    return steps
