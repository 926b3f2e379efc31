"""Quadrotor rotor layouts: arm length and torque ratio -> rotor positions and reaction-torque ratios.

Geometry of the airframe, in the order of PX4's CA_ROTORn parameters: body FRD positions px, py (m)
and km (N m per N of thrust, > 0 for a counter-clockwise rotor seen from above). The airframe turns
them into parameters, the acoustic model into source positions; control allocation only reads the
parameters.
"""
from __future__ import annotations

import math


def layout_plus(arm_m: float, km: float):
    """The paper's '+' layout: rotors 1..4 of the paper's mixer A are CA_ROTOR0..3.

    Paper: u2 = l(T4 - T2) roll, u3 = l(T3 - T1) pitch, u4 = τ1 - τ2 + τ3 - τ4 yaw.
    In FRD that puts rotor 1 aft, 2 right, 3 forward, 4 left; 1 and 3 spin CCW.
    """
    px = [-arm_m, 0.0, arm_m, 0.0]
    py = [0.0, arm_m, 0.0, -arm_m]
    kms = [km, -km, km, -km]
    return px, py, kms


def layout_x(arm_m: float, km: float):
    """PX4's quadrotor x: 0 front-right CCW, 1 rear-left CCW, 2 front-left CW, 3 rear-right CW."""
    a = arm_m / math.sqrt(2.0)
    px = [a, -a, a, -a]
    py = [a, -a, -a, a]
    kms = [km, km, -km, -km]
    return px, py, kms
