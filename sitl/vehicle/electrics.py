"""Motor, ESC and battery electrics: what the rotor speeds cost in current and power (SI units).

A brushless DC motor seen from its terminals: back-EMF ω/K_v plus the winding's I R, with the shaft
torque K_t (I - I0) (K_t = 1/K_v in SI, i.e. 60/(2π Kv_rpm) N m/A; I0 the no-load current, which
carries the bearing and iron losses). The torque the motor gives is what the rotor asks for: its
aerodynamic torque (the surrogate's) plus J_r dΩ/dt. Electrical power (ω/K_v + I R) I is then the
shaft's mechanical power, the no-load loss and the copper loss I² R, so a command that makes the
rotor speed up and slow down costs more than a steady one of the same mean thrust.

The ESC is a duty-cycle controller on the battery bus (``x V_bus`` at the motor, x the motor signal),
with an efficiency and a current limit; the battery is an open-circuit voltage that falls linearly
with the charge drawn (PX4's ``BAT1_V_CHARGED`` .. ``BAT1_V_EMPTY`` per cell) behind an internal
resistance, so the bus sags under load. Where the rotor speed comes from is sitl.vehicle.motors;
these functions only price it and clip it where the current cannot follow.
"""
from __future__ import annotations

import math

from sitl.jit import njit
from sitl.vehicle.motors import motor_lag_decay, motor_lag_up_down_held


@njit(cache=True, _nrt=False, inline="always")
def esc_speed_target(x, v_bus_V, torque_Nm, omega_rad_s, kv_rad_s_per_V, r_ohm, i0_A, omega_max_rad_s):
    """The steady rotor speed at motor signal x (duty cycle) on a bus of v_bus_V, rad/s.

    Solves x V_bus = ω/K_v + R (K_v Q(ω) + I0) for ω with the rotor's load Q(ω) = k ω², k taken from
    the present aerodynamic torque at the present speed (so climb and descent inflow move the curve),
    capped at omega_max_rad_s (the rotor-speed limit, Gazebo's maxRotVelocity).
    """
    c = x * v_bus_V - r_ohm * i0_A
    if c <= 0.0:
        return 0.0
    a = 0.0
    if omega_rad_s > 1.0 and torque_Nm > 0.0:
        a = r_ohm * kv_rad_s_per_V * torque_Nm / (omega_rad_s * omega_rad_s)
    b = 1.0 / kv_rad_s_per_V
    # a ω² + b ω - c = 0, the positive root in the form that stays exact as a -> 0
    w = 2.0 * c / (b + math.sqrt(b * b + 4.0 * a * c))
    return min(w, omega_max_rad_s)


_WELL_INSIDE = 1.0 - 1e-9  # motor_step: a current this far below a limit is below it whatever the rounding


@njit(cache=True, _nrt=False, inline="always")
def motor_step(omega_rad_s, omega_next_rad_s, dt, torque_Nm, j_rotor_kg_m2, kv_rad_s_per_V, r_ohm, i0_A, i_max_A,
               v_bus_V):
    """(rotor speed at the end of the step, motor current A, motor electrical power W) for one step.

    The motor gives Q_m = torque_Nm + J_r (ω_next - ω)/dt; its current K_v Q_m + I0 is kept within the
    ESC limit ±i_max_A (0: none) and what the bus voltage can drive through the winding ((V_bus - ω/K_v)/R
    up, -ω/(K_v R) with the phases shorted down). A clipped current gives the rotor the acceleration
    that current affords, so omega_next_rad_s is reduced (or raised) to it. The power is the winding's
    (back-EMF + I R) I: shaft power Q_m Ω, the no-load loss I0 Ω/K_v and the copper loss I² R.
    """
    i0 = i0_A if omega_rad_s > 0.0 else 0.0
    emf = omega_rad_s / kv_rad_s_per_V
    q_m = torque_Nm + j_rotor_kg_m2 * (omega_next_rad_s - omega_rad_s) / dt
    current = kv_rad_s_per_V * q_m + i0
    hi = i_max_A if i_max_A > 0.0 else math.inf
    lo = -hi
    if r_ohm > 0.0:
        head = v_bus_V - emf
        # The winding's two limits are divisions that only matter when the current can reach them: a motor
        # current in [0, hi], turning forwards, well below (V_bus - emf)/R (the margin outweighs the roundings)
        # is inside both, so they are computed only otherwise (the clip below then never fires: same numbers).
        if not (0.0 <= current <= hi and emf >= 0.0 and current * r_ohm < _WELL_INSIDE * head):
            hi = min(hi, head / r_ohm)
            lo = max(lo, -emf / r_ohm)
    if current > hi or current < lo:
        current = hi if current > hi else lo
        if j_rotor_kg_m2 > 0.0:
            q_m = (current - i0) / kv_rad_s_per_V
            omega_next_rad_s = max(omega_rad_s + dt * (q_m - torque_Nm) / j_rotor_kg_m2, 0.0)
    # Back-EMF at the step's mean speed: the J dΩ/dt part of the power then sums to the rotor's kinetic
    # energy change exactly (at the step's start speed it would gain ½ J ΔΩ² per step for free).
    emf_mean = 0.5 * (omega_rad_s + omega_next_rad_s) / kv_rad_s_per_V
    return omega_next_rad_s, current, (emf_mean + current * r_ohm) * current


@njit(cache=True, _nrt=False, inline="always")
def esc_input_power(motor_power_W, efficiency):
    """Power the ESC draws from the bus for motor_power_W at the motor (regeneration returns less)."""
    if motor_power_W >= 0.0:
        return motor_power_W / efficiency
    return motor_power_W * efficiency


@njit(cache=True, _nrt=False, inline="always")
def battery_open_circuit_V(charge_used_As, cells, v_cell_full_V, v_cell_empty_V, capacity_As):
    """Open-circuit pack voltage: linear in the charge left between full and empty (capacity <= 0: full)."""
    soc = 1.0
    if capacity_As > 0.0:
        soc = min(max(1.0 - charge_used_As / capacity_As, 0.0), 1.0)
    return cells * (v_cell_empty_V + (v_cell_full_V - v_cell_empty_V) * soc)


@njit(cache=True, _nrt=False, inline="always")
def battery_current(power_W, v_open_V, r_pack_ohm):
    """Pack current that delivers power_W at the terminals: (V_oc - I R) I = P, the smaller root.

    Beyond the pack's largest deliverable power (V_oc²/4R) it returns the current of that maximum."""
    if r_pack_ohm <= 0.0:
        return power_W / v_open_V
    disc = v_open_V * v_open_V - 4.0 * r_pack_ohm * power_W
    if disc <= 0.0:
        return v_open_V / (2.0 * r_pack_ohm)
    return 2.0 * power_W / (v_open_V + math.sqrt(disc))


@njit(cache=True, _nrt=False, inline="always")
def electric_motor_update(x, omega_rad_s, torque_Nm, v_bus_V, dt, mot, j_rotor_kg_m2, omega_max_rad_s):
    """One rotor over one step with the electrical model: the ESC's speed target at signal x, the up/down
    lag towards it, the current (limited) it takes. Returns (rotor speed at the end of the step, rad/s;
    motor current, A; power the ESC draws from the bus, W). mot: sitl.vehicle.motor_model.MotorModel."""
    return electric_motor_update_held(x, omega_rad_s, torque_Nm, v_bus_V, dt, mot, j_rotor_kg_m2, omega_max_rad_s,
                                      motor_lag_decay(dt, mot.tau_up_s), motor_lag_decay(dt, mot.tau_down_s))


@njit(cache=True, _nrt=False, inline="always")
def electric_motor_update_held(x, omega_rad_s, torque_Nm, v_bus_V, dt, mot, j_rotor_kg_m2, omega_max_rad_s,
                               decay_up, decay_down):
    """:func:`electric_motor_update` with the lag's factors for this dt computed once
    (sitl.vehicle.motors.motor_lag_decay of mot.tau_up_s and mot.tau_down_s): the step loop's form."""
    x = min(max(x, 0.0), 1.0)
    w_cmd = esc_speed_target(x, v_bus_V, torque_Nm, omega_rad_s, mot.kv_rad_s_per_V, mot.r_ohm, mot.i0_A,
                             omega_max_rad_s)
    w_new = motor_lag_up_down_held(omega_rad_s, w_cmd, decay_up, decay_down)
    w_new, current, p_motor = motor_step(omega_rad_s, w_new, dt, torque_Nm, j_rotor_kg_m2, mot.kv_rad_s_per_V,
                                         mot.r_ohm, mot.i0_A, mot.i_max_A, v_bus_V)
    return w_new, current, esc_input_power(p_motor, mot.esc_eff)
