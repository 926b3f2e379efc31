"""Perturbed vehicles: the nominal airframe with one physical property off, as parameter overrides.

A gain set is only flyable if it still works on a vehicle that is not exactly the one it was
tuned on: the real inertia is rarely known to better than ~30 %, the motor's time constant
changes with the ESC, propeller and battery, and real flight controllers have more delay
between the gyro and the motors than a simulation step. Each perturbation here maps the
effective parameters of a vehicle (table defaults + airframe + baseline + candidate) to the
overrides that make the perturbed vehicle; the readiness check (``tuner verify``) and the
campaign key ``robust_vehicles:`` both fly these, so they mean the same thing everywhere.

``SIM_LOOP_DELAY`` (physics steps of extra delay between the rate controller and the motors)
is the simulation's own parameter, not PX4's: PX4 SIH has no such knob. ``sensor_noise_x3`` triples
the IMU's white noise and rotor-synchronous vibration (sitl.vehicle.imu); on a vehicle without
either (the paper preset) it is the nominal vehicle, so :func:`applies` says it does not apply.
"""
from __future__ import annotations

from collections.abc import Mapping

from sitl.errors import ConfigError

_INERTIA = ("SIH_IXX", "SIH_IYY", "SIH_IZZ", "SIH_IXY", "SIH_IXZ", "SIH_IYZ")
SENSOR_NOISE_PARAMS = ("SIM_GYRO_NOISE", "SIM_ACC_NOISE", "SIM_VIB_GYR_1P", "SIM_VIB_GYR_BP", "SIM_VIB_ACC_1P",
                       "SIM_VIB_ACC_BP")
SENSOR_NOISE_FACTOR = 3.0  # sensor_noise_x3
# Perturbations of the sensors alone: the airframe, and so its steady hover, are the nominal vehicle's.
SENSOR_ONLY = ("sensor_noise_x3",)
# The motor's time constants: PX4 SIH's one and Gazebo's per-direction pair (0 there means SIH_T_TAU and stays 0).
_MOTOR_TAU = ("SIH_T_TAU", "SIM_MOT_TAU_UP", "SIM_MOT_TAU_DN")


def _scale(params: Mapping[str, float], names: tuple[str, ...], factor: float) -> dict[str, float]:
    return {n: float(params[n]) * factor for n in names if n in params}


def _extra_delay(params: Mapping[str, float], steps: int) -> dict[str, float]:
    return {"SIM_LOOP_DELAY": float(params.get("SIM_LOOP_DELAY", 0.0)) + steps}


# name -> (what it is, overrides from the effective parameters)
PERTURBATIONS = {
    "nominal": ("the vehicle as configured", lambda p: {}),
    "inertia_+30": ("inertia tensor x 1.3", lambda p: _scale(p, _INERTIA, 1.3)),
    "inertia_-30": ("inertia tensor x 0.7", lambda p: _scale(p, _INERTIA, 0.7)),
    "motor_tau_x0.7": ("motor time constant x 0.7", lambda p: _scale(p, _MOTOR_TAU, 0.7)),
    "motor_tau_x1.5": ("motor time constant x 1.5", lambda p: _scale(p, _MOTOR_TAU, 1.5)),
    "extra_delay": ("one more control step of delay to the motors", lambda p: _extra_delay(p, 1)),
    "sensor_noise_x3": ("IMU noise and vibration x 3", lambda p: _scale(p, SENSOR_NOISE_PARAMS, SENSOR_NOISE_FACTOR)),
}
# What `tuner verify` checks by default beside the nominal vehicle (the readiness issue's list).
ROBUSTNESS_SET = ("inertia_+30", "inertia_-30", "motor_tau_x0.7", "motor_tau_x1.5", "extra_delay")


def perturbation_names() -> tuple[str, ...]:
    return tuple(PERTURBATIONS)


def perturbed_params(params: Mapping[str, float], name: str, where: str = "perturbation") -> dict[str, float]:
    """The overrides that turn the vehicle with effective ``params`` into perturbation ``name``."""
    try:
        _, fn = PERTURBATIONS[name]
    except KeyError:
        raise ConfigError(f"{where}: unknown perturbed vehicle {name!r} "
                          f"(known: {', '.join(PERTURBATIONS)})") from None
    return fn(params)


def applies(params: Mapping[str, float], name: str) -> bool:
    """Whether perturbation ``name`` changes the vehicle with effective ``params`` (sensor_noise_x3: only
    one with IMU noise or vibration)."""
    if name == "sensor_noise_x3":
        return any(float(params.get(n, 0.0)) > 0.0 for n in SENSOR_NOISE_PARAMS)
    return True


def describe(name: str) -> str:
    return PERTURBATIONS[name][0] if name in PERTURBATIONS else name
