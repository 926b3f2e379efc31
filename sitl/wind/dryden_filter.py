"""Dryden turbulence shaping filters stepped on the flight's time axis.

Spectra (paper appendix "Dryden Response model", MIL-F-8785C form; x = L Omega,
Omega the spatial frequency in rad/m, one-sided):

    Phi_u = sigma_u^2 (2 L_u / pi) / (1 + x^2)
    Phi_v = sigma_v^2 (L_v / pi) (1 + 3 x^2) / (1 + x^2)^2      (x = L_v Omega)
    Phi_w = sigma_w^2 (L_w / pi) (1 + 3 x^2) / (1 + x^2)^2      (x = L_w Omega)

Note on the paper: its appendix prints Phi_v and Phi_w as
(1 + 4x^2/(1+x^2))/(1+x^2) and (1 + 3x^2/(1+x^2))/(1+x^2), i.e.
(1+5x^2)/(1+x^2)^2 and (1+4x^2)/(1+x^2)^2, which integrate to 1.5 sigma_v^2
and 1.25 sigma_w^2 -- contradicting its own sigma and the reference table's
rms_from_int columns (= sigma). We implement the spec's (1+3x^2)/(1+x^2)^2,
whose integral is sigma^2. MIL-HDBK-1797 writes the same spectra with 2L in
place of L and halved L_v, L_w, so both specs give the same filters.

Frozen turbulence: Omega = omega / V, so each filter is a time-domain filter
with time constant T = L / V, V the convection airspeed of the step (floored
at DRYDEN_MIN_AIRSPEED_M_S so T stays finite). Transfer functions per unit
sigma: u ~ 1/(1 + T s), v and w ~ (1 + sqrt(3) T s)/(1 + T s)^2.

Discretisation. The filter state is kept *normalised* (unit output variance)
and scaled by sigma(altitude) at the output:

- u: an Ornstein-Uhlenbeck process, stepped exactly:
  x <- rho x + sqrt(1 - rho^2) n,  rho = exp(-dt/T_u). Its autocorrelation is
  exp(-V tau / L_u) for any dt.
- v, w: two cascaded first-order lags z1 = noise/(1 + T s), z2 = z1/(1 + T s),
  output (sqrt(3) z1 + (1 - sqrt(3)) z2)/sqrt(2) (partial fractions of
  (1 + sqrt(3) T s)/(1 + T s)^2; autocorrelation (1 - tau/2T) exp(-tau/T)).
  In these coordinates the stationary covariance is P = [[1, 1/2], [1/2, 1/2]]
  whatever T, so a change of airspeed, altitude or dt between steps leaves
  the state's distribution stationary. Transition (exact):
  Phi = rho [[1, 0], [a, 1]], a = dt/T, rho = exp(-a). The exact increment
  covariance Q = P - Phi P Phi^T is rank 2, but the caller supplies one
  normal per component, so the increment is g n with g = Q[:, 0]/sqrt(Q[0, 0]):
  z1 exact, z2 driven by its regression on the z1 increment. The resulting
  stationary output sigma is low by 0.003 % at a = 0.05 (dt = 0.008 s,
  V = 19 m/s, L_w at its 3.05 m floor), 0.1 % at a = 0.3, 0.9 % at a = 1.

The reference table's sim_std columns drive a filter with white noise of
variance pi/dt (band-limited white noise of unit one-sided PSD); the exact
discretisation above absorbs that scaling, so the caller passes standard
normals.

Components are along the inertial x, y, z axes as the paper states (u along
NED north, v along NED east), and w is returned positive UP (the NED down
component is -w_up).

Stationary start: new_dryden_state(rng) (or dryden_init_stationary in a
kernel) draws the state from P, so the turbulence is statistically
stationary from t = 0 for any altitude, W20, airspeed and dt.
"""
from __future__ import annotations

import math

import numpy as np
from sitl.jit import njit

from sitl.wind.dryden_parameters import dryden_parameters_nb

# Filter state layout: [u, v_z1, v_z2, w_z1, w_z2], all normalised (unit variance).
DRYDEN_STATE_SIZE = 5
# Standard normals per step (u, v, w) and for a stationary initial state.
DRYDEN_NOISE_SIZE = 3
DRYDEN_INIT_NOISE_SIZE = 5
# Convection-speed floor, m/s: keeps T = L/V finite when the vehicle hovers in
# calm air (T_u is then L_u/1 m/s, e.g. 263 s at 100 m: nearly frozen gusts).
DRYDEN_MIN_AIRSPEED_M_S = 1.0

_SQRT3 = math.sqrt(3.0)
_INV_SQRT2 = 1.0 / math.sqrt(2.0)
# Key of the dedicated wind stream of a flight seed (ASCII "WIND").
_WIND_STREAM_KEY = 0x57494E44


@njit(cache=True, _nrt=False, inline="always")
def _second_order_step(state, i, a, one_minus_rho2, noise):
    """Advance the (z1, z2) pair at state[i:i+2]; return the unit-variance output."""
    rho2 = 1.0 - one_minus_rho2
    rho = math.sqrt(rho2)
    z1 = state[i]
    z2 = state[i + 1]
    g1 = math.sqrt(one_minus_rho2)
    # Q21 = 1/2 (1 - rho^2) - a rho^2: written so small a does not cancel badly.
    g2 = (0.5 * one_minus_rho2 - a * rho2) / g1 if g1 > 0.0 else 0.0
    z1_new = rho * z1 + g1 * noise
    z2_new = rho * (a * z1 + z2) + g2 * noise
    state[i] = z1_new
    state[i + 1] = z2_new
    return (_SQRT3 * z1_new + (1.0 - _SQRT3) * z2_new) * _INV_SQRT2


@njit(cache=True, _nrt=False, inline="always")
def dryden_step(filter_state, white_noise3, altitude_m, w20_m_s, airspeed_m_s, dt_s, hdbk):
    """Advance the Dryden filters by dt_s and return the turbulence at its end.

    filter_state: float64 array (DRYDEN_STATE_SIZE,), updated in place.
    white_noise3: three standard-normal samples (u, v, w) for this step.
    altitude_m: height above ground, m (parameters clamped to 3.048..304.8 m).
    w20_m_s: wind speed at 20 ft, m/s (sets the intensities).
    airspeed_m_s: convection speed V of the frozen field, m/s: the vehicle's
    speed relative to the mean wind, floored at DRYDEN_MIN_AIRSPEED_M_S.
    dt_s: step, s (>= 0). hdbk: False MIL-F-8785C, True MIL-HDBK-1797.

    Returns (u_m_s, v_m_s, w_up_m_s): turbulence along inertial x (north),
    y (east) and UP, m/s.
    """
    sigma_u, sigma_v, sigma_w, l_u, l_v, l_w = dryden_parameters_nb(altitude_m, w20_m_s, hdbk)
    speed = max(airspeed_m_s, DRYDEN_MIN_AIRSPEED_M_S)
    dt = max(dt_s, 0.0)
    # Filter time constants: 8785C's L/V; the handbook writes 2L/V with its
    # halved L_v, L_w, which is the same number (2 L_v = L_u).
    if hdbk:
        t_uv = l_u / speed
        t_w = 2.0 * l_w / speed
    else:
        t_uv = l_v / speed
        t_w = l_w / speed
    a_uv = dt / t_uv
    a_w = dt / t_w
    om_uv = -math.expm1(-2.0 * a_uv)  # 1 - rho^2, shared by u and v
    om_w = -math.expm1(-2.0 * a_w)

    x = math.sqrt(1.0 - om_uv) * filter_state[0] + math.sqrt(om_uv) * white_noise3[0]
    filter_state[0] = x
    yv = _second_order_step(filter_state, 1, a_uv, om_uv, white_noise3[1])
    yw = _second_order_step(filter_state, 3, a_w, om_w, white_noise3[2])
    return sigma_u * x, sigma_v * yv, sigma_w * yw


@njit(cache=True)
def dryden_init_stationary(filter_state, white_noise5):
    """Draw filter_state from its stationary distribution (in place).

    white_noise5: DRYDEN_INIT_NOISE_SIZE standard normals. The normalised
    state's stationary covariance does not depend on altitude, W20, airspeed
    or dt, so this is valid whatever the flight's first step is.
    """
    filter_state[0] = white_noise5[0]
    # Cholesky factor of P = [[1, 1/2], [1/2, 1/2]] for each (z1, z2) pair.
    filter_state[1] = white_noise5[1]
    filter_state[2] = 0.5 * (white_noise5[1] + white_noise5[2])
    filter_state[3] = white_noise5[3]
    filter_state[4] = 0.5 * (white_noise5[3] + white_noise5[4])


@njit(cache=True)
def dryden_run(filter_state, white_noise, altitude_m, w20_m_s, airspeed_m_s, dt_s, hdbk):
    """Step dryden_step over a chunk; returns (n, 3) turbulence (u, v, w_up), m/s.

    white_noise: (n, 3) standard normals; altitude_m, airspeed_m_s: (n,) per
    step, m and m/s. filter_state carries over, so running a flight in chunks
    gives the same series as one call.
    """
    n = white_noise.shape[0]
    out = np.empty((n, 3))
    for k in range(n):
        u, v, w = dryden_step(filter_state, white_noise[k], altitude_m[k], w20_m_s,
                              airspeed_m_s[k], dt_s, hdbk)
        out[k, 0] = u
        out[k, 1] = v
        out[k, 2] = w
    return out


def new_dryden_state(rng: np.random.Generator | None = None) -> np.ndarray:
    """A float64 filter state of DRYDEN_STATE_SIZE.

    With rng=None the filters start at rest (zero turbulence, building up over
    a few L/V). With an rng (the flight's wind Generator) the state is drawn
    from the stationary distribution using DRYDEN_INIT_NOISE_SIZE normals, so
    the turbulence is stationary from t = 0.
    """
    state = np.zeros(DRYDEN_STATE_SIZE)
    if rng is not None:
        dryden_init_stationary(state, rng.standard_normal(DRYDEN_INIT_NOISE_SIZE))
    return state


def wind_noise_generator(seed: int) -> np.random.Generator:
    """The flight's dedicated turbulence stream for an integer seed.

    A fixed spawn key keeps it independent of other streams drawn from the
    same seed, so adding another random consumer never changes the gusts.
    """
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(_WIND_STREAM_KEY,)))


def draw_dryden_noise(rng: np.random.Generator, n_steps: int) -> np.ndarray:
    """(n_steps, DRYDEN_NOISE_SIZE) standard normals for the next n_steps steps.

    Successive draws continue the Generator's stream row by row, so drawing a
    flight in chunks of any size yields the same noise as one draw.
    """
    return rng.standard_normal((n_steps, DRYDEN_NOISE_SIZE))
