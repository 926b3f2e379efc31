"""Rotor speed units: rpm <-> rad/s, one definition for the whole vehicle side.

Compiled (numba, inlined) so the kernel and the BEMT solver use the same helper as the Python
callers; scalars and arrays alike.
"""
from __future__ import annotations

import math

from sitl.jit import njit

RAD_S_PER_RPM = 2.0 * math.pi / 60.0
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)


@njit(cache=True, inline="always")
def rpm_to_rad_s(rpm):
    return rpm * RAD_S_PER_RPM


@njit(cache=True, inline="always")
def rad_s_to_rpm(omega_rad_s):
    return omega_rad_s * RPM_PER_RAD_S
