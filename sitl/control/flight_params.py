"""Bind parameter values (PX4 names) to the numeric constants the kernel flies.

This is the one place where names meet numbers, like PX4 modules' parameter
update: gains are combined (rate K x P/I/D), degrees become radians, the
allocation matrix is rebuilt from the geometry. It runs only when a parameter
changes, never inside the step loop.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sitl.control.allocation import allocation_matrix, effectiveness_matrix
from sitl.control.attitude_control import AttitudeGains
from sitl.control.gyro_filters import GyroFilters, design as design_gyro_filters, first_order_alpha
from sitl.control.position_control import ThrustLimits, VelocityGains
from sitl.control.rate_control import RateGains
from sitl.control.trajectory_smoothing import SmoothingLimits
from sitl.params.physical import inertia_matrix
from sitl.units import rpm_to_rad_s
from sitl.vehicle.dynamics import BodyParams, make_body_params
from sitl.vehicle.imu import ImuParams, imu_params
from sitl.vehicle.motor_model import MotorModel, motor_model

MAX_LOOP_DELAY = 20  # control steps; SIM_LOOP_DELAY's hard maximum (the state's delay line is this long)


class FlightParams(NamedTuple):
    dt_s: float
    g_m_s2: float
    # position / velocity (mc_pos_control)
    pos_p: np.ndarray  # (3,) 1/s
    vel: VelocityGains
    thrust: ThrustLimits
    vel_max_xy: float
    vel_max_up: float
    vel_max_dn: float
    cruise_m_s: float
    veld_alpha: float  # low-pass coefficient of the velocity derivative
    # auto modes (PX4 FlightTaskAuto): trajectory limits, climb/descent speeds, landing and take-off
    smooth: SmoothingLimits
    vel_auto_up: float  # m/s (MPC_Z_V_AUTO_UP)
    vel_auto_dn: float  # m/s (MPC_Z_V_AUTO_DN)
    vel_ctl_dn: float  # m/s, the position controller's descent limit (room above the trajectory's)
    acc_up: float  # m/s^2 (MPC_ACC_UP_MAX)
    yawrate_auto: float  # rad/s (MPC_YAWRAUTO_MAX)
    acc_rad_m: float  # NAV_ACC_RAD (modes other than a mission item)
    land_alt1_m: float
    land_alt2_m: float
    land_speed: float
    tko_speed: float
    tko_ramp_s: float
    takeoff_alt_m: float
    rtl_alt_m: float
    rtl_descend_alt_m: float
    rtl_land_delay_s: float  # < 0: loiter at the descend altitude, no landing
    # attitude / rate
    att: AttitudeGains
    rate: RateGains  # P, I, D as K*P, K*I, K*D
    # sensing and loop rates: the IMU (sitl.vehicle.imu), PX4's gyro chain (sitl.control.gyro_filters);
    # each loop runs every *_div physics steps, a physics step is dt_s / substeps
    imu: ImuParams
    gyro: GyroFilters
    substeps: int  # SIM_SUBSTEPS
    dt_phys_s: float
    rate_div: int  # rate and attitude loops (IMU_GYRO_RATEMAX)
    pos_div: int  # navigator and position/velocity loops (SIM_MPC_RATE)
    # allocation and motors
    mix: np.ndarray  # (4, 4)
    rotor_pos_m: np.ndarray  # (4, 3) body FRD
    rotor_spin: np.ndarray  # (4,) +1 CCW seen from above, -1 CW
    omega_max_rad_s: float
    loop_delay_steps: int  # SIM_LOOP_DELAY: extra control steps from the allocation to the motors
    rotor_inertia_kg_m2: float
    thr_mdl_fac: float  # THR_MDL_FAC: PX4's thrust model, its inverse applied to the motor outputs
    motor: MotorModel  # per-direction lag, reaction torque, electrics (sitl.vehicle.motor_model)
    # rotor geometry for the turbulence thrust increment
    rotor_root_m: float
    rotor_tip_m: float
    rotor_blades: float
    rotor_mean_chord_m: float
    rho_kg_m3: float
    # environment
    wind_on: bool
    turb_w20_m_s: float
    turb_hdbk: bool
    wind_from_rad: float
    crash_cos_tilt: float
    crash_vz_m_s: float
    stall_timeout_s: float


_lp_alpha = first_order_alpha  # first-order low-pass blend factor; cutoff <= 0 disables the filter


def loop_divider(physics_hz: float, loop_hz: float) -> int:
    """Physics steps per run of a loop limited to loop_hz (PX4 publishes at most at a rate: the interval
    is rounded up); 1 for loop_hz <= 0 or at least the physics rate."""
    if loop_hz <= 0.0:
        return 1
    return max(1, int(math.ceil(physics_hz / loop_hz - 1e-9)))


def loop_rates(p) -> tuple[int, float, int, int]:
    """(substeps, physics step s, rate-loop divider, position-loop divider) from SIM_DT, SIM_SUBSTEPS,
    IMU_GYRO_RATEMAX and SIM_MPC_RATE."""
    n = max(1, int(p["SIM_SUBSTEPS"]))
    dt_phys = p["SIM_DT"] / n
    physics_hz = 1.0 / dt_phys
    return n, dt_phys, loop_divider(physics_hz, float(p["IMU_GYRO_RATEMAX"])), loop_divider(physics_hz, p["SIM_MPC_RATE"])


_MIXERS: dict = {}  # allocation matrices by rotor layout (the bytes: -0.0 and 0.0 are told apart)


def _mixer(px: list, py: list, km: list) -> np.ndarray:
    """The allocation matrix of a rotor layout (a pseudo-inverse: ~0.3 ms, once per layout and process)."""
    key = np.array([px, py, km], dtype=float).tobytes()
    if key not in _MIXERS:
        if len(_MIXERS) > 64:
            _MIXERS.clear()
        _MIXERS[key] = allocation_matrix(effectiveness_matrix(px, py, km))
    return _MIXERS[key].copy()


def rate_gains(p) -> RateGains:
    """The rate loop's gains from a ParamStore-like mapping: P, I, D times MC_*RATE_K (PX4's RateControl)."""
    def v3(a, b, c):
        return np.array([p[a], p[b], p[c]], dtype=float)

    rate_k = v3("MC_ROLLRATE_K", "MC_PITCHRATE_K", "MC_YAWRATE_K")
    return RateGains(p=rate_k * v3("MC_ROLLRATE_P", "MC_PITCHRATE_P", "MC_YAWRATE_P"),
                     i=rate_k * v3("MC_ROLLRATE_I", "MC_PITCHRATE_I", "MC_YAWRATE_I"),
                     d=rate_k * v3("MC_ROLLRATE_D", "MC_PITCHRATE_D", "MC_YAWRATE_D"),
                     ff=v3("MC_ROLLRATE_FF", "MC_PITCHRATE_FF", "MC_YAWRATE_FF"),
                     int_lim=v3("MC_RR_INT_LIM", "MC_PR_INT_LIM", "MC_YR_INT_LIM"))


def dgyro_alpha(p) -> float:
    """Blend factor of the first-order D-term low-pass (SIM_DGYRO_ORDER 1) at IMU_DGYRO_CUTOFF and SIM_DT."""
    return _lp_alpha(p["IMU_DGYRO_CUTOFF"], p["SIM_DT"])


def physical_rotor_positions(p, airframe) -> np.ndarray:
    """(4, 3) body FRD rotor positions the physics flies: the airframe's layout with PX4 SIH's arms.

    SIH_L_ROLL / SIH_L_PITCH (the lateral / longitudinal arms) scale the layout's y / x; at the
    airframe's own values (as float32, the way the store holds them) the positions are the layout's, exact.
    """
    pos = np.array(airframe.rotor_positions_m, dtype=float)
    for axis, name in ((1, "SIH_L_ROLL"), (0, "SIH_L_PITCH")):
        own = max(abs(v) for v in pos[:, axis].tolist())  # numpy.max(numpy.abs(...))'s value, on four plain floats
        if own > 0.0 and np.float32(own) != np.float32(p[name]):
            pos[:, axis] *= p[name] / own
    return pos


def bind(p, airframe, *, wind_on: bool = True, stall_timeout_s: float = 5.0) -> tuple[FlightParams, BodyParams]:
    """FlightParams and BodyParams from a ParamStore-like mapping and the airframe.

    The allocation comes from the CA_ROTORn_* parameters (the controller's model); the rotor
    positions, spins and blade geometry the physics flies come from the airframe.
    """
    rotor = airframe.rotor
    dt = p["SIM_DT"]
    substeps, dt_phys, rate_div, pos_div = loop_rates(p)
    dt_pos = pos_div * dt_phys
    g = p["SIM_G"]
    tilt = math.radians(p["MPC_TILTMAX_AIR"])
    px = [p[f"CA_ROTOR{i}_PX"] for i in range(4)]
    py = [p[f"CA_ROTOR{i}_PY"] for i in range(4)]
    km = [p[f"CA_ROTOR{i}_KM"] for i in range(4)]
    mix = _mixer(px, py, km)

    def v3(a, b, c):
        return np.array([p[a], p[b], p[c]], dtype=float)

    fp = FlightParams(
        dt_s=dt, g_m_s2=g,
        pos_p=v3("MPC_XY_P", "MPC_XY_P", "MPC_Z_P"),
        vel=VelocityGains(
            p=v3("MPC_XY_VEL_P_ACC", "MPC_XY_VEL_P_ACC", "MPC_Z_VEL_P_ACC"),
            i=v3("MPC_XY_VEL_I_ACC", "MPC_XY_VEL_I_ACC", "MPC_Z_VEL_I_ACC"),
            d=v3("MPC_XY_VEL_D_ACC", "MPC_XY_VEL_D_ACC", "MPC_Z_VEL_D_ACC"),
            # Paper: integrators clamped at 0.4x the command limit (here the horizontal acceleration at max tilt).
            int_lim_xy=0.4 * g * math.tan(min(tilt, math.radians(85.0)))),
        thrust=ThrustLimits(hover=p["MPC_THR_HOVER"], min_norm=p["MPC_THR_MIN"], max_norm=p["MPC_THR_MAX"],
                            xy_margin=p["MPC_THR_XY_MARG"], tilt_max_rad=tilt),
        vel_max_xy=p["MPC_XY_VEL_MAX"], vel_max_up=p["MPC_Z_VEL_MAX_UP"], vel_max_dn=p["MPC_Z_VEL_MAX_DN"],
        cruise_m_s=p["MPC_XY_CRUISE"],
        veld_alpha=_lp_alpha(p["MPC_VELD_LP"], dt_pos),
        smooth=SmoothingLimits(vel_max_xy=p["MPC_XY_VEL_MAX"], acc_xy=p["MPC_ACC_HOR"], acc_dn=p["MPC_ACC_DOWN_MAX"],
                               jerk=p["MPC_JERK_AUTO"], traj_p=p["MPC_XY_TRAJ_P"], err_max_xy=p["MPC_XY_ERR_MAX"],
                               err_max_z=p["MPC_Z_ERR_MAX"], acc_rad_z=p["NAV_MC_ALT_RAD"]),
        vel_auto_up=p["MPC_Z_V_AUTO_UP"], vel_auto_dn=p["MPC_Z_V_AUTO_DN"],
        # PX4 widens the descent limit to 1.2x the auto speed so the position loop can still correct.
        vel_ctl_dn=max(p["MPC_Z_VEL_MAX_DN"], 1.2 * p["MPC_Z_V_AUTO_DN"]),
        acc_up=p["MPC_ACC_UP_MAX"], yawrate_auto=math.radians(p["MPC_YAWRAUTO_MAX"]), acc_rad_m=p["NAV_ACC_RAD"],
        land_alt1_m=max(p["MPC_LAND_ALT1"], p["MPC_LAND_ALT2"]), land_alt2_m=p["MPC_LAND_ALT2"],
        land_speed=p["MPC_LAND_SPEED"], tko_speed=p["MPC_TKO_SPEED"], tko_ramp_s=p["MPC_TKO_RAMP_T"],
        takeoff_alt_m=p["MIS_TAKEOFF_ALT"],
        rtl_alt_m=p["RTL_RETURN_ALT"], rtl_descend_alt_m=p["RTL_DESCEND_ALT"], rtl_land_delay_s=p["RTL_LAND_DELAY"],
        att=AttitudeGains(p=v3("MC_ROLL_P", "MC_PITCH_P", "MC_YAW_P"), yaw_weight=p["MC_YAW_WEIGHT"],
                          rate_max=np.radians(v3("MC_ROLLRATE_MAX", "MC_PITCHRATE_MAX", "MC_YAWRATE_MAX"))),
        rate=rate_gains(p),
        imu=imu_params(p, airframe.rotor_positions_m, rotor.blades),
        gyro=design_gyro_filters(p, 1.0 / dt_phys, dt_phys),
        substeps=substeps, dt_phys_s=dt_phys, rate_div=rate_div, pos_div=pos_div,
        mix=np.ascontiguousarray(mix),
        rotor_pos_m=physical_rotor_positions(p, airframe),
        rotor_spin=np.array(airframe.rotor_spin, dtype=float),
        omega_max_rad_s=float(rpm_to_rad_s(p["SIM_RPM_MAX"])),
        loop_delay_steps=min(max(int(p["SIM_LOOP_DELAY"]), 0), MAX_LOOP_DELAY),
        rotor_inertia_kg_m2=p["SIM_JR"], thr_mdl_fac=p["THR_MDL_FAC"], motor=motor_model(p),
        rotor_root_m=float(rotor.hub_radius_m), rotor_tip_m=float(rotor.tip_radius_m),
        rotor_blades=float(rotor.blades), rotor_mean_chord_m=float(rotor.mean_chord_m),
        rho_kg_m3=p["SIM_RHO"],
        wind_on=bool(wind_on), turb_w20_m_s=p["SIM_TURB_W20"], turb_hdbk=bool(p["SIM_TURB_SPEC"]),
        wind_from_rad=math.radians(p["SIM_WIND_DIR"]),
        crash_cos_tilt=math.cos(math.radians(p["SIM_CRASH_TILT"])), crash_vz_m_s=p["SIM_CRASH_VZ"],
        stall_timeout_s=float(stall_timeout_s),
    )
    # Linear drag: PX4 SIH's isotropic SIH_KDV plus the paper's per-axis C_d (each preset uses one of the two;
    # x + 0.0 keeps the other's numbers exact). Rotational: the paper's quadratic C_a and SIH's linear SIH_KDW.
    kdv, kdw = p["SIH_KDV"], p["SIH_KDW"]
    bp = make_body_params(p["SIH_MASS"], inertia_matrix(p), v3("SIM_CD_X", "SIM_CD_Y", "SIM_CD_Z") + kdv,
                          v3("SIM_CA_X", "SIM_CA_Y", "SIM_CA_Z"), g, damp_lin=(kdw, kdw, kdw))
    return fp, bp
