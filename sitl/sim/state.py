"""Mutable simulation state: named float arrays and records grouped in a NamedTuple for numba.

The rigid-body state ``x`` (13,) is what the integrator advances; ``pos``, ``vel``, ``quat`` and
``rate`` are views of its parts, so every other reader names what it reads. The flight stack's
scalars are the ``nav`` record (sitl.control.nav_state). The setpoints of a step are in the flight
record's rows (sitl.sim.record).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sitl.control.nav_state import new_nav
from sitl.control.rate_control import RateState
from sitl.control.trajectory_smoothing import TrajectoryState, new_trajectory_state
from sitl.vehicle.dynamics import POS, QUAT, RATE, STATE_SIZE, VEL


class SimState(NamedTuple):
    x: np.ndarray  # (13,) rigid body, see sitl.vehicle.dynamics
    pos: np.ndarray  # (3,) view of x: position NED, m
    vel: np.ndarray  # (3,) view of x: velocity NED, m/s
    quat: np.ndarray  # (4,) view of x: attitude [w, x, y, z], body FRD -> NED
    rate: np.ndarray  # (3,) view of x: body rates FRD, rad/s
    omega_rotor: np.ndarray  # (4,) rotor speeds, rad/s
    u: np.ndarray  # (4,) motor commands, normalised
    vel_int: np.ndarray  # (3,) velocity-loop integrator, m/s^2
    vel_prev: np.ndarray  # (3,) previous velocity, m/s (numerical derivative)
    vel_dot: np.ndarray  # (3,) filtered acceleration, m/s^2
    rate_prev: np.ndarray  # (3,) previous body rates, rad/s
    ang_acc: np.ndarray  # (3,) filtered angular acceleration, rad/s^2
    rate_ctl: RateState  # rate-loop integrator and the allocator's saturation flags
    wind_filter: np.ndarray  # Dryden filter states
    wind_ned: np.ndarray  # (3,) air velocity (mean + turbulence), NED m/s
    nav: np.record  # sitl.control.nav_state.NAV_DTYPE
    traj: TrajectoryState  # the auto modes' jerk-limited setpoint trajectory
    work: np.ndarray  # (5, 13) integrator scratch


def new_state(wind_filter_size: int) -> SimState:
    x = np.zeros(STATE_SIZE)
    x[QUAT][0] = 1.0
    return SimState(
        x=x, pos=x[POS], vel=x[VEL], quat=x[QUAT], rate=x[RATE],
        omega_rotor=np.zeros(4), u=np.zeros(4), vel_int=np.zeros(3),
        vel_prev=np.zeros(3), vel_dot=np.zeros(3), rate_prev=np.zeros(3), ang_acc=np.zeros(3),
        rate_ctl=RateState(np.zeros(3), np.zeros(3, dtype=np.bool_), np.zeros(3, dtype=np.bool_)),
        wind_filter=np.zeros(wind_filter_size), wind_ned=np.zeros(3), nav=new_nav(),
        traj=new_trajectory_state(),
        work=np.zeros((5, STATE_SIZE)),
    )
