"""Dryden low-altitude turbulence parameters and the mean-wind profile.

MIL-F-8785C low-altitude model (altitude h in ft, W20 = wind speed at 20 ft):

    L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2          [ft]
    sigma_w = 0.1 W20,  sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4

MIL-HDBK-1797 keeps the intensities and L_u but halves L_v and L_w; it writes
its lateral/vertical spectra with 2L where 8785C writes L, so both specs
describe the same turbulence (sitl.wind.dryden_filter relies on this).

Validity: the low-altitude formulae hold for 10 ft <= h <= 1000 ft. The
vehicle takes off from 0 m, where L_w = h -> 0 would give a vertical gust
filter with a vanishing time constant, so the altitude is *clamped* to
[10 ft, 1000 ft] = [3.048 m, 304.8 m]: below 3.048 m the 3.048 m values are
used, above 304.8 m the 304.8 m values (the medium/high-altitude model is not
implemented; our missions stay below 120 m).

Mean wind (MIL-F-8785C wind shear): W(h) = W20 ln(h/z0) / ln(20 ft/z0) with
z0 = 0.15 ft (Category C, terminal flight phases: take-off, approach,
landing, which is where a multirotor flies), defined for 3 ft <= h <= 1000 ft;
the altitude is clamped to that range the same way.
"""
from __future__ import annotations

import math

import numpy as np
from sitl.jit import njit

from sitl.errors import ParamError

FT_PER_M = 1.0 / 0.3048

SPEC_MIL_F_8785C = "MIL-F-8785C"
SPEC_MIL_HDBK_1797 = "MIL-HDBK-1797"
DRYDEN_SPECS = (SPEC_MIL_F_8785C, SPEC_MIL_HDBK_1797)

# Low-altitude model range (ft); the altitude is clamped into it.
DRYDEN_MIN_ALTITUDE_FT = 10.0
DRYDEN_MAX_ALTITUDE_FT = 1000.0
DRYDEN_MIN_ALTITUDE_M = DRYDEN_MIN_ALTITUDE_FT * 0.3048
DRYDEN_MAX_ALTITUDE_M = DRYDEN_MAX_ALTITUDE_FT * 0.3048

# Mean-wind log profile: roughness length z0 (Category C) and its valid range (ft).
MEAN_WIND_Z0_FT = 0.15
MEAN_WIND_MIN_ALTITUDE_FT = 3.0
MEAN_WIND_MAX_ALTITUDE_FT = 1000.0
_MEAN_WIND_LOG_REF = math.log(20.0 / MEAN_WIND_Z0_FT)


def _spec_is_hdbk(spec: str) -> bool:
    if spec == SPEC_MIL_F_8785C:
        return False
    if spec == SPEC_MIL_HDBK_1797:
        return True
    raise ParamError(f"turbulence spec {spec!r} unknown: expected one of {', '.join(DRYDEN_SPECS)}")


def dryden_parameters(altitude_m, w20_m_s, spec: str = SPEC_MIL_F_8785C):
    """Dryden low-altitude intensities and scale lengths.

    altitude_m: height above ground, m (scalar or array; clamped to
    [3.048, 304.8] m, see module docstring). w20_m_s: mean wind speed at
    20 ft (6.1 m) above ground, m/s, >= 0. spec: "MIL-F-8785C" or
    "MIL-HDBK-1797".

    Returns (sigma_u, sigma_v, sigma_w, L_u, L_v, L_w): intensities in m/s,
    scale lengths in m; floats for scalar input, arrays for array input.
    """
    hdbk = _spec_is_hdbk(spec)
    h = np.asarray(altitude_m, dtype=np.float64)
    w20 = np.asarray(w20_m_s, dtype=np.float64)
    if not np.all(np.isfinite(h)):
        raise ParamError(f"turbulence altitude_m must be finite, got {altitude_m!r}")
    if not np.all(np.isfinite(w20)) or np.any(w20 < 0.0):
        raise ParamError(f"turbulence w20_m_s must be a finite speed >= 0, got {w20_m_s!r}")
    h_ft = np.clip(h * FT_PER_M, DRYDEN_MIN_ALTITUDE_FT, DRYDEN_MAX_ALTITUDE_FT)
    q = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * w20
    sigma_u = sigma_w / q**0.4
    l_u = h_ft / q**1.2 / FT_PER_M
    l_w = h_ft / FT_PER_M
    if hdbk:
        l_v, l_w = 0.5 * l_u, 0.5 * l_w
    else:
        l_v = l_u
    out = np.broadcast_arrays(sigma_u, sigma_u, sigma_w, l_u, l_v, l_w)
    if out[0].ndim == 0:
        return tuple(float(x) for x in out)
    return tuple(np.array(x) for x in out)


@njit(cache=True, _nrt=False, inline="always")
def dryden_parameters_nb(altitude_m, w20_m_s, hdbk):
    """Kernel version of dryden_parameters for one altitude.

    hdbk: False for MIL-F-8785C, True for MIL-HDBK-1797. w20_m_s is used as a
    magnitude. Returns (sigma_u, sigma_v, sigma_w, L_u, L_v, L_w) in m/s, m.
    """
    h_ft = min(max(altitude_m * FT_PER_M, DRYDEN_MIN_ALTITUDE_FT), DRYDEN_MAX_ALTITUDE_FT)
    log_q = math.log(0.177 + 0.000823 * h_ft)
    q04 = math.exp(0.4 * log_q)
    sigma_w = 0.1 * abs(w20_m_s)
    sigma_u = sigma_w / q04
    l_u = h_ft / (q04 * q04 * q04) / FT_PER_M
    l_w = h_ft / FT_PER_M
    if hdbk:
        return sigma_u, sigma_u, sigma_w, l_u, 0.5 * l_u, 0.5 * l_w
    return sigma_u, sigma_u, sigma_w, l_u, l_u, l_w


@njit(cache=True, _nrt=False, inline="always")
def mean_wind_m_s(altitude_m, w20_m_s):
    """MIL-F-8785C mean wind speed at altitude_m (m) from W20 (m/s), m/s.

    Log profile with z0 = 0.15 ft, altitude clamped to [3 ft, 1000 ft]
    (0.914 m .. 304.8 m); equals W20 at 20 ft (6.096 m). Magnitude only: the
    direction is the caller's (the spec keeps it constant with height).
    """
    h_ft = min(max(altitude_m * FT_PER_M, MEAN_WIND_MIN_ALTITUDE_FT), MEAN_WIND_MAX_ALTITUDE_FT)
    return w20_m_s * math.log(h_ft / MEAN_WIND_Z0_FT) / _MEAN_WIND_LOG_REF
