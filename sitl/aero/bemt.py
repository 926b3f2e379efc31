"""Blade element momentum theory (BEMT) for a rotor in axial flight.

Per annulus the inflow angle phi is solved so that blade-element loads and
momentum balance agree (paper appendix A: T = 2 rho A v (V + v) per annulus, dT
and dQ from CL, CD). Conventions: ``rpm`` >= 0 spins the rotor in its working
sense; ``v_axial_m_s`` is the axial freestream through the disc, positive in
climb (air arrives from the side the thrust points to); thrust is positive
along the thrust axis, torque positive when it resists the rotation.

The one-dimensional residual (derivation in sitl/aero/README.md) is

    r(phi) = sin(phi) - mu - s sqrt|q| f(s mu / sqrt|q|)

with q = sigma' Cn / (4F), s = sign(q), mu = V / W, W = Omega r (1 - a') / cos(phi),
a' the swirl factor of ``swirl_factor``, F the Prandtl tip x hub factor, and f the
rotor's universal induced-velocity curve v/v_h as a function of V/v_h, written in
the frame of the local thrust:

- V/v_h >= 0 (climb, and the windmill state read with the thrust reversed):
  momentum theory, f = -x/2 + sqrt(x^2/4 + 1);
- -0.3 <= V/v_h < 0 (slow descent): the same normal-working-state curve continued,
  so f and its slope are continuous through hover (measured induced velocities
  follow it there; the vortex-ring state sets in around V/v_h ~ -0.3 to -0.5);
- -2 < V/v_h < -0.3 (vortex-ring and turbulent-wake states), where momentum theory
  has no valid solution: the empirical fit of measured induced velocities
  (Leishman, Principles of Helicopter Aerodynamics, 2nd ed., sec. 2.14),
  shifted linearly so that it meets both momentum branches continuously, and
  entered by a C1 blend from the normal working state over -1 < V/v_h < -0.3;
- V/v_h <= -2 (windmill-brake state): momentum theory, f = -x/2 - sqrt(x^2/4 - 1).

So f is C1 from climb into descent down to V/v_h = -2, and dT/dV is continuous at
V = 0. Deeper descent runs through the empirical curve: the answer is finite and
continuous but only as good as a mean-inflow correlation. The
Reynolds number of each section uses W = Omega r / |cos phi| (swirl neglected
there only). ``rpm <= 0`` returns zeros: a stopped rotor's drag belongs to the
airframe drag model.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sitl.jit import njit

from sitl.aero.geometry import Rotor, load_rotor
from sitl.aero.polars import polar_cl_cd
from sitl.errors import ParamError
from sitl.units import rpm_to_rad_s

__all__ = ["BemtResult", "Rotor", "bemt_solve", "bemt_sweep", "bemt_annuli", "load_rotor", "RHO_SEA_LEVEL"]

RHO_SEA_LEVEL = 1.225  # kg/m^3, ISA sea level (paper appendix)
MU_AIR_PA_S = 1.789e-5  # dynamic viscosity of air at 15 degC (ISA)

# Empirical induced-velocity polynomial in the vortex-ring / turbulent-wake states (Leishman).
_K0, _K1, _K2, _K3, _K4 = 1.15, -1.125, -1.372, -1.718, -0.655
_P_AT_M2 = _K0 - 2.0 * _K1 + 4.0 * _K2 - 8.0 * _K3 + 16.0 * _K4
# Slow descent (Leishman sec. 2.14: the vortex-ring state sets in around V/v_h ~ -0.3 to -0.5): momentum
# theory's normal working state holds down to _X_NWS_END, then a smoothstep blend reaches the
# empirical curve at _X_VRS_START, so value and slope are continuous (the raw fit's slope at hover,
# -1.11, would give thrust falling in slow descent at fixed rpm, opposite to the climb side).
_X_NWS_END = -0.3
_X_VRS_START = -1.0

# Inflow-angle scan: 2 _N_SCAN intervals over (-pi/2, pi/2), dense near 0 (hover
# tips) and near +-pi/2 (windmilling at low rpm).
_N_SCAN = 24
_MAX_ITER = 80
# Bounds of the tangential induction factor a' (see swirl_factor).
A_SWIRL_MIN = -0.5
A_SWIRL_MAX = 0.5

# Annulus status codes returned by bemt_annuli.
STATUS_SOLVED = 0
STATUS_FALLBACK = 1  # no bracket found (not expected): no-induction inflow used
STATUS_IDLE = 2  # rpm <= 0
STATUS_ELASTIC_UNCONVERGED = 3  # blade thrust / wash-in iteration did not settle
_MAX_ELASTIC_ITER = 40


class BemtResult(NamedTuple):
    """Rotor loads. CT = T/(rho n^2 D^4), CQ = Q/(rho n^2 D^5), CP = P/(rho n^3 D^5), n rev/s."""

    thrust_N: float
    torque_Nm: float
    power_W: float
    CT: float
    CQ: float
    CP: float


@njit(cache=True)
def inflow_ratio(x):
    """Universal induced-velocity curve v/v_h of x = V/v_h (module docstring)."""
    if x >= 0.0:
        return 1.0 / (0.5 * x + math.sqrt(0.25 * x * x + 1.0))
    if x <= -2.0:
        return 1.0 / (-0.5 * x + math.sqrt(max(0.25 * x * x - 1.0, 0.0)))
    normal = -0.5 * x + math.sqrt(0.25 * x * x + 1.0)  # both terms > 0 here: no cancellation
    if x >= _X_NWS_END:
        return normal
    p = _K0 + x * (_K1 + x * (_K2 + x * (_K3 + x * _K4)))
    empirical = p - (_K0 - 1.0) * (1.0 + 0.5 * x) - (_P_AT_M2 - 1.0) * (-0.5 * x)
    if x <= _X_VRS_START:
        return empirical
    t = (_X_NWS_END - x) / (_X_NWS_END - _X_VRS_START)
    return normal + t * t * (3.0 - 2.0 * t) * (empirical - normal)


@njit(cache=True)
def _prandtl(blades, r, radius, hub, abs_sin_phi):
    s = max(abs_sin_phi, 1e-9)
    f = 0.5 * blades * (radius - r) / (r * s)
    loss = 2.0 / math.pi * math.acos(min(math.exp(-f), 1.0))
    if hub > 0.0:
        fh = 0.5 * blades * (r - hub) / (hub * s)
        loss *= 2.0 / math.pi * math.acos(min(math.exp(-fh), 1.0))
    return max(loss, 1e-6)


@njit(cache=True)
def swirl_factor(kp_num, kp_den):
    """Tangential induction a' = kp / (1 + kp), kp = kp_num / kp_den, held in [A_SWIRL_MIN, A_SWIRL_MAX].

    Momentum theory's swirl grows without bound where the blade barely moves
    (Omega r << V): there it would make the air turn faster than the blade.
    Holding a' inside fixed bounds keeps the residual continuous and finite.
    """
    if kp_den == 0.0:
        if kp_num > 0.0:
            return A_SWIRL_MAX
        if kp_num < 0.0:
            return A_SWIRL_MIN
        return 0.0
    kp = kp_num / kp_den
    if kp >= A_SWIRL_MAX / (1.0 - A_SWIRL_MAX):
        return A_SWIRL_MAX
    if kp <= A_SWIRL_MIN / (1.0 - A_SWIRL_MIN):
        return A_SWIRL_MIN
    return kp / (1.0 + kp)


@njit(cache=True)
def _annulus_eval(phi, k, rotor, omega_r, lam, rho, mu_air, dtwist):
    """Residual at inflow angle phi of annulus k, pitch raised by dtwist rad; (residual, cn, ct, W m/s)."""
    sp = math.sin(phi)
    cp = math.cos(phi)
    r = rotor.r_m[k]
    chord = rotor.chord_m[k]
    sigma = rotor.blades * chord / (2.0 * math.pi * r)
    abs_cp = max(abs(cp), 1e-12)
    w_est = omega_r / abs_cp
    cl, cd = polar_cl_cd(rotor.polars, rotor.airfoil[k], rotor.twist_rad[k] + dtwist - phi,
                         rho * w_est * chord / mu_air)
    cn = cl * cp - cd * sp
    ct = cl * sp + cd * cp
    loss = _prandtl(rotor.blades, r, rotor.radius_m, rotor.hub_radius_m, abs(sp))
    a_swirl = swirl_factor(sigma * ct, 4.0 * loss * abs(sp) * abs_cp)
    w = omega_r * (1.0 - a_swirl) / abs_cp
    mu = lam * abs_cp / (1.0 - a_swirl)  # V / W
    # Paper appendix A, T = 2 rho A v (V + v) per annulus with Prandtl's F, equated to the
    # blade-element dT: (V + v) v = W^2 q.
    q = sigma * cn / (4.0 * loss)
    if q == 0.0:
        v_over_w = 0.0
    else:
        sq = math.sqrt(abs(q))
        s = 1.0 if q > 0.0 else -1.0
        v_over_w = s * sq * inflow_ratio(s * mu / sq)
    return sp - mu - v_over_w, cn, ct, w


@njit(cache=True)
def _scan_node(i):
    """Scan node i in [0, 2 _N_SCAN] over (-pi/2, pi/2), Chebyshev-clustered at 0 and at +-pi/2."""
    j = i - _N_SCAN
    if j == 0:
        return 0.0
    sign = 1.0 if j > 0 else -1.0
    j = abs(j)
    if j == _N_SCAN:
        return sign * (0.5 * math.pi - 1e-9)
    return sign * 0.25 * math.pi * (1.0 - math.cos(math.pi * j / _N_SCAN))


@njit(cache=True)
def _solve_annulus(k, rotor, omega, v_axial, rho, mu_air, dtwist):
    """Inflow angle of annulus k: (phi, status).

    The residual is continuous on (-pi/2, pi/2), positive at +pi/2 and
    negative at -pi/2, so a root always exists. Where there are several (the
    vortex-ring state's fold, post-stall), the one with the largest phi is
    taken: the branch that continues the hover solution into descent. The scan
    therefore runs down from +pi/2 and stops at the first sign change.
    """
    omega_r = omega * rotor.r_m[k]
    lam = v_axial / omega_r
    b = _scan_node(2 * _N_SCAN)
    fb, _, _, _ = _annulus_eval(b, k, rotor, omega_r, lam, rho, mu_air, dtwist)
    a = b
    fa = fb
    found = False
    for i in range(2 * _N_SCAN - 1, -1, -1):
        a = _scan_node(i)
        fa, _, _, _ = _annulus_eval(a, k, rotor, omega_r, lam, rho, mu_air, dtwist)
        if fa == 0.0:
            return a, STATUS_SOLVED
        if (fa > 0.0) != (fb > 0.0):
            found = True
            break
        b = a
        fb = fa
    if not found:
        return math.atan2(v_axial, omega_r), STATUS_FALLBACK
    # Illinois false position inside the bracket [a, b].
    for _ in range(_MAX_ITER):
        if fb == 0.0 or abs(b - a) < 1e-13:
            break
        c = b - fb * (b - a) / (fb - fa)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        fc, _, _, _ = _annulus_eval(c, k, rotor, omega_r, lam, rho, mu_air, dtwist)
        if (fc > 0.0) != (fb > 0.0):
            a = b
            fa = fb
        else:
            fa *= 0.5  # Illinois: halve the retained end's value so it cannot stall
        b = c
        fb = fc
    return b, STATUS_SOLVED


@njit(cache=True)
def _elastic_twist(rotor, k, blade_thrust_N):
    """Wash-in of annulus k (rad): kappa T_blade, scaled linearly from 0 at the hub to 1 at the tip."""
    span = (rotor.r_m[k] - rotor.hub_radius_m) / (rotor.radius_m - rotor.hub_radius_m)
    return rotor.elastic_twist_rad_per_N * blade_thrust_N * span


@njit(cache=True)
def _blade_pass(rotor, omega, v_axial, rho, mu_air, blade_thrust_N, d_thrust, d_torque, phi_out, w_out,
                twist_out, status):
    """Solve every annulus with the wash-in of a blade carrying blade_thrust_N; return the resulting blade thrust."""
    total = 0.0
    for k in range(rotor.r_m.shape[0]):
        dtwist = _elastic_twist(rotor, k, blade_thrust_N)
        phi, st = _solve_annulus(k, rotor, omega, v_axial, rho, mu_air, dtwist)
        omega_r = omega * rotor.r_m[k]
        _, cn, ct, w = _annulus_eval(phi, k, rotor, omega_r, v_axial / omega_r, rho, mu_air, dtwist)
        # Paper appendix A: dT, dQ = 1/2 rho U_rel^2 c C dr per blade (C = Cn, Ct r).
        load = 0.5 * rho * w * w * rotor.chord_m[k] * rotor.dr_m[k] * rotor.blades
        d_thrust[k] = load * cn
        d_torque[k] = load * ct * rotor.r_m[k]
        phi_out[k] = phi
        w_out[k] = w
        twist_out[k] = dtwist
        status[k] = st
        total += d_thrust[k]
    return total / rotor.blades


@njit(cache=True)
def _annuli_kernel(rotor, rpm, v_axial, rho, mu_air, d_thrust, d_torque, phi_out, w_out, twist_out, status):
    n = rotor.r_m.shape[0]
    if not rpm > 0.0:
        for k in range(n):
            d_thrust[k] = 0.0
            d_torque[k] = 0.0
            phi_out[k] = 0.0
            w_out[k] = 0.0
            twist_out[k] = 0.0
            status[k] = STATUS_IDLE
        return
    omega = rpm_to_rad_s(rpm)
    t0 = 0.0
    f0 = _blade_pass(rotor, omega, v_axial, rho, mu_air, t0, d_thrust, d_torque, phi_out, w_out, twist_out, status)
    if rotor.elastic_twist_rad_per_N == 0.0:
        return
    # Elastic blade: the wash-in depends on the blade thrust it produces. Secant iteration on
    # g(T) = F(T) - T, F the blade thrust of a blade twisted for T; relaxed fixed-point steps
    # where the secant step is not usable.
    g0 = f0 - t0
    t1 = f0
    for _ in range(_MAX_ELASTIC_ITER):
        f1 = _blade_pass(rotor, omega, v_axial, rho, mu_air, t1, d_thrust, d_torque, phi_out, w_out, twist_out,
                         status)
        g1 = f1 - t1
        if abs(g1) <= 1e-10 * max(1.0, abs(f1)):
            return
        t_next = t1 - g1 * (t1 - t0) / (g1 - g0) if g1 != g0 else t1 + 0.5 * g1
        if not math.isfinite(t_next) or abs(t_next - t1) > 10.0 * abs(g1) + 1e-12:
            t_next = t1 + 0.5 * g1
        t0, g0, t1 = t1, g1, t_next
    for k in range(n):
        status[k] = STATUS_ELASTIC_UNCONVERGED


@njit(cache=True)
def bemt_loads(rotor, rpm, v_axial, rho):
    """(thrust_N, torque_Nm, power_W) at rpm, axial freestream (m/s) and density: the numba entry point.

    Inputs must be finite (``bemt_solve`` checks them); rpm <= 0 gives zeros; NaN
    where a flexible blade's wash-in iteration does not settle.
    """
    n = rotor.r_m.shape[0]
    d_thrust = np.empty(n)
    d_torque = np.empty(n)
    phi = np.empty(n)
    w = np.empty(n)
    twist = np.empty(n)
    status = np.empty(n, dtype=np.int64)
    _annuli_kernel(rotor, rpm, v_axial, rho, MU_AIR_PA_S, d_thrust, d_torque, phi, w, twist, status)
    if n > 0 and status[0] == STATUS_ELASTIC_UNCONVERGED:
        return math.nan, math.nan, math.nan
    thrust = d_thrust.sum()
    torque = d_torque.sum()
    omega = rpm_to_rad_s(max(rpm, 0.0))
    return thrust, torque, torque * omega


@njit(cache=True)
def _sweep_kernel(rotor, rpm, v_axial, rho, out):
    for i in range(rpm.shape[0]):
        t, q, p = bemt_loads(rotor, rpm[i], v_axial[i], rho)
        out[i, 0] = t
        out[i, 1] = q
        out[i, 2] = p


def coefficients(thrust_N, torque_Nm, power_W, rpm, diameter_m, rho_kg_m3):
    """CT, CQ, CP (arrays or floats); defined as 0 where n = rpm/60 is 0 (undefined there)."""
    n = np.asarray(rpm, dtype=float) / 60.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ct = np.where(n > 0, thrust_N / (rho_kg_m3 * n**2 * diameter_m**4), 0.0)
        cq = np.where(n > 0, torque_Nm / (rho_kg_m3 * n**2 * diameter_m**5), 0.0)
        cp = np.where(n > 0, power_W / (rho_kg_m3 * n**3 * diameter_m**5), 0.0)
    return ct, cq, cp


def _check_point(rpm, v_axial_m_s, rho_kg_m3):
    for name, value in (("rpm", rpm), ("v_axial_m_s", v_axial_m_s), ("rho_kg_m3", rho_kg_m3)):
        if not np.all(np.isfinite(value)):
            raise ParamError(f"{name}: must be finite, got {value!r}")
    if np.any(np.asarray(rho_kg_m3) <= 0):
        raise ParamError(f"rho_kg_m3: must be > 0, got {rho_kg_m3!r}")


def _unconverged(rotor: Rotor, rpm, v_axial_m_s):
    raise ParamError(f"elastic twist {math.degrees(rotor.elastic_twist_rad_per_N):g} deg/N: blade thrust and "
                     f"wash-in do not settle at rpm {float(rpm):g}, v {float(v_axial_m_s):g} m/s (blade too flexible)")


def bemt_solve(rotor: Rotor, rpm: float, v_axial_m_s: float, rho_kg_m3: float = RHO_SEA_LEVEL) -> BemtResult:
    """Solve one operating point (rpm, axial freestream m/s, climb positive) of ``rotor``."""
    _check_point(rpm, v_axial_m_s, rho_kg_m3)
    t, q, p = bemt_loads(rotor, float(rpm), float(v_axial_m_s), float(rho_kg_m3))
    if math.isnan(t):
        _unconverged(rotor, rpm, v_axial_m_s)
    ct, cq, cp = coefficients(t, q, p, rpm, rotor.diameter_m, rho_kg_m3)
    return BemtResult(float(t), float(q), float(p), float(ct), float(cq), float(cp))


def bemt_sweep(rotor: Rotor, rpm, v_axial_m_s, rho_kg_m3: float = RHO_SEA_LEVEL) -> dict[str, np.ndarray]:
    """Vectorised ``bemt_solve`` over broadcast arrays; returns the six outputs as arrays."""
    rpm_a, v_a = np.broadcast_arrays(np.asarray(rpm, dtype=float), np.asarray(v_axial_m_s, dtype=float))
    _check_point(rpm_a, v_a, rho_kg_m3)
    out = np.empty((rpm_a.size, 3))
    _sweep_kernel(rotor, np.ascontiguousarray(rpm_a.ravel()), np.ascontiguousarray(v_a.ravel()),
                  float(rho_kg_m3), out)
    bad = np.flatnonzero(np.isnan(out[:, 0]))
    if bad.size:
        _unconverged(rotor, rpm_a.ravel()[bad[0]], v_a.ravel()[bad[0]])
    t, q, p = (out[:, j].reshape(rpm_a.shape) for j in range(3))
    ct, cq, cp = coefficients(t, q, p, rpm_a, rotor.diameter_m, rho_kg_m3)
    return {"thrust_N": t, "torque_Nm": q, "power_W": p, "CT": ct, "CQ": cq, "CP": cp}


def bemt_annuli(rotor: Rotor, rpm: float, v_axial_m_s: float, rho_kg_m3: float = RHO_SEA_LEVEL) -> dict:
    """Per-annulus diagnostics (arrays over the annuli).

    r_m, dT_N, dQ_Nm, phi_rad (inflow angle), u_axial_m_s and u_tangential_m_s
    (blade-relative velocity components at the disc), elastic_twist_rad (the
    wash-in of a flexible blade, 0 when rigid), status (0 solved, 1 fallback,
    2 idle, 3 elastic twist not converged).
    """
    _check_point(rpm, v_axial_m_s, rho_kg_m3)
    n = rotor.r_m.size
    d_t, d_q, phi, w, twist = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    status = np.empty(n, dtype=np.int64)
    _annuli_kernel(rotor, float(rpm), float(v_axial_m_s), float(rho_kg_m3), MU_AIR_PA_S, d_t, d_q, phi, w, twist,
                   status)
    return {"r_m": rotor.r_m.copy(), "dT_N": d_t, "dQ_Nm": d_q, "phi_rad": phi, "elastic_twist_rad": twist,
            "u_axial_m_s": w * np.sin(phi), "u_tangential_m_s": w * np.cos(phi), "status": status}
