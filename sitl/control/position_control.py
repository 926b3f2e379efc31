"""Position and velocity control, the PX4 ``PositionControl`` semantics as pure math.

Inputs and outputs are local NED (m, m/s, m/s^2). A NaN component of a position
setpoint means "not controlled" (that axis is velocity-controlled), as in PX4.
Thrust is normalised: ``MPC_THR_HOVER`` along world up balances gravity.
No I/O, no parameter look-up: the flight stack binds the gains.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sitl.jit import njit


class VelocityGains(NamedTuple):
    """Velocity PID (MPC_*_VEL_*_ACC), per axis N, E, D, shape (3,); horizontal integrator limit."""

    p: np.ndarray  # 1/s
    i: np.ndarray  # 1/s^2
    d: np.ndarray  # 1
    int_lim_xy: float  # m/s^2


class ThrustLimits(NamedTuple):
    """Normalised collective thrust: hover, range, horizontal margin (MPC_THR_*); tilt limit."""

    hover: float
    min_norm: float
    max_norm: float
    xy_margin: float
    tilt_max_rad: float


@njit(cache=True, _nrt=False, inline="always")
def _constrain_xy(v0x, v0y, v1x, v1y, vmax):
    """Add v1 to v0 but keep |v| <= vmax, giving v0 priority (PX4 constrainXY)."""
    sx, sy = v0x + v1x, v0y + v1y
    if sx * sx + sy * sy <= vmax * vmax:
        return sx, sy
    n0 = math.sqrt(v0x * v0x + v0y * v0y)
    if n0 >= vmax:
        if n0 < 1e-12:
            return 0.0, 0.0
        return v0x / n0 * vmax, v0y / n0 * vmax
    # |v0 + s v1| = vmax for s in [0, 1]
    a = v1x * v1x + v1y * v1y
    b = 2.0 * (v0x * v1x + v0y * v1y)
    c = n0 * n0 - vmax * vmax
    s = (-b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a)
    return v0x + s * v1x, v0y + s * v1y


@njit(cache=True, _nrt=False, inline="always")
def position_control(pos_sp, vel_ff, pos, gain_p, vel_max_xy, vel_max_up, vel_max_dn, vel_sp):
    """Velocity setpoint from position error (P) plus feed-forward, speed-limited.

    pos_sp, vel_ff, pos, gain_p: (3,) NED; vel_sp: (3,) output, m/s.
    """
    px = 0.0 if math.isnan(pos_sp[0]) else (pos_sp[0] - pos[0]) * gain_p[0]
    py = 0.0 if math.isnan(pos_sp[1]) else (pos_sp[1] - pos[1]) * gain_p[1]
    pz = 0.0 if math.isnan(pos_sp[2]) else (pos_sp[2] - pos[2]) * gain_p[2]
    fx = 0.0 if math.isnan(vel_ff[0]) else vel_ff[0]
    fy = 0.0 if math.isnan(vel_ff[1]) else vel_ff[1]
    fz = 0.0 if math.isnan(vel_ff[2]) else vel_ff[2]
    vel_sp[0], vel_sp[1] = _constrain_xy(px, py, fx, fy, vel_max_xy)
    vz = pz + fz
    # NED: up is negative z.
    vel_sp[2] = min(max(vz, -vel_max_up), vel_max_dn)


@njit(cache=True, _nrt=False, inline="always")
def _limit_tilt(bx, by, bz, tilt_max_rad):
    """Limit the angle between the desired body z axis (bx, by, bz) (unit, NED) and world down; returns it."""
    if bz >= math.cos(tilt_max_rad):
        return bx, by, bz
    h = math.sqrt(bx * bx + by * by)
    if h < 1e-12:
        return 0.0, 0.0, 1.0
    s = math.sin(tilt_max_rad)
    return bx / h * s, by / h * s, math.cos(tilt_max_rad)


@njit(cache=True, _nrt=False, inline="always")
def velocity_control(vel_sp, vel, vel_dot, vel_int, acc_ff, gains, thrust, g, dt, acc_sp, thr_sp):
    """PID velocity control plus acceleration feed-forward to a normalised NED thrust vector (PX4 _velocityControl).

    acc_ff (3,): the trajectory's acceleration, m/s^2 (PX4 adds the PID output to it);
    gains: VelocityGains; thrust: ThrustLimits; g: m/s^2. vel_int (3,) is updated in place.
    Outputs acc_sp (m/s^2) and thr_sp (normalised, NED; thr_sp[2] < 0 is upward thrust).
    """
    gain_p, gain_i, gain_d, int_lim_xy = gains.p, gains.i, gains.d, gains.int_lim_xy
    hover_thrust, thr_min, thr_max = thrust.hover, thrust.min_norm, thrust.max_norm
    xy_margin, tilt_max_rad = thrust.xy_margin, thrust.tilt_max_rad
    # PX4: constrain the vertical integral to +-g; the paper clamps integrators at 0.4x the command limit.
    vel_int[2] = min(max(vel_int[2], -g), g)
    ex = vel_sp[0] - vel[0]
    ey = vel_sp[1] - vel[1]
    ez = vel_sp[2] - vel[2]
    acc_sp[0] = acc_ff[0] + ex * gain_p[0] + vel_int[0] - vel_dot[0] * gain_d[0]
    acc_sp[1] = acc_ff[1] + ey * gain_p[1] + vel_int[1] - vel_dot[1] * gain_d[1]
    acc_sp[2] = acc_ff[2] + ez * gain_p[2] + vel_int[2] - vel_dot[2] * gain_d[2]

    # --- acceleration -> thrust (PX4 _accelerationControl), hover-thrust feed-forward
    # Desired body z axis (NED): opposite to the specific force the thrust must supply.
    bx_, by_, bzz = -acc_sp[0], -acc_sp[1], g
    n = math.sqrt(bx_ * bx_ + by_ * by_ + bzz * bzz)
    bz = _limit_tilt(bx_ / n, by_ / n, bzz / n, tilt_max_rad)
    # Thrust along world down (negative = up), projected onto the body axis.
    thrust_ned_z = acc_sp[2] * (hover_thrust / g) - hover_thrust
    collective = min(thrust_ned_z / bz[2], -thr_min)  # negative: thrust acts along -body z
    thr_sp[0] = bz[0] * collective
    thr_sp[1] = bz[1] * collective
    thr_sp[2] = bz[2] * collective

    # Integrator anti-windup in vertical direction (PX4)
    if (thr_sp[2] >= -thr_min and ez >= 0.0) or (thr_sp[2] <= -thr_max and ez <= 0.0):
        ez = 0.0
    # Prioritise vertical thrust while keeping a horizontal margin.
    txy = math.sqrt(thr_sp[0] * thr_sp[0] + thr_sp[1] * thr_sp[1])
    thr_max_sq = thr_max * thr_max
    alloc_h = min(txy, xy_margin)
    tz_max_sq = thr_max_sq - alloc_h * alloc_h
    thr_sp[2] = max(thr_sp[2], -math.sqrt(max(tz_max_sq, 0.0)))
    txy_max_sq = thr_max_sq - thr_sp[2] * thr_sp[2]
    txy_max = math.sqrt(txy_max_sq) if txy_max_sq > 0.0 else 0.0
    if txy > txy_max:
        thr_sp[0] = thr_sp[0] / txy * txy_max
        thr_sp[1] = thr_sp[1] / txy * txy_max
    # Tracking anti-windup horizontally (Rundqwist 1990, as PX4).
    ax_prod = thr_sp[0] * (g / hover_thrust)
    ay_prod = thr_sp[1] * (g / hover_thrust)
    arw = 2.0 / gain_p[0] if gain_p[0] > 1e-9 else 0.0
    if acc_sp[0] * acc_sp[0] + acc_sp[1] * acc_sp[1] > ax_prod * ax_prod + ay_prod * ay_prod:
        ex = ex - arw * (acc_sp[0] - ax_prod)
        ey = ey - arw * (acc_sp[1] - ay_prod)
    if not math.isfinite(ex):
        ex = 0.0
    if not math.isfinite(ey):
        ey = 0.0
    if not math.isfinite(ez):
        ez = 0.0
    vel_int[0] += ex * gain_i[0] * dt
    vel_int[1] += ey * gain_i[1] * dt
    vel_int[2] += ez * gain_i[2] * dt
    # Paper: integrator clamped at 0.4x the command (horizontal acceleration) limit.
    ni = math.sqrt(vel_int[0] * vel_int[0] + vel_int[1] * vel_int[1])
    if ni > int_lim_xy:
        vel_int[0] *= int_lim_xy / ni
        vel_int[1] *= int_lim_xy / ni


@njit(cache=True, _nrt=False, inline="always")
def thrust_to_attitude(thr_sp, yaw_sp, q_sp):
    """Attitude setpoint whose body z axis opposes thr_sp, with heading yaw_sp.

    Returns the collective thrust (normalised, >= 0); q_sp (4,) written in place.
    """
    n = math.sqrt(thr_sp[0] ** 2 + thr_sp[1] ** 2 + thr_sp[2] ** 2)
    if n > 1e-9:
        zb0, zb1, zb2 = -thr_sp[0] / n, -thr_sp[1] / n, -thr_sp[2] / n
    else:
        zb0, zb1, zb2 = 0.0, 0.0, 1.0
    # y of the intermediate (yaw-only) frame
    yc0, yc1 = -math.sin(yaw_sp), math.cos(yaw_sp)
    # x_b = y_c x z_b
    xb0 = yc1 * zb2
    xb1 = -yc0 * zb2
    xb2 = yc0 * zb1 - yc1 * zb0
    nx = math.sqrt(xb0 * xb0 + xb1 * xb1 + xb2 * xb2)
    if nx < 1e-9:
        xb0, xb1, xb2 = 1.0, 0.0, 0.0
        nx = 1.0
    xb0 /= nx
    xb1 /= nx
    xb2 /= nx
    # y_b = z_b x x_b
    yb0 = zb1 * xb2 - zb2 * xb1
    yb1 = zb2 * xb0 - zb0 * xb2
    yb2 = zb0 * xb1 - zb1 * xb0
    _dcm_cols_to_quat(xb0, xb1, xb2, yb0, yb1, yb2, zb0, zb1, zb2, q_sp)
    return n


@njit(cache=True, _nrt=False, inline="always")
def _dcm_cols_to_quat(r00, r10, r20, r01, r11, r21, r02, r12, r22, q):
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q[0] = 0.25 * s
        q[1] = (r21 - r12) / s
        q[2] = (r02 - r20) / s
        q[3] = (r10 - r01) / s
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2.0
        q[0] = (r21 - r12) / s
        q[1] = 0.25 * s
        q[2] = (r01 + r10) / s
        q[3] = (r02 + r20) / s
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2.0
        q[0] = (r02 - r20) / s
        q[1] = (r01 + r10) / s
        q[2] = 0.25 * s
        q[3] = (r12 + r21) / s
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2.0
        q[0] = (r10 - r01) / s
        q[1] = (r02 + r20) / s
        q[2] = (r12 + r21) / s
        q[3] = 0.25 * s
    if q[0] < 0.0:
        for i in range(4):
            q[i] = -q[i]
