"""Control allocation: rotor geometry -> effectiveness matrix -> motor commands.

As in PX4's control_allocator, the geometry step is a pure function (effectiveness
from ``CA_ROTORn_PX/PY/KM``) separate from the allocation algorithm
(pseudo-inverse with sequential desaturation). For the paper's '+' layout the
effectiveness is the paper's mixer matrix A (section 'Mixer and thrust/torque
mapping') and the allocation its inverse A^-1, up to the normalisation below.

Units: motor command u_i in [0, 1] is normalised rotor thrust (thrust ∝ ω², the
paper's T_i = C_T ω_i²; the motor model sets ω_i = ω_max √u_i). Torques are
normalised too: a roll/pitch/yaw command of ±1 uses the full differential range.
"""
from __future__ import annotations

import math

import numpy as np
from sitl.jit import njit


def effectiveness_matrix(px, py, km, ct=None) -> np.ndarray:
    """Body moments (roll, pitch, yaw) and thrust per unit rotor thrust, shape (4, n).

    Rows: roll = -py*T (N m per N), pitch = px*T, yaw = km*T (reaction torque,
    km > 0 for a counter-clockwise rotor seen from above), collective = T (N per N).
    Body frame FRD; each rotor thrusts along -z body.
    """
    px, py, km = (np.asarray(a, dtype=float) for a in (px, py, km))
    ct = np.ones_like(px) if ct is None else np.asarray(ct, dtype=float)
    return np.vstack([-py * ct, px * ct, km * ct, ct])


def allocation_matrix(effectiveness: np.ndarray) -> np.ndarray:
    """Normalised pseudo-inverse, shape (n, 4): u = M @ [roll, pitch, yaw, thrust].

    Columns of roll/pitch/yaw are scaled as PX4 normalises them (column norm over
    sqrt(n/2)), the thrust column so that a collective command c gives u_i = c on a
    symmetric vehicle.
    """
    m = np.linalg.pinv(effectiveness)
    n = m.shape[0]
    out = m.copy()
    for j in range(3):
        norm = np.linalg.norm(m[:, j])
        if norm > 1e-12:
            out[:, j] = m[:, j] / (norm / math.sqrt(n / 2.0))
    tmax = np.max(np.abs(m[:, 3]))
    if tmax > 1e-12:
        out[:, 3] = m[:, 3] / tmax
    return out


@njit(cache=True, _nrt=False, inline="always")
def _low_high(u):
    """Least and greatest entry of u, NaN if u holds one (as ndarray.min/max; no error path, so no NRT)."""
    lo = hi = u[0]
    if math.isnan(lo):
        return lo, lo
    for i in range(1, u.shape[0]):
        v = u[i]
        if math.isnan(v):
            return v, v
        if v < lo:
            lo = v
        if v > hi:
            hi = v
    return lo, hi


@njit(cache=True, _nrt=False, inline="always")
def allocate(torque_sp, thrust_sp, mix, u, sat_pos, sat_neg):
    """Motor commands u (n,) in [0, 1] from normalised torque (3,) and collective thrust.

    Sequential desaturation (PX4, airmode off): roll/pitch with thrust first
    (collective shifted, then roll/pitch scaled if the spread exceeds the range),
    then yaw, reduced until it fits. sat_pos/sat_neg (3,) report per axis whether
    the allocator could not increase/decrease that torque (for rate-loop anti-windup).
    """
    n = mix.shape[0]
    for i in range(n):
        u[i] = (mix[i, 0] * torque_sp[0] + mix[i, 1] * torque_sp[1]) + mix[i, 3] * thrust_sp
    lo, hi = _low_high(u)
    if hi - lo > 1.0:
        # Not even roll/pitch fit: scale them into the range, keep the spread centred.
        k = 1.0 / (hi - lo)
        c = 0.5 * (hi + lo)
        for i in range(n):
            u[i] = (u[i] - c) * k + c
        lo, hi = _low_high(u)
    if hi > 1.0:
        for i in range(n):
            u[i] -= hi - 1.0
    elif lo < 0.0:
        for i in range(n):
            u[i] -= lo
    # Add as much yaw as fits.
    k = 1.0
    for i in range(n):
        yw = mix[i, 2] * torque_sp[2]
        if yw > 1e-12:
            k = min(k, (1.0 - u[i]) / yw)
        elif yw < -1e-12:
            k = min(k, -u[i] / yw)
    k = max(k, 0.0)
    for i in range(n):
        u[i] = min(max(u[i] + k * (mix[i, 2] * torque_sp[2]), 0.0), 1.0)
    for j in range(3):
        sat_pos[j] = False
        sat_neg[j] = False
    eps = 1e-6
    for i in range(n):
        at_hi = u[i] >= 1.0 - eps
        at_lo = u[i] <= eps
        if not (at_hi or at_lo):
            continue
        for j in range(3):
            m = mix[i, j]
            if abs(m) < 1e-9:
                continue
            if (at_hi and m > 0.0) or (at_lo and m < 0.0):
                sat_pos[j] = True
            else:
                sat_neg[j] = True
    if k < 1.0:
        if torque_sp[2] > 0.0:
            sat_pos[2] = True
        elif torque_sp[2] < 0.0:
            sat_neg[2] = True
