"""Blade-passing tones below the measured bands: Gutin loading + compact thickness noise.

The measured spectra start at 306 Hz (lower edge of the 315 Hz 1/12-octave band). For
the M300's two-blade rotors at the campaign's reference speed (~2720 rpm, BPF ~91 Hz)
that leaves harmonics m = 1, 2, 3 of the BPF unmeasured; harmonics 4+ are in the data and
move with the rotor speed by the similarity shift (emission.py). The missing ones come
from steady-rotor theory driven by each rotor's thrust T (N) and torque Q (N m):

  loading (Gutin 1936):  p_m r = mB Omega / (2 sqrt2 pi c) |T cos zeta + Q c / (Omega Re^2)| J_mB(x)
  thickness (compact blade of volume V, far field, derived from the FW-H thickness term):
                         p_m r = rho B V (mB Omega)^2 J_mB(x) / (2 sqrt2 pi)
  x = mB Omega Re sin zeta / c,   Re = 0.8 R (effective radius)

p_m is the rms pressure at distance r; zeta is measured from the downstream axis (Gutin's
theta = pi - zeta, so thrust and torque terms add below the rotor). The two parts are in
quadrature and add in energy. As sound power in the data's convention,
L_W = 20 log10(p_m r / 20 uPa) + 10 log10(4 pi).

Calibration: none is possible with the data provided - the campaign measured nothing below
306 Hz, and the first measured harmonic (m = 4) is dominated by unsteady loading, which
steady theory under-predicts by orders of magnitude: at the campaign's condition (T ~15.5 N,
Q ~0.45 N m per rotor, 2720 rpm) Gutin puts harmonic 4 44 dB (zeta = 90 deg) to 150 dB
(zeta = 18 deg) below the measured band, so a scale factor fitted there would be meaningless
for m = 1..3. The tones are the absolute, uncalibrated steady-rotor prediction - physically a
lower bound. For the M300 that is a BPF tone of 70-86 dB (four rotors) against 83-105 dB of
measured broadband; steady tones vanish on the rotor axis (J_mB(0) = 0).
"""
from __future__ import annotations

import math

import numpy as np
from sitl.jit import njit

P_REF_PA = 2e-5
FOUR_PI_DB = 10.0 * math.log10(4.0 * math.pi)


# 1/i for the series below: a multiply instead of a division per term (a flight evaluates
# ~10^5-10^6 Bessel functions; divisions dominated them).
INV = 1.0 / np.maximum(np.arange(512, dtype=np.float64), 1.0)


@njit(cache=True)
def bessel_jn(n, x):
    """J_n(x) for integer n >= 0 by its power series (accurate for |x| < ~10; n < 450)."""
    if x == 0.0:
        return 1.0 if n == 0 else 0.0
    half = 0.5 * x
    term = 1.0
    for k in range(1, n + 1):
        term *= half * INV[k]
    total = term
    h2 = half * half
    for k in range(1, 60):
        term *= -h2 * (INV[k] * INV[n + k])
        total += term
        if abs(term) < 1e-13 * abs(total):
            break
    return total


# Terms of the fixed-length series that emission's flight kernel sums (bessel_jn's series
# without its early exit, so that it vectorises): for x <= BESSEL_FIXED_X_MAX the last one
# is below 1e-16 of the sum for every order (a rotor tip would have to be supersonic to exceed it).
BESSEL_FIXED_TERMS = 24
BESSEL_FIXED_X_MAX = 6.0


@njit(cache=True, inline="always", error_model="numpy")
def tone_energy_from_bessel(j, mb, omega_rad_s, thrust_N, torque_Nm, cos_zeta, n_blades, r_eff_m,
                            blade_volume_m3, c0_m_s, rho0_kg_m3):
    """Sound power (energy re 1 pW) of the harmonic of order mb = m B, given j = J_mB(x) (module docstring)."""
    w = mb * omega_rad_s
    load = w / (2.0 * math.sqrt(2.0) * math.pi * c0_m_s) * abs(
        abs(thrust_N) * cos_zeta + abs(torque_Nm) * c0_m_s / (omega_rad_s * r_eff_m * r_eff_m)) * j
    thick = rho0_kg_m3 * n_blades * blade_volume_m3 * w * w * j / (2.0 * math.sqrt(2.0) * math.pi)
    return (load * load + thick * thick) / (P_REF_PA * P_REF_PA) * 4.0 * math.pi


@njit(cache=True)
def tone_energy(m, n_blades, omega_rad_s, thrust_N, torque_Nm, cos_zeta, r_eff_m, blade_volume_m3,
                c0_m_s, rho0_kg_m3):
    """Sound power (energy re 1 pW, data convention) of BPF harmonic m of one rotor toward zeta."""
    sin_zeta = math.sqrt(max(0.0, 1.0 - cos_zeta * cos_zeta))
    if omega_rad_s <= 0.0 or sin_zeta == 0.0:
        return 0.0  # steady-rotor tones vanish on the axis
    mb = m * n_blades
    j = bessel_jn(mb, mb * omega_rad_s * r_eff_m * sin_zeta / c0_m_s)
    return tone_energy_from_bessel(j, mb, omega_rad_s, thrust_N, torque_Nm, cos_zeta, n_blades, r_eff_m,
                                   blade_volume_m3, c0_m_s, rho0_kg_m3)


def n_unmeasured_harmonics(n_blades: int, rpm_ref: float, f_lowest_measured_Hz: float) -> int:
    """How many BPF harmonics lie below the measured bands at the reference rotor speed."""
    bpf = n_blades * rpm_ref / 60.0
    return int(np.ceil(f_lowest_measured_Hz / bpf) - 1)
