"""Frames and rotations used at every boundary of the simulation core.

Conventions (the same as PX4):
- world frame: local NED (x north, y east, z down), origin at home on the ground;
- body frame: FRD (x forward, y right, z down);
- quaternions are Hamilton, ordered [w, x, y, z], rotating body FRD -> world NED;
- Euler angles are roll, pitch, yaw (rad) of the z-y-x sequence.

Mission files and the paper use a z-up local frame (ENU: x east, y north, z up);
conversions happen only here.
"""
from __future__ import annotations

import math

import numpy as np
from sitl.jit import njit


@njit(cache=True, fastmath=False, _nrt=False)
def quat_mul(a, b):
    """Hamilton product a*b of two [w, x, y, z] quaternions (arrays or 4-tuples), as a 4-tuple."""
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


@njit(cache=True, _nrt=False)
def quat_conj(q):
    """Conjugate of a [w, x, y, z] quaternion, as a 4-tuple."""
    return q[0], -q[1], -q[2], -q[3]


@njit(cache=True, _nrt=False, inline="always")
def quat_to_dcm(q, out):
    """Rotation matrix body -> world of unit quaternion q, written into out (3x3)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, _nrt=False)
def quat_body_z(q):
    """Third column of the body->world DCM: the body z axis in world coordinates, as a 3-tuple."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, _nrt=False)
def quat_from_two_vectors(src, dst):
    """Shortest rotation taking unit vector src onto unit vector dst, as a 4-tuple."""
    cr0 = src[1] * dst[2] - src[2] * dst[1]
    cr1 = src[2] * dst[0] - src[0] * dst[2]
    cr2 = src[0] * dst[1] - src[1] * dst[0]
    dt = src[0] * dst[0] + src[1] * dst[1] + src[2] * dst[2]
    if dt < -1.0 + 1e-9:
        # Antiparallel: rotate by pi about any axis perpendicular to src.
        if abs(src[0]) < 0.9:
            a0, a1, a2 = 0.0, -src[2], src[1]
        else:
            a0, a1, a2 = src[2], 0.0, -src[0]
        n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        return 0.0, a0 / n, a1 / n, a2 / n
    w = 1.0 + dt
    n = math.sqrt(w ** 2 + cr0 ** 2 + cr1 ** 2 + cr2 ** 2)
    return w / n, cr0 / n, cr1 / n, cr2 / n


@njit(cache=True)
def quat_from_euler(roll, pitch, yaw):
    cr, sr = math.cos(roll * 0.5), math.sin(roll * 0.5)
    cp, sp = math.cos(pitch * 0.5), math.sin(pitch * 0.5)
    cy, sy = math.cos(yaw * 0.5), math.sin(yaw * 0.5)
    out = np.empty(4)
    out[0] = cr * cp * cy + sr * sp * sy
    out[1] = sr * cp * cy - cr * sp * sy
    out[2] = cr * sp * cy + sr * cp * sy
    out[3] = cr * cp * sy - sr * sp * cy
    return out


@njit(cache=True, _nrt=False, inline="always")
def quat_to_yaw(q):
    """Heading (rad) of the z-y-x sequence, without roll and pitch."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@njit(cache=True, _nrt=False, inline="always")
def quat_to_euler(q):
    """(roll, pitch, yaw) in rad, z-y-x sequence."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    pitch = math.asin(s)
    return roll, pitch, quat_to_yaw(q)


@njit(cache=True)
def tilt_cos(q):
    """cos of the angle between body z and world z (1 = level)."""
    return 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])


def enu_to_ned(p_enu) -> np.ndarray:
    """Local ENU (x east, y north, z up) -> local NED (x north, y east, z down)."""
    p = np.asarray(p_enu, dtype=float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], axis=-1)


def ned_to_enu(p_ned) -> np.ndarray:
    p = np.asarray(p_ned, dtype=float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], axis=-1)


EARTH_RADIUS_M = 6378137.0


def latlon_to_ned(lat_deg, lon_deg, alt_m, home_lat_deg, home_lon_deg, home_alt_m) -> np.ndarray:
    """Azimuthal equidistant projection about home (what PX4's map_projection uses)."""
    lat0, lon0 = math.radians(home_lat_deg), math.radians(home_lon_deg)
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    cos_c = math.sin(lat0) * math.sin(lat) + math.cos(lat0) * math.cos(lat) * math.cos(lon - lon0)
    cos_c = max(-1.0, min(1.0, cos_c))
    c = math.acos(cos_c)
    k = 1.0 if abs(c) < 1e-12 else c / math.sin(c)
    north = k * (math.cos(lat0) * math.sin(lat) - math.sin(lat0) * math.cos(lat) * math.cos(lon - lon0)) * EARTH_RADIUS_M
    east = k * math.cos(lat) * math.sin(lon - lon0) * EARTH_RADIUS_M
    return np.array([north, east, -(alt_m - home_alt_m)])


def ned_to_latlon(north_m, east_m, home_lat_deg, home_lon_deg) -> tuple[float, float]:
    """Inverse of :func:`latlon_to_ned` (horizontal part)."""
    lat0, lon0 = math.radians(home_lat_deg), math.radians(home_lon_deg)
    x, y = north_m / EARTH_RADIUS_M, east_m / EARTH_RADIUS_M
    c = math.hypot(x, y)
    if c < 1e-15:
        return home_lat_deg, home_lon_deg
    sin_c, cos_c = math.sin(c), math.cos(c)
    lat = math.asin(cos_c * math.sin(lat0) + x * sin_c * math.cos(lat0) / c)
    lon = lon0 + math.atan2(y * sin_c, c * math.cos(lat0) * cos_c - x * math.sin(lat0) * sin_c)
    return math.degrees(lat), math.degrees(lon)
