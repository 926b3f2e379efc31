"""6-DOF rigid-body dynamics as a pure derivative, and the fixed-step RK4 integrator.

State x (13,): position NED (m), velocity NED (m/s), quaternion [w,x,y,z] body FRD
-> NED, body rates FRD (rad/s). Inputs are held constant over a step (rotor
forces from the start of the step, a zero-order hold as the flight controller's
outputs are): total rotor thrust along -z body (N), body moments (N m), rotor
angular momentum in body axes (kg m^2/s) and the air velocity (NED, m/s).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sitl.jit import njit

STATE_SIZE = 13
POS, VEL, QUAT, RATE = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13)


class BodyParams(NamedTuple):
    """Rigid-body constants (SI)."""

    mass_kg: float
    inertia_kg_m2: np.ndarray  # (3, 3) body FRD, cross terms included
    inertia_inv: np.ndarray  # (3, 3)
    drag_lin_N_per_m_s: np.ndarray  # (3,) world axes, paper C_d
    damp_quad_Nm_per_rad2_s2: np.ndarray  # (3,) body axes, paper C_a
    damp_lin_Nm_per_rad_s: np.ndarray  # (3,) body axes, PX4 SIH's SIH_KDW
    g_m_s2: float


@njit(cache=True, _nrt=False, inline="always")
def derivatives(x, thrust_N, moment_body_Nm, h_rotor_body, air_vel_ned, bp, xdot):
    """xdot = f(x, u) written into xdot (13,)."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    p, q, r = x[10], x[11], x[12]
    m = bp.mass_kg
    # Paper eq. (transl): m v' = R [0,0,T] + F_D - m g; in NED thrust acts along -z body.
    bzx = 2.0 * (qx * qz + qw * qy)
    bzy = 2.0 * (qy * qz - qw * qx)
    bzz = 1.0 - 2.0 * (qx * qx + qy * qy)
    cd = bp.drag_lin_N_per_m_s
    xdot[0] = x[3]
    xdot[1] = x[4]
    xdot[2] = x[5]
    xdot[3] = (-thrust_N * bzx - cd[0] * (x[3] - air_vel_ned[0])) / m
    xdot[4] = (-thrust_N * bzy - cd[1] * (x[4] - air_vel_ned[1])) / m
    xdot[5] = (-thrust_N * bzz - cd[2] * (x[5] - air_vel_ned[2])) / m + bp.g_m_s2
    # Quaternion kinematics q' = 1/2 q (x) [0, w]
    xdot[6] = 0.5 * (-qx * p - qy * q - qz * r)
    xdot[7] = 0.5 * (qw * p + qy * r - qz * q)
    xdot[8] = 0.5 * (qw * q - qx * r + qz * p)
    xdot[9] = 0.5 * (qw * r + qx * q - qy * p)
    # Paper eqs. (rotational dynamics): I w' = M - C_a sgn(w) w^2 - w x (I w) - w x h_rotor
    # (the last term is the gyroscopic J_r Omega_diff coupling; the full inertia gives the cross terms),
    # plus PX4 SIH's linear damping -K_dw w (zero for the paper's vehicle, which has only C_a: subtracting
    # 0 * w leaves its numbers bit for bit as they were).
    inn = bp.inertia_kg_m2
    ca = bp.damp_quad_Nm_per_rad2_s2
    kw = bp.damp_lin_Nm_per_rad_s
    hx = inn[0, 0] * p + inn[0, 1] * q + inn[0, 2] * r + h_rotor_body[0]
    hy = inn[1, 0] * p + inn[1, 1] * q + inn[1, 2] * r + h_rotor_body[1]
    hz = inn[2, 0] * p + inn[2, 1] * q + inn[2, 2] * r + h_rotor_body[2]
    tx = moment_body_Nm[0] - ca[0] * p * abs(p) - kw[0] * p - (q * hz - r * hy)
    ty = moment_body_Nm[1] - ca[1] * q * abs(q) - kw[1] * q - (r * hx - p * hz)
    tz = moment_body_Nm[2] - ca[2] * r * abs(r) - kw[2] * r - (p * hy - q * hx)
    iv = bp.inertia_inv
    xdot[10] = iv[0, 0] * tx + iv[0, 1] * ty + iv[0, 2] * tz
    xdot[11] = iv[1, 0] * tx + iv[1, 1] * ty + iv[1, 2] * tz
    xdot[12] = iv[2, 0] * tx + iv[2, 1] * ty + iv[2, 2] * tz


@njit(cache=True, _nrt=False, inline="always")
def rk4_step(x, dt, thrust_N, moment_body_Nm, h_rotor_body, air_vel_ned, bp, work):
    """Advance x in place by one classical RK4 step (paper appendix 'Runge-Kutta Scheme').

    work: (5, 13) scratch array (k1..k4 and the stage state), so nothing is allocated.
    """
    k1, k2, k3, k4, xs = work[0], work[1], work[2], work[3], work[4]
    derivatives(x, thrust_N, moment_body_Nm, h_rotor_body, air_vel_ned, bp, k1)
    for i in range(STATE_SIZE):
        xs[i] = x[i] + 0.5 * dt * k1[i]
    derivatives(xs, thrust_N, moment_body_Nm, h_rotor_body, air_vel_ned, bp, k2)
    for i in range(STATE_SIZE):
        xs[i] = x[i] + 0.5 * dt * k2[i]
    derivatives(xs, thrust_N, moment_body_Nm, h_rotor_body, air_vel_ned, bp, k3)
    for i in range(STATE_SIZE):
        xs[i] = x[i] + dt * k3[i]
    derivatives(xs, thrust_N, moment_body_Nm, h_rotor_body, air_vel_ned, bp, k4)
    for i in range(STATE_SIZE):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    n = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    if 0.0 < n < math.inf:
        for i in range(6, 10):
            x[i] /= n
    else:  # a diverged state: NaN, which the step's finite test ends as a crash. Divided by an infinite norm the
        # quaternion was zero, finite, and a later division by its norm raised ZeroDivisionError out of the kernel
        # (x500, GWO seed 1: a rotor spun down on the ground, body rates at 1e129 rad/s within one control step)
        for i in range(6, 10):
            x[i] = math.nan


def make_body_params(mass_kg, inertia, drag_lin, damp_quad, g_m_s2=9.81, damp_lin=(0.0, 0.0, 0.0)) -> BodyParams:
    """drag_lin N/(m/s) per world axis, damp_quad N m/(rad/s)^2 and damp_lin N m/(rad/s) per body axis."""
    inn = np.asarray(inertia, dtype=float).reshape(3, 3)
    return BodyParams(float(mass_kg), inn, np.linalg.inv(inn), np.asarray(drag_lin, float),
                      np.asarray(damp_quad, float), np.asarray(damp_lin, float), float(g_m_s2))
