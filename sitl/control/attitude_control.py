"""Attitude control, PX4 ``AttitudeControl`` semantics: quaternion error -> body rate setpoint.

Roll and pitch (the thrust direction) are prioritised over yaw through the
reduced-attitude construction, weighted by ``MC_YAW_WEIGHT``. Rates in rad/s, body FRD.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sitl.jit import njit

from sitl.frames import quat_body_z, quat_conj, quat_from_two_vectors, quat_mul


class AttitudeGains(NamedTuple):
    p: np.ndarray  # (3,) roll, pitch, yaw, 1/s
    yaw_weight: float  # MC_YAW_WEIGHT
    rate_max: np.ndarray  # (3,) rate setpoint limits, rad/s


@njit(cache=True, _nrt=False, inline="always")
def attitude_control(q, q_sp, gains, rate_sp):
    """Write the body-rate setpoint (3,) for attitude q toward q_sp (both [w,x,y,z], body->NED)."""
    e_z = quat_body_z(q)
    e_z_d = quat_body_z(q_sp)
    qd_red = quat_from_two_vectors(e_z, e_z_d)
    if abs(qd_red[1]) > 1.0 - 1e-5 or abs(qd_red[2]) > 1.0 - 1e-5:
        # Thrust directions opposite: the reduced attitude is undefined, use the full one.
        qd_red = (q_sp[0], q_sp[1], q_sp[2], q_sp[3])
    else:
        qd_red = quat_mul(qd_red, q)
    q_mix = quat_mul(quat_conj(qd_red), q_sp)
    mix_w, mix_z = (-q_mix[0], -q_mix[3]) if q_mix[0] < 0.0 else (q_mix[0], q_mix[3])
    w = min(max(mix_w, -1.0), 1.0)
    z = min(max(mix_z, -1.0), 1.0)
    yw = gains.yaw_weight
    qy = (math.cos(yw * math.acos(w)), 0.0, 0.0, math.sin(yw * math.asin(z)))
    qd = quat_mul(qd_red, qy)
    qe = quat_mul(quat_conj(q), qd)
    sgn = 1.0 if qe[0] >= 0.0 else -1.0
    # Yaw gain is divided by the yaw weight so that the weight only sets priority (PX4).
    gain_p = gains.p
    gy = gain_p[2] / yw if yw > 1e-4 else gain_p[2]
    g = (gain_p[0], gain_p[1], gy)
    rate_max = gains.rate_max
    for i in range(3):
        r = 2.0 * sgn * qe[i + 1] * g[i]
        rate_sp[i] = min(max(r, -rate_max[i]), rate_max[i])
