"""Jerk-limited setpoint smoothing between waypoints, PX4's PositionSmoothing/VelocitySmoothing semantics.

What PX4's auto flight task does each control step, as pure math on local NED (m, m/s, m/s^2):

1. an unsmoothed velocity towards the target (the L1 point on the leg while turning), as fast as the
   remaining distance allows so that the vehicle can still slow to the speed it may keep through the
   turn to the next leg: a centripetal ``MPC_XY_TRAJ_P * MPC_ACC_HOR`` on a circle that fits the
   acceptance radius; never above the cruise speed (horizontal) or the auto climb/descent speed;
2. per axis, a minimum-time velocity trajectory to that velocity with |jerk| <= MPC_JERK_AUTO and
   |acceleration| <= MPC_ACC_HOR (horizontal) / MPC_ACC_UP_MAX, MPC_ACC_DOWN_MAX (vertical), the
   three axes stretched to end together (a straight leg stays straight);
3. integrated by one step, more slowly while the vehicle lags the trajectory (MPC_XY_ERR_MAX,
   MPC_Z_ERR_MAX), to the position/velocity/acceleration setpoints the controllers track.

The per-axis trajectory state is ``TrajectoryState.axes`` (3, AXIS_COLUMNS); the navigator's goal for
a step is a (3, 3) waypoint array (previous, target, next; NaN z: vertical speed from ``vel_ff``) and
the ``goal`` vector (GOAL_*). No I/O, no parameter look-up: flight_params binds ``SmoothingLimits``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sitl.jit import njit

# Columns of TrajectoryState.axes: current jerk, acceleration, velocity, position; the state the plan
# starts from; the plan's phase durations (jerk +, 0, -); time along the plan; jerk sign; limits.
(AX_J, AX_A, AX_V, AX_X, AX_A0, AX_V0, AX_X0, AX_T1, AX_T2, AX_T3, AX_T, AX_DIR, AX_JMAX, AX_AMAX,
 AX_VMAX) = range(15)
AXIS_COLUMNS = 15
# TrajectoryState.misc: the horizontal speed held through a turn; last step's unsmoothed vertical velocity.
MISC_SPEED_PREV, MISC_VZ_UNSMOOTHED = range(2)
# The navigator's goal for this step: cruise speed (m/s), climb and descent speed limits (m/s), climb
# acceleration limit (m/s^2), horizontal acceptance radius (m), 1.0: hold the vertical trajectory at the
# vehicle (PX4's take-off below MPC_LAND_ALT1, so the setpoint does not sink into the ground).
GOAL_CRUISE, GOAL_UP, GOAL_DN, GOAL_ACC_UP, GOAL_ACC_RAD, GOAL_PIN_Z = range(6)
GOAL_SIZE = 6

_EPS = 1.2e-7  # PX4 compares against FLT_EPSILON
# The helpers are inlined into smooth_setpoints (numba inline='always'), and every division and square
# root here is guarded, so numpy's error model (no ZeroDivisionError checks) applies: each saves ~10 %
# of the smoother's time per step (measured in a numba loop over smooth_setpoints).
_L1_MIN_M = 5.0  # PX4's smallest L1 distance on a turn
_CLAMP_SMALL_M_S = 0.5  # PX4's "accuracy" of the 3-D speed clamp


class SmoothingLimits(NamedTuple):
    """The auto-mode limits of the trajectory (PX4 parameter in brackets)."""

    vel_max_xy: float  # m/s (MPC_XY_VEL_MAX)
    acc_xy: float  # m/s^2 (MPC_ACC_HOR)
    acc_dn: float  # m/s^2 (MPC_ACC_DOWN_MAX)
    jerk: float  # m/s^3 (MPC_JERK_AUTO)
    traj_p: float  # turn acceleration as a fraction of acc_xy (MPC_XY_TRAJ_P)
    err_max_xy: float  # m (MPC_XY_ERR_MAX; 0: no time stretch)
    err_max_z: float  # m (MPC_Z_ERR_MAX; 0: no time stretch)
    acc_rad_z: float  # m (NAV_MC_ALT_RAD)


class TrajectoryState(NamedTuple):
    axes: np.ndarray  # (3, AXIS_COLUMNS) N, E, D
    misc: np.ndarray  # (2,) MISC_*


def new_trajectory_state() -> TrajectoryState:
    return TrajectoryState(np.zeros((3, AXIS_COLUMNS)), np.zeros(2))


@njit(cache=True, error_model='numpy', _nrt=False)
def reset_trajectory(tr, pos, vel):
    """Start the trajectory at the vehicle: at rest in acceleration, its velocity and position (NED)."""
    axes = tr.axes
    for i in range(3):
        axes[i, AX_J] = 0.0
        axes[i, AX_A] = 0.0
        axes[i, AX_V] = vel[i]
        axes[i, AX_X] = pos[i]
        axes[i, AX_T1] = 0.0
        axes[i, AX_T2] = 0.0
        axes[i, AX_T3] = 0.0
    tr.misc[MISC_SPEED_PREV] = 0.0
    tr.misc[MISC_VZ_UNSMOOTHED] = 0.0


# --- one axis: minimum-time jerk-limited velocity trajectory (PX4 VelocitySmoothing) ---------------

@njit(cache=True, inline='always', error_model='numpy')
def _saturate_t1(a0, j, t1, a_max):
    """Shorten the jerk phase so the acceleration stays within +-a_max (j signed)."""
    a1 = a0 + j * t1
    if a1 > a_max:
        return (a_max - a0) / j
    if a1 < -a_max:
        return (-a_max - a0) / j
    return t1


@njit(cache=True, inline='always', error_model='numpy')
def _t1_min_time(a0, dv, j, a_max):
    delta = 2.0 * a0 * a0 + 4.0 * j * dv
    if delta < 0.0:
        return 0.0
    sq = math.sqrt(delta)
    inv_j = 1.0 / j
    t1p = (-a0 + 0.5 * sq) * inv_j
    t1m = (-a0 - 0.5 * sq) * inv_j
    t1 = 0.0
    if t1p >= 0.0 and a0 * inv_j + t1p >= 0.0:
        t1 = t1p
    elif t1m >= 0.0 and a0 * inv_j + t1m >= 0.0:
        t1 = t1m
    return max(_saturate_t1(a0, j, t1, a_max), 0.0)


@njit(cache=True, inline='always', error_model='numpy')
def _t1_given_total(total, a0, dv, j, a_max):
    delta = total * total * j * j + 2.0 * total * a0 * j - a0 * a0 - 4.0 * j * dv
    if delta < 0.0:
        return 0.0
    sq = math.sqrt(delta)
    b = j * total - a0
    inv = -0.5 / j
    t1p = max((-b + sq) * inv, 0.0)
    t1m = max((-b - sq) * inv, 0.0)
    t1 = 0.0
    a0_j = a0 / j
    t3p = a0_j + t1p
    t3m = a0_j + t1m
    if t3p >= 0.0 and t1p + t3p <= total:
        t1 = t1p
    elif t3m >= 0.0 and t1m + t3m <= total:
        t1 = t1m
    return _saturate_t1(a0, j, t1, a_max)


@njit(cache=True, inline='always', error_model='numpy')
def plan_axis(axes, i, vel_sp):
    """Plan from the axis's current state to the velocity vel_sp (clamped to +-AX_VMAX) in minimum time."""
    v_sp = min(max(vel_sp, -axes[i, AX_VMAX]), axes[i, AX_VMAX])
    axes[i, AX_T] = 0.0
    axes[i, AX_A0] = axes[i, AX_A]
    axes[i, AX_V0] = axes[i, AX_V]
    axes[i, AX_X0] = axes[i, AX_X]
    a0, v0, jmax = axes[i, AX_A], axes[i, AX_V], axes[i, AX_JMAX]
    # Direction of the first jerk: towards v_sp from the velocity reached by cancelling a0 at full jerk
    # (in |a0| / jmax, gaining half a0 times that).
    v_zero_acc = v0
    if abs(a0) > _EPS:
        v_zero_acc = v0 + 0.5 * a0 * abs(a0) / jmax
    d = v_sp - v_zero_acc
    direction = 1.0 if d > 0.0 else (-1.0 if d < 0.0 else 0.0)
    if direction == 0.0:
        direction = 1.0 if a0 > 0.0 else (-1.0 if a0 < 0.0 else 0.0)
    axes[i, AX_DIR] = direction
    axes[i, AX_T1] = 0.0
    axes[i, AX_T2] = 0.0
    axes[i, AX_T3] = 0.0
    if direction != 0.0:
        j = direction * jmax
        dv = v_sp - v0
        t1 = _t1_min_time(a0, dv, j, axes[i, AX_AMAX])
        t3 = max(a0 / j + t1, 0.0)
        t2 = 0.0
        den = a0 + j * t1
        if abs(den) > _EPS:
            t2 = (-0.5 * t1 * t1 * j - t1 * t3 * j - t1 * a0 + 0.5 * t3 * t3 * j - t3 * a0 + dv) / den
        axes[i, AX_T1] = t1
        axes[i, AX_T2] = max(t2, 0.0)
        axes[i, AX_T3] = t3


@njit(cache=True, inline='always', error_model='numpy')
def _plan_axis_in(axes, i, vel_sp, total):
    """Re-plan an already planned axis so that it reaches its velocity after ``total`` s."""
    v_sp = min(max(vel_sp, -axes[i, AX_VMAX]), axes[i, AX_VMAX])
    j = axes[i, AX_DIR] * axes[i, AX_JMAX]
    a0 = axes[i, AX_A0]
    t1 = _t1_given_total(total, a0, v_sp - axes[i, AX_V0], j, axes[i, AX_AMAX])
    t3 = max(a0 / j + t1, 0.0)
    axes[i, AX_T1] = t1
    axes[i, AX_T2] = max(total - t1 - t3, 0.0)
    axes[i, AX_T3] = t3


@njit(cache=True, inline='always', error_model='numpy')
def _poly(axes, i, j, a0, v0, x0, t):
    axes[i, AX_J] = j
    axes[i, AX_A] = a0 + j * t
    axes[i, AX_V] = v0 + a0 * t + 0.5 * j * t * t
    axes[i, AX_X] = x0 + v0 * t + 0.5 * a0 * t * t + j * t * t * t / 6.0


@njit(cache=True, inline='always', error_model='numpy')
def advance_axis(axes, i, dt, stretch):
    """Move along the plan by dt * stretch s (jerk phase, constant acceleration, jerk phase, coast)."""
    axes[i, AX_T] += dt * stretch
    rest = axes[i, AX_T]
    j = axes[i, AX_DIR] * axes[i, AX_JMAX]
    t = min(rest, axes[i, AX_T1])
    _poly(axes, i, j, axes[i, AX_A0], axes[i, AX_V0], axes[i, AX_X0], t)
    rest -= t
    if rest > 0.0:
        t = min(rest, axes[i, AX_T2])
        _poly(axes, i, 0.0, axes[i, AX_A], axes[i, AX_V], axes[i, AX_X], t)
        rest -= t
    if rest > 0.0:
        t = min(rest, axes[i, AX_T3])
        _poly(axes, i, -j, axes[i, AX_A], axes[i, AX_V], axes[i, AX_X], t)
        rest -= t
    if rest > 0.0:
        _poly(axes, i, 0.0, 0.0, axes[i, AX_V], axes[i, AX_X], rest)


@njit(cache=True, inline='always', error_model='numpy')
def _synchronise(axes, vn, ve, vd):
    """Stretch the faster axes' plans to end with the slowest one (PX4 timeSynchronization)."""
    longest = 0.0
    k = 0
    for i in range(3):
        total = axes[i, AX_T1] + axes[i, AX_T2] + axes[i, AX_T3]
        if total > longest:
            longest = total
            k = i
    if longest > _EPS:
        for i in range(3):
            if i != k and axes[i, AX_T1] + axes[i, AX_T2] + axes[i, AX_T3] < longest and axes[i, AX_DIR] != 0.0:
                _plan_axis_in(axes, i, vn if i == 0 else (ve if i == 1 else vd), longest)


# --- speed limits from the path (PX4 TrajectoryConstraints / TrajMath) ------------------------------

@njit(cache=True, error_model='numpy', _nrt=False)
def max_speed_from_distance(jerk, accel, distance, final_speed):
    """Largest speed from which the vehicle can still slow to final_speed within distance (m/s).

    Constant deceleration ``accel`` after a delay of 2 accel / jerk (the time to swing the
    acceleration from +accel to -accel): v_f^2 = v^2 - 2 a (d - v 2 a / j), solved for v."""
    b = 4.0 * accel * accel / jerk
    c = -2.0 * accel * distance - final_speed * final_speed
    v = 0.5 * (-b + math.sqrt(b * b - 4.0 * c))
    return max(v, final_speed)


@njit(cache=True, inline='always', error_model='numpy')
def _tan_half_angle(ux, uy, vx, vy):
    """tan(alpha / 2) of the angle alpha between two 2-D vectors (90 deg if either is zero).

    A turn of angle alpha (between the incoming leg and the outgoing one seen backwards) is flown on
    the circle tangent to both legs at distance d from the corner, at sqrt(a d tan(alpha / 2)) for a
    centripetal acceleration a (PX4's computeMaxSpeedInWaypoint). The half-angle identity stands in
    for acos and tan (the same value in a third of the time); alpha stays below pi, as in PX4."""
    nu = ux * ux + uy * uy
    nv = vx * vx + vy * vy
    if nu <= _EPS * _EPS or nv <= _EPS * _EPS:
        return 1.0
    uv = math.sqrt(nu * nv)
    dot = min(max(ux * vx + uy * vy, -uv), uv)
    return math.sqrt((uv - dot) / max(uv + dot, 1e-14 * uv))


@njit(cache=True, inline='always', error_model='numpy')
def _start_speed_xy(sn, se, tn, te, nn, ne, exit_speed, cruise, acc, jerk, turn_acc, acc_rad):
    """Horizontal speed allowed at s on the way to t, to fly the corner at t towards n (then exit_speed)."""
    tnx, tny = tn - nn, te - ne
    d_tn2 = tnx * tnx + tny * tny
    at_target = 0.0
    if d_tn2 > 1e-6 and d_tn2 >= acc_rad * acc_rad:  # a next leg that starts outside the acceptance circle
        t = _tan_half_angle(tn - sn, te - se, tnx, tny)
        at_target = min(math.sqrt(turn_acc * acc_rad * t), exit_speed, cruise)  # speed on the turn's circle
    d_st = math.sqrt((sn - tn) ** 2 + (se - te) ** 2)
    return min(cruise, max_speed_from_distance(jerk, acc, d_st, at_target))


@njit(cache=True, inline='always', error_model='numpy')
def _max_speed_xy(axes, wp, cruise, lim, acc_rad):
    pn, pe = axes[0, AX_X], axes[1, AX_X]
    acc, jerk = axes[0, AX_AMAX], axes[0, AX_JMAX]
    turn_acc = lim.traj_p * acc
    # Backwards along (trajectory, target, next): the next leg ends at rest.
    exit_speed = _start_speed_xy(wp[1, 0], wp[1, 1], wp[2, 0], wp[2, 1], wp[2, 0], wp[2, 1], 0.0,
                                 cruise, acc, jerk, turn_acc, acc_rad)
    return _start_speed_xy(pn, pe, wp[1, 0], wp[1, 1], wp[2, 0], wp[2, 1], exit_speed,
                           cruise, acc, jerk, turn_acc, acc_rad)


@njit(cache=True, inline='always', error_model='numpy')
def _max_speed_z(axes, wp, lim):
    pz = axes[2, AX_X]
    arrival = 0.0
    if abs(wp[1, 2] - wp[2, 2]) > 0.001:
        # PX4 measures this turn in the plane (horizontal distance from the origin, down).
        s_h = math.sqrt(axes[0, AX_X] ** 2 + axes[1, AX_X] ** 2)
        t_h = math.sqrt(wp[1, 0] ** 2 + wp[1, 1] ** 2)
        n_h = math.sqrt(wp[2, 0] ** 2 + wp[2, 1] ** 2)
        t = _tan_half_angle(t_h - s_h, wp[1, 2] - pz, t_h - n_h, wp[1, 2] - wp[2, 2])
        arrival = min(math.sqrt(axes[2, AX_AMAX] * lim.acc_rad_z * t), axes[2, AX_VMAX])
    return min(axes[2, AX_VMAX], max_speed_from_distance(axes[2, AX_JMAX], axes[2, AX_AMAX], abs(wp[1, 2] - pz),
                                                         arrival))


@njit(cache=True, inline='always', error_model='numpy')
def _turning(axes, tn, te, acc_rad):
    """PX4: turning while the trajectory moves (> 0.2 m/s) more than ~11 deg off the target's direction,
    outside the acceptance radius (compared squared: no square roots in the step)."""
    vn, ve = axes[0, AX_V], axes[1, AX_V]
    dn, de = tn - axes[0, AX_X], te - axes[1, AX_X]
    sv2 = vn * vn + ve * ve
    sd2 = dn * dn + de * de
    if sv2 <= 0.04 or sd2 <= acc_rad * acc_rad:
        return False
    dot = vn * dn + ve * de
    return dot < 0.0 or dot * dot < 0.98 * 0.98 * sv2 * sd2


@njit(cache=True, inline='always', error_model='numpy')
def _aim_point(axes, wp, acc_rad, turning):
    """The target, or while turning the L1 point on the leg previous -> target (PX4 L1-style guidance)."""
    tn, te, td = wp[1, 0], wp[1, 1], wp[1, 2]
    if not turning:
        return tn, te, td
    lx, ly, lz = tn - wp[0, 0], te - wp[0, 1], td - wp[0, 2]
    if math.isnan(lz):
        lz = 0.0
    leg = math.sqrt(lx * lx + ly * ly + lz * lz)
    if leg <= _EPS:
        return tn, te, td
    ux, uy, uz = lx / leg, ly / leg, lz / leg
    px, py = axes[0, AX_X] - wp[0, 0], axes[1, AX_X] - wp[0, 1]
    pz = 0.0 if lz == 0.0 else axes[2, AX_X] - wp[0, 2]
    along = px * ux + py * uy + pz * uz
    if along >= leg:  # past the target: aim at it rather than further along the extended leg
        return tn, te, td
    cx, cy, cz = px - along * ux, py - along * uy, pz - along * uz
    cross = math.sqrt(cx * cx + cy * cy + cz * cz)
    l1 = max(acc_rad, _L1_MIN_M)
    ahead = along + (math.sqrt(l1 * l1 - cross * cross) if l1 > cross else 0.0)
    return wp[0, 0] + ahead * ux, wp[0, 1] + ahead * uy, (td if lz == 0.0 else wp[0, 2] + ahead * uz)


@njit(cache=True, inline='always', error_model='numpy')
def _stretch(err, vel_traj_dot, err_max):
    """Slow the trajectory's clock while it leads the vehicle and moves away from it."""
    if err_max > _EPS and vel_traj_dot >= 0.0:
        return 1.0 - min(max(err / err_max, 0.0), 1.0)
    return 1.0


@njit(cache=True, error_model='numpy', _nrt=False)
def smooth_setpoints(tr, pos, wp, vel_ff, goal, lim, dt, pos_sp, vel_sp, acc_sp):
    """One step of the trajectory towards the navigator's goal; writes pos_sp, vel_sp, acc_sp (3,) NED.

    wp: (3, 3) previous waypoint, target, next waypoint (NED, m; target z NaN: vertical speed is
    vel_ff[2]); vel_ff (3,): feed-forward velocity added to the path's (NaN: none); goal: GOAL_*.
    """
    axes = tr.axes
    # Constraints for this step (PX4 _updateTrajConstraints): climbing or descending after last step's plan.
    up = tr.misc[MISC_VZ_UNSMOOTHED] < 0.0
    for i in range(3):
        axes[i, AX_JMAX] = lim.jerk
    for i in range(2):
        axes[i, AX_AMAX] = lim.acc_xy
        axes[i, AX_VMAX] = lim.vel_max_xy
    axes[2, AX_AMAX] = goal[GOAL_ACC_UP] if up else lim.acc_dn
    axes[2, AX_VMAX] = goal[GOAL_UP] if up else goal[GOAL_DN]
    if up and goal[GOAL_PIN_Z] > 0.0:
        axes[2, AX_X] = pos[2]
    cruise = goal[GOAL_CRUISE]
    acc_rad = goal[GOAL_ACC_RAD]

    # --- unsmoothed velocity towards the target, limited by the path ahead
    turning = _turning(axes, wp[1, 0], wp[1, 1], acc_rad)
    an, ae, ad = _aim_point(axes, wp, acc_rad, turning)
    xy_speed = _max_speed_xy(axes, wp, cruise, lim, acc_rad)
    if turning:
        xy_speed = min(tr.misc[MISC_SPEED_PREV], xy_speed)  # hold the speed through the turn
    else:
        tr.misc[MISC_SPEED_PREV] = xy_speed
    dn, de = an - axes[0, AX_X], ae - axes[1, AX_X]
    if math.isnan(wp[1, 2]):  # horizontal path only; the vertical speed is the feed-forward's
        h = math.sqrt(dn * dn + de * de)
        k = xy_speed / h if h > _EPS else 0.0
        vn, ve, vd = dn * k, de * k, 0.0
    else:
        dd = ad - axes[2, AX_X]
        z_speed = _max_speed_z(axes, wp, lim)
        n = math.sqrt(dn * dn + de * de + dd * dd)
        k = math.sqrt(xy_speed * xy_speed + z_speed * z_speed) / n if n > _EPS else 0.0
        vn, ve, vd = dn * k, de * k, dd * k
        # One 3-D direction scaled to fit both limits: the slower axis sets the pace of the other, except
        # that a limit and a component both under _CLAMP_SMALL_M_S scale that component alone (PX4).
        h = math.sqrt(vn * vn + ve * ve)
        if h > xy_speed and h > _EPS:
            k = xy_speed / h
            vn, ve = vn * k, ve * k
            if xy_speed >= _CLAMP_SMALL_M_S or h >= _CLAMP_SMALL_M_S:
                vd *= k
        vz = abs(vd)
        if vz > z_speed and vz > _EPS:
            k = z_speed / vz
            vd *= k
            if z_speed >= _CLAMP_SMALL_M_S or vz >= _CLAMP_SMALL_M_S:
                vn, ve = vn * k, ve * k
    if not math.isnan(vel_ff[0]):
        vn += vel_ff[0]
    if not math.isnan(vel_ff[1]):
        ve += vel_ff[1]
    if not math.isnan(vel_ff[2]):
        vd += vel_ff[2]
    tr.misc[MISC_VZ_UNSMOOTHED] = vd

    # --- time stretch while the vehicle lags, then plan, synchronise and advance each axis
    en, ee = axes[0, AX_X] - pos[0], axes[1, AX_X] - pos[1]
    s_xy = _stretch(math.sqrt(en * en + ee * ee), en * axes[0, AX_V] + ee * axes[1, AX_V], lim.err_max_xy)
    ez = axes[2, AX_X] - pos[2]
    s_z = _stretch(abs(ez), ez * axes[2, AX_V], lim.err_max_z)
    plan_axis(axes, 0, vn)
    plan_axis(axes, 1, ve)
    plan_axis(axes, 2, vd)
    _synchronise(axes, vn, ve, vd)
    for i in range(3):
        advance_axis(axes, i, dt, s_z if i == 2 else s_xy)
        pos_sp[i] = axes[i, AX_X]
        vel_sp[i] = axes[i, AX_V]
        acc_sp[i] = axes[i, AX_A]


@njit(cache=True, error_model='numpy', _nrt=False)
def limit_yaw_rate(yaw_prev, yaw_target, rate_max, dt):
    """The yaw setpoint moved from yaw_prev towards yaw_target by at most rate_max * dt (rad, wrapped)."""
    step = rate_max * dt
    return _wrap_pi(yaw_prev + min(max(_wrap_pi(yaw_target - yaw_prev), -step), step))


@njit(cache=True, inline='always', error_model='numpy')
def _wrap_pi(a):
    """a wrapped into [-pi, pi); the usual |a| < 3 pi without a floating-point modulo."""
    if a >= 3.0 * math.pi or a < -3.0 * math.pi:
        return (a + math.pi) % (2.0 * math.pi) - math.pi
    if a >= math.pi:
        return a - 2.0 * math.pi
    if a < -math.pi:
        return a + 2.0 * math.pi
    return a
