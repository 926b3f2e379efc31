"""PX4's thrust model (``THR_MDL_FAC``): normalised thrust -> motor signal, on the flight controller's side.

PX4 models a motor's static thrust as ``rel_thrust = f x^2 + (1 - f) x`` at the relative motor signal x
(``f`` = ``THR_MDL_FAC``, 0..1, ``src/lib/mixer_module/motor_params.c``). The allocator works in
normalised thrust u; the motor outputs (``FunctionMotors::updateValues``) send the x whose modelled
thrust is u. What the vehicle's ESC and motor make of x is the vehicle's business
(:mod:`sitl.vehicle.motors`, :mod:`sitl.vehicle.electrics`): when ``f`` matches the real curve the
thrust is linear in u, otherwise it is not, as on a real vehicle.
"""
from __future__ import annotations

import math

from sitl.jit import njit

_FLT_EPSILON = 1.1920929e-07  # PX4's thresholds are float32's epsilon


@njit(cache=True, _nrt=False, inline="always")
def thrust_model_thrust(x, fac):
    """Relative static thrust that PX4's model assigns to the relative motor signal x."""
    return fac * x * x + (1.0 - fac) * x


@njit(cache=True, _nrt=False, inline="always")
def thrust_model_signal(u, fac):
    """The motor signal x with ``thrust_model_thrust(x, fac) == u`` (PX4's inverse; u itself for fac ~ 0).

    As PX4, a factor outside (eps, 1] and a command within eps of 0 pass through unchanged."""
    if fac <= _FLT_EPSILON or fac > 1.0 or u <= _FLT_EPSILON:
        return u
    if fac == 1.0:  # the pure quadratic: the general form below gives -0.0 + sqrt(0.0 + u / 1.0), i.e. this
        return math.sqrt(u)
    b = 1.0 - fac
    return -b / (2.0 * fac) + math.sqrt(b * b / (4.0 * fac * fac) + u / fac)
