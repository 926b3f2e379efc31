"""Each control loop on its own: hand-derived outputs, limits, anti-windup, and step responses."""
import math

import numpy as np
import pytest

from sitl.control.attitude_control import AttitudeGains, attitude_control
from sitl.control.position_control import ThrustLimits, VelocityGains, position_control, thrust_to_attitude, velocity_control
from sitl.control.rate_control import RateGains, RateState, rate_control
from sitl.frames import quat_from_euler, quat_to_euler

G = 9.81


def _rate(rate, rate_sp, acc=(0, 0, 0), p=(0.1, 0.1, 0.1), i=(0.2, 0.2, 0.2), d=(0.0, 0.0, 0.0),
          ff=(0.0, 0.0, 0.0), lim=(0.3, 0.3, 0.3), integ=None, sat_pos=(0, 0, 0), sat_neg=(0, 0, 0),
          dt=0.01, landed=False):
    integ = np.zeros(3) if integ is None else integ
    out = np.zeros(3)
    gains = RateGains(*(np.array(v, float) for v in (p, i, d, ff, lim)))
    state = RateState(integ, np.array(sat_pos, bool), np.array(sat_neg, bool))
    rate_control(np.array(rate, float), np.array(rate_sp, float), np.array(acc, float), gains, state, dt, landed, out)
    return out, integ


def test_rate_control_terms():
    # torque = P e + I - D accel + FF sp; integrator grows by (fade) I e dt.
    out, integ = _rate([0.0, 0, 0], [1.0, 0, 0], acc=[2.0, 0, 0], p=(0.1, 0, 0), d=(0.01, 0, 0), ff=(0.05, 0, 0))
    assert out[0] == pytest.approx(0.1 * 1.0 - 0.01 * 2.0 + 0.05 * 1.0)
    fade = 1.0 - (1.0 / math.radians(400)) ** 2
    assert integ[0] == pytest.approx(fade * 0.2 * 1.0 * 0.01)


def test_rate_integrator_anti_windup():
    integ = np.zeros(3)
    for _ in range(1000):
        _rate([0, 0, 0], [1.0, -1.0, 1.0], integ=integ, sat_pos=(0, 0, 1))
    assert integ[0] == pytest.approx(0.3)  # clamped at MC_RR_INT_LIM
    assert integ[1] == pytest.approx(-0.3)
    assert integ[2] == 0.0  # positive saturation: never integrates upward
    _, frozen = _rate([0, 0, 0], [1.0, 0, 0], landed=True)
    assert frozen[0] == 0.0  # no integration on the ground


def _att(q, q_sp, p=(6.5, 6.5, 2.8), yaw_weight=0.4, rmax=(3.8, 3.8, 3.5)):
    out = np.zeros(3)
    attitude_control(q, q_sp, AttitudeGains(np.array(p, float), yaw_weight, np.array(rmax, float)), out)
    return out


def test_attitude_control_roll_error():
    # A pure roll error phi gives rate_sp = P * 2 sin(phi/2) about x only.
    phi = math.radians(10)
    out = _att(quat_from_euler(0, 0, 0), quat_from_euler(phi, 0, 0))
    assert out[0] == pytest.approx(6.5 * 2 * math.sin(phi / 2), rel=1e-9)
    assert abs(out[1]) < 1e-12 and abs(out[2]) < 1e-12


def test_attitude_control_limits_and_yaw_priority():
    out = _att(quat_from_euler(0, 0, 0), quat_from_euler(math.radians(60), 0, 0))
    assert out[0] == pytest.approx(3.8)  # rate limit
    # A yaw error alone is answered with the yaw gain (the weight only sets priority).
    yaw = math.radians(5)
    out = _att(quat_from_euler(0, 0, 0), quat_from_euler(0, 0, yaw))
    assert out[2] == pytest.approx(2.8 / 0.4 * 2 * math.sin(0.4 * yaw / 2) / 1.0, rel=1e-6)


def test_position_control_gain_and_limits():
    vel = np.zeros(3)
    position_control(np.array([1.0, 0, -2.0]), np.zeros(3), np.zeros(3), np.array([0.95, 0.95, 1.0]), 12, 3, 1.5, vel)
    assert vel == pytest.approx([0.95, 0.0, -2.0])
    position_control(np.array([100.0, 100.0, 100.0]), np.zeros(3), np.zeros(3), np.array([1.0, 1.0, 1.0]), 5, 3, 1.5, vel)
    assert math.hypot(vel[0], vel[1]) == pytest.approx(5.0)
    assert vel[2] == pytest.approx(1.5)  # descent limit (NED down)
    position_control(np.array([np.nan, 0, np.nan]), np.array([0, 0, 0.7]), np.zeros(3), np.ones(3), 5, 3, 1.5, vel)
    assert vel[0] == 0.0 and vel[2] == pytest.approx(0.7)  # NaN axis: feed-forward only


def _vel(vel_sp, vel=(0, 0, 0), integ=None, tilt=math.radians(30)):
    integ = np.zeros(3) if integ is None else integ
    acc, thr = np.zeros(3), np.zeros(3)
    gains = VelocityGains(np.array([1.8, 1.8, 4.0]), np.array([0.4, 0.4, 2.0]), np.array([0.2, 0.2, 0.0]),
                          0.4 * G * math.tan(tilt))
    thrust = ThrustLimits(hover=0.31, min_norm=0.12, max_norm=1.0, xy_margin=0.3, tilt_max_rad=tilt)
    velocity_control(np.array(vel_sp, float), np.array(vel, float), np.zeros(3), integ, np.zeros(3), gains, thrust, G, 0.008,
                     acc, thr)
    return thr, integ


def test_velocity_control_hover_feedforward_and_tilt_limit():
    thr, _ = _vel([0, 0, 0])
    assert thr == pytest.approx([0, 0, -0.31])  # hover thrust straight up
    thr, _ = _vel([20.0, 0, 0])  # large forward demand
    tilt = math.atan2(math.hypot(thr[0], thr[1]), -thr[2])
    assert tilt == pytest.approx(math.radians(30), abs=1e-9)
    assert thr[0] > 0
    q = np.zeros(4)
    collective = thrust_to_attitude(thr, 0.0, q)
    roll, pitch, yaw = quat_to_euler(q)
    assert pitch == pytest.approx(-math.radians(30), abs=1e-9)  # nose down to go north
    assert collective == pytest.approx(np.linalg.norm(thr))


def test_velocity_integrator_is_clamped():
    integ = np.zeros(3)
    for _ in range(20000):
        _vel([10.0, 0, -10.0], integ=integ)
    assert math.hypot(integ[0], integ[1]) <= 0.4 * G * math.tan(math.radians(30)) + 1e-9
    assert abs(integ[2]) <= G + 1e-9
