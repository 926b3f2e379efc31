"""The simulated IMU: what the gyro and accelerometer read besides the true motion.

White noise with PX4 SIH's magnitudes (simulator_sih/sih.cpp, ``reconstruct_sensors_signals``: per
sample and axis, gyro 0.01 rad/s, accelerometer 0.1 m/s^2, at the sensor rate -- here the physics
step), ``SIM_GYRO_NOISE`` and ``SIM_ACC_NOISE``; and rotor-synchronous vibration, which SIH does not
model: per rotor, a mass-imbalance line at the rotor's rotation frequency (a force rotating in the
rotor plane: the gyro's roll/pitch and the accelerometer's x/y see a sine and a cosine) and a
blade-pass line at blades x that frequency (the thrust ripple: roll/pitch by the rotor's arm
direction, the accelerometer's z). Both scale with the rotor speed squared, as imbalance and
ripple forces do; their amplitudes at SIM_RPM_MAX are vehicle parameters (``SIM_VIB_GYR_1P``,
``SIM_VIB_GYR_BP`` in rad/s, ``SIM_VIB_ACC_1P``, ``SIM_VIB_ACC_BP`` in m/s^2).

Frames: body FRD. The noise is drawn ahead from its own stream of ``SIM_SEED`` (as the turbulence's
is), so a flight is the same whatever the chunking, in the SITL process and in-process.
"""
from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from sitl.jit import njit

_STREAM = 0x1A1A  # the IMU's stream of SIM_SEED (the turbulence draws from the seed alone)
_TWO_PI = 2.0 * math.pi  # the blade angles' draw


class ImuParams(NamedTuple):
    gyro_noise_rad_s: float  # white noise, std per sample and axis
    acc_noise_m_s2: float
    vib: np.ndarray  # (4,) at SIM_RPM_MAX: gyro 1P, gyro blade-pass (rad/s), accel 1P, accel blade-pass (m/s^2)
    arm_dir: np.ndarray  # (4, 2) unit vector from the centre to each rotor, body x/y
    blades: float
    omega_max_rad_s: float
    noise_on: bool
    vib_on: bool


def imu_params(p, rotor_positions_m, blades: int) -> ImuParams:
    """ImuParams from a ParamStore-like mapping and the airframe's rotor positions (4, 3), body FRD m."""
    arm_dir = (_arm_directions(rotor_positions_m).copy() if isinstance(rotor_positions_m, tuple)  # an airframe's
               else _arm_directions_of(rotor_positions_m))
    vib = np.array([p["SIM_VIB_GYR_1P"], p["SIM_VIB_GYR_BP"], p["SIM_VIB_ACC_1P"], p["SIM_VIB_ACC_BP"]], dtype=float)
    gn, an = float(p["SIM_GYRO_NOISE"]), float(p["SIM_ACC_NOISE"])
    return ImuParams(gyro_noise_rad_s=gn, acc_noise_m_s2=an, vib=vib, arm_dir=arm_dir,
                     blades=float(blades), omega_max_rad_s=float(p["SIM_RPM_MAX"]) * math.pi / 30.0,
                     noise_on=gn > 0.0 or an > 0.0, vib_on=any(v != 0.0 for v in vib.tolist()))


def _arm_directions_of(rotor_positions_m) -> np.ndarray:
    """(4, 2) unit vectors from the centre to each rotor, body x/y (C-contiguous, its own array)."""
    pos = np.asarray(rotor_positions_m, dtype=float)[:, :2]
    norm = np.hypot(pos[:, 0], pos[:, 1])
    return np.ascontiguousarray(pos / np.where(norm > 0, norm, 1.0)[:, None])


@functools.lru_cache(maxsize=16)
def _arm_directions(rotor_positions_m: tuple) -> np.ndarray:
    """_arm_directions_of an airframe's positions (a tuple, immutable), once per layout in a process: every
    rebind asks for it (a readiness check's ~15 us); callers get a copy."""
    return _arm_directions_of(rotor_positions_m)


def noise_columns(substeps: int) -> int:
    """IMU noise columns per control step: accelerometer (3, once per record row), gyro (3 per physics step)."""
    return 3 + 3 * int(substeps)


def imu_noise_generator(seed: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), _STREAM]))


def initial_rotor_phases(rng: np.random.Generator) -> np.ndarray:
    """Where each rotor's blades start, (4, 2) cos and sin of the blade angle: drawn, so the imbalance
    lines do not start in phase."""
    a = rng.uniform(0.0, _TWO_PI, 4)
    return np.column_stack([np.cos(a), np.sin(a)])


def draw_imu_noise(rng: np.random.Generator, n_steps: int, substeps: int) -> np.ndarray:
    """Standard normals for n_steps control steps, (n_steps, noise_columns(substeps))."""
    return rng.standard_normal((int(n_steps), noise_columns(substeps)))


# Taylor coefficients of sin d / d and cos d in d^2, to d^17 and d^16: within _SERIES_MAX_RAD the truncation
# is below 1e-12 (the next terms: 1.6^19/19! = 6e-14, 1.6^18/18! = 7e-13), the rounding near 1e-16.
_SIN_C = (-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0, -1.0 / 39916800.0, 1.0 / 6227020800.0,
          -1.0 / 1307674368000.0, 1.0 / 355687428096000.0)
_COS_C = (-1.0 / 2.0, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0, 1.0 / 479001600.0,
          -1.0 / 87178291200.0, 1.0 / 20922789888000.0)
_SERIES_MAX_RAD = 1.6  # a rotor at SIM_RPM_MAX turns 1.49 rad per 400-Hz step on the x500, 1.02 on the m300


@njit(cache=True, _nrt=False, inline="always")
def advance_rotor_phases(phase, omega_rad_s, dt):
    """Turn each rotor's blade-angle phasor phase[i] = (cos, sin) by omega dt: a rotation, with the
    angle's sine and cosine from their series up to 1.6 rad per step (every step of the presets' rotors
    at 400 Hz: no libm call, which cost more than the rest of the vibration lines), libm's beyond."""
    for i in range(4):
        d = omega_rad_s[i] * dt
        if abs(d) < _SERIES_MAX_RAD:
            d2 = d * d
            sc, cc = _SIN_C, _COS_C
            sd = d * (1.0 + d2 * (sc[0] + d2 * (sc[1] + d2 * (sc[2] + d2 * (sc[3] + d2 * (sc[4] + d2 * (
                sc[5] + d2 * (sc[6] + d2 * sc[7]))))))))
            cd = 1.0 + d2 * (cc[0] + d2 * (cc[1] + d2 * (cc[2] + d2 * (cc[3] + d2 * (cc[4] + d2 * (
                cc[5] + d2 * (cc[6] + d2 * cc[7])))))))
        else:
            sd, cd = math.sin(d), math.cos(d)
        c, s = phase[i, 0], phase[i, 1]
        c, s = c * cd - s * sd, s * cd + c * sd
        g = 1.5 - 0.5 * (c * c + s * s)  # back onto the unit circle (rounding would drift it)
        phase[i, 0] = c * g
        phase[i, 1] = s * g


@njit(cache=True, _nrt=False, inline="always")
def _blade_pass_sine(cs, sn, blades):
    """sin(blades x angle) from the angle's cosine and sine."""
    if blades == 2.0:
        return 2.0 * sn * cs
    if blades == 3.0:
        return sn * (3.0 - 4.0 * sn * sn)
    return math.sin(blades * math.atan2(sn, cs))


@njit(cache=True, _nrt=False, inline="always")
def gyro_sample(imu, rate, phase, omega_rad_s, noise, k, col, out):
    """What the gyro reads (3,) into out: the true body rates plus vibration and the noise in
    noise[k, col:col + 3] (standard normals)."""
    # Summed in locals, in the order of the terms, and stored once: through out[] every term would wait
    # on the previous store (out may alias the other arrays), with the same sums.
    g0, g1, g2 = rate[0], rate[1], rate[2]
    if imu.vib_on:
        a1p, abp = imu.vib[0], imu.vib[1]
        for r in range(4):
            s = omega_rad_s[r] / imu.omega_max_rad_s
            s2 = s * s
            cs, sn = phase[r, 0], phase[r, 1]
            g0 += a1p * s2 * sn
            g1 += a1p * s2 * cs
            bp = abp * s2 * _blade_pass_sine(cs, sn, imu.blades)
            # thrust ripple at the rotor's arm: roll from its y offset, pitch from its x offset (FRD)
            g0 -= bp * imu.arm_dir[r, 1]
            g1 += bp * imu.arm_dir[r, 0]
    if imu.noise_on:
        gn = imu.gyro_noise_rad_s
        g0 += gn * noise[k, col]
        g1 += gn * noise[k, col + 1]
        g2 += gn * noise[k, col + 2]
    out[0] = g0
    out[1] = g1
    out[2] = g2


@njit(cache=True, _nrt=False, inline="always")
def accel_sample(imu, specific_force_body, phase, omega_rad_s, noise, k, col, out):
    """What the accelerometer reads (3,) into out: the specific force (body FRD, m/s^2) plus vibration and noise."""
    for i in range(3):
        out[i] = specific_force_body[i]
    if imu.vib_on:
        a1p, abp = imu.vib[2], imu.vib[3]
        for r in range(4):
            s = omega_rad_s[r] / imu.omega_max_rad_s
            s2 = s * s
            cs, sn = phase[r, 0], phase[r, 1]
            out[0] += a1p * s2 * cs
            out[1] += a1p * s2 * sn
            out[2] += abp * s2 * _blade_pass_sine(cs, sn, imu.blades)
    if imu.noise_on:
        for i in range(3):
            out[i] += imu.acc_noise_m_s2 * noise[k, col + i]
