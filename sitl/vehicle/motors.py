"""Motors: motor signal -> rotor speed setpoint, and the rotor-speed lag.

The speed response is Gazebo's ``MulticopterMotorModel``: a first-order lag towards the commanded
speed with one time constant while speeding up (``timeConstantUp``) and another while slowing down
(``timeConstantDown``); PX4 SIH has one (``SIH_T_TAU``), which is the paper's model.
"""
from __future__ import annotations

import math

from sitl.jit import njit


@njit(cache=True, _nrt=False, inline="always")
def rotor_speed_command(u, omega_max_rad_s):
    """Paper mixer: T_i = C_T ω_i², so a normalised thrust command u gives ω = ω_max √u."""
    return omega_max_rad_s * math.sqrt(min(max(u, 0.0), 1.0))


@njit(cache=True, _nrt=False, inline="always")
def motor_lag(omega_rad_s, omega_cmd_rad_s, dt, tau_s):
    """Exact discretisation of ω' = (ω_cmd - ω)/τ over dt with ω_cmd held."""
    if tau_s <= 0.0:
        return omega_cmd_rad_s
    return omega_cmd_rad_s + (omega_rad_s - omega_cmd_rad_s) * math.exp(-dt / tau_s)


@njit(cache=True, _nrt=False, inline="always")
def motor_lag_up_down(omega_rad_s, omega_cmd_rad_s, dt, tau_up_s, tau_down_s):
    """:func:`motor_lag` with τ = tau_up_s towards a higher speed, tau_down_s towards a lower one."""
    tau = tau_up_s if omega_cmd_rad_s > omega_rad_s else tau_down_s
    return motor_lag(omega_rad_s, omega_cmd_rad_s, dt, tau)


@njit(cache=True, _nrt=False, inline="always")
def motor_lag_decay(dt, tau_s):
    """exp(-dt/tau_s), the factor :func:`motor_lag` applies over one step of dt (0 for tau_s <= 0: no lag)."""
    if tau_s <= 0.0:
        return 0.0
    return math.exp(-dt / tau_s)


@njit(cache=True, _nrt=False, inline="always")
def motor_lag_up_down_held(omega_rad_s, omega_cmd_rad_s, decay_up, decay_down):
    """:func:`motor_lag_up_down` with each direction's :func:`motor_lag_decay` computed once for the fixed
    step: the same numbers without an exp per rotor per step (the step loop's dt never changes)."""
    decay = decay_up if omega_cmd_rad_s > omega_rad_s else decay_down
    if decay == 0.0:  # no lag (tau <= 0)
        return omega_cmd_rad_s
    return omega_cmd_rad_s + (omega_rad_s - omega_cmd_rad_s) * decay
