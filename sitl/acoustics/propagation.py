"""Free-field propagation from a source sound power to a receiver (paper, Propagation Model).

  L_p(f) = L_w(f) - A_sp(d) - alpha(f) d + DI(f, theta),    A_sp(d) = 10 log10(4 pi d^2)

with alpha from ISO 9613-1 (atmosphere.py). The M300 levels are direction-dependent sound
powers (back-propagated from each microphone), so the directivity is already embedded in
L_w(f, zeta) and the flight analysis adds no DI; directivity_index() gives the paper's DI
for a source described by an omnidirectional power plus a directivity pattern.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

MIN_DISTANCE_M = 1.0  # receivers closer to a hub than this are evaluated at 1 m (near field)


def spreading_loss_dB(distance_m) -> np.ndarray:
    """A_sp(d) = 10 log10(4 pi d^2), dB."""
    d = np.maximum(np.asarray(distance_m, dtype=float), MIN_DISTANCE_M)
    return 10.0 * np.log10(4.0 * np.pi * d * d)


def receiver_level_dB(lw_dB, distance_m, alpha_dB_per_m, di_dB=0.0) -> np.ndarray:
    """Band SPL (dB re 20 uPa) at distance d (m) of a source of band sound power lw_dB (dB re 1 pW)."""
    d = np.asarray(distance_m, dtype=float)[..., None]
    return (np.asarray(lw_dB, dtype=float) - spreading_loss_dB(d) - np.asarray(alpha_dB_per_m) * d
            + np.asarray(di_dB, dtype=float))


def directivity_index(levels_dB: np.ndarray, theta_rad: np.ndarray) -> np.ndarray:
    """DI(f, theta) = 10 log10(I(theta) / I_mean), I_mean the average over the sphere (paper
    appendix), for an axisymmetric pattern levels_dB (n_theta, n_bands) on theta in [0, pi]."""
    th = np.asarray(theta_rad, dtype=float)
    inten = 10.0 ** (np.asarray(levels_dB, dtype=float) / 10.0)
    # (1/4pi) int_0^2pi int_0^pi I sin(theta) dtheta dphi, trapezoidal in theta
    mean = 0.5 * np.trapezoid(inten * np.sin(th)[:, None], th, axis=0)
    return 10.0 * np.log10(inten / mean)


def absorption_factor_table(alpha_dB_per_m: np.ndarray, max_distance_m: float, step_m: float = 0.1) -> np.ndarray:
    """(n_d, n_bands) energy factors 10^(-alpha d / 10) at d = 0, step, 2 step, ... (linear
    interpolation between rows is exact to ~1e-6 dB at 0.1 m).

    Kept for the next flight with the same atmosphere and reach (~50 000 powers, 1.2 ms: every
    sitl.simulate with maps needs one). Callers only read it."""
    a = np.ascontiguousarray(alpha_dB_per_m, dtype=float)
    return _absorption_table(a.tobytes(), float(max_distance_m), float(step_m))


@lru_cache(maxsize=8)
def _absorption_table(alpha_bytes: bytes, max_distance_m: float, step_m: float) -> np.ndarray:
    d = np.arange(0.0, max_distance_m + 2.0 * step_m, step_m)
    return 10.0 ** (-np.outer(d, np.frombuffer(alpha_bytes, dtype=float)) / 10.0)
