"""Rigid-body dynamics and the RK4 integrator."""
import math

import numpy as np
import pytest

from sitl.vehicle.dynamics import derivatives, make_body_params, rk4_step
from sitl.vehicle.motors import motor_lag

BP = make_body_params(5.2, np.diag([3.8e-3, 4.5e-3, 7.1e-3]), [0.1, 0.1, 0.15], [0.1, 0.1, 0.15])


def _fly(x0, dt, t_end, thrust=40.0, moment=(0.002, -0.001, 0.0005), h=(0.0, 0.0, 0.01)):
    x = x0.copy()
    work = np.zeros((5, 13))
    m, hr, wind = np.array(moment), np.array(h), np.array([1.0, -0.5, 0.2])
    for _ in range(int(round(t_end / dt))):
        rk4_step(x, dt, thrust, m, hr, wind, BP, work)
    return x


def test_rk4_is_fourth_order():
    # GIVEN a tumbling, drifting vehicle with every coupling term active (gyroscopic, damping, drag),
    # WHEN the step is halved, THEN the error against a fine reference falls ~16x (order 4).
    x0 = np.zeros(13)
    x0[6] = 1.0
    x0[10:13] = [2.0, -1.5, 1.0]
    x0[3:6] = [1.0, 0.5, -0.3]
    # (The paper's small inertia makes the rate damping stiff: stay in the asymptotic range, dt <= 8 ms.)
    ref = _fly(x0, 0.0001, 1.0)
    errs = [np.linalg.norm(_fly(x0, dt, 1.0) - ref) for dt in (0.004, 0.002, 0.001)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.7 < o < 4.5 for o in orders), orders


def test_free_fall_with_linear_drag_matches_closed_form():
    x = np.zeros(13)
    x[6] = 1.0
    work = np.zeros((5, 13))
    dt, t_end = 0.008, 3.0
    for _ in range(int(t_end / dt)):
        rk4_step(x, dt, 0.0, np.zeros(3), np.zeros(3), np.zeros(3), BP, work)
    k = 0.15 / 5.2
    vz = 9.81 / k * (1 - math.exp(-k * t_end))
    assert x[5] == pytest.approx(vz, rel=1e-8)


def test_hover_thrust_is_an_equilibrium():
    x = np.zeros(13)
    x[6] = 1.0
    xdot = np.zeros(13)
    derivatives(x, 5.2 * 9.81, np.zeros(3), np.zeros(3), np.zeros(3), BP, xdot)
    assert np.allclose(xdot, 0.0, atol=1e-12)


def test_gyroscopic_coupling_sign():
    # Rotor angular momentum h along body z: pitching (q) produces a roll acceleration -q*h/Ixx.
    x = np.zeros(13)
    x[6] = 1.0
    x[11] = 1.0
    xdot = np.zeros(13)
    bp = make_body_params(5.2, np.diag([3.8e-3, 3.8e-3, 7.1e-3]), [0, 0, 0], [0, 0, 0])
    derivatives(x, 0.0, np.zeros(3), np.array([0.0, 0.0, 0.05]), np.zeros(3), bp, xdot)
    assert xdot[10] == pytest.approx(-1.0 * 0.05 / 3.8e-3)


def test_motor_lag_is_exact_first_order():
    w = 0.0
    for _ in range(10):
        w = motor_lag(w, 100.0, 0.005, 0.05)
    assert w == pytest.approx(100.0 * (1 - math.exp(-1.0)))


def test_a_state_diverged_past_a_finite_quaternion_norm_ends_as_nan_not_an_exception():
    """GIVEN a state whose quaternion the step's update makes infinite (or zero) THEN rk4_step leaves it NaN, which
    the kernel's finite test ends as a crash: divided by an infinite norm it was a finite zero, and the next
    division by its norm raised ZeroDivisionError out of the flight kernel (a whole campaign stopped)."""
    bp = make_body_params(1.0, np.diag([0.01, 0.01, 0.02]), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    work = np.zeros((5, 13))
    for q in ((1e300, 1e300, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)):
        x = np.zeros(13)
        x[6:10] = q
        rk4_step(x, 0.0025, 0.0, np.zeros(3), np.zeros(3), np.zeros(3), bp, work)
        assert np.all(np.isnan(x[6:10])), (q, x[6:10])
    x = np.zeros(13)
    x[6] = 2.0  # an ordinary norm is divided out as before
    rk4_step(x, 0.0025, 0.0, np.zeros(3), np.zeros(3), np.zeros(3), bp, work)
    assert np.array_equal(x[6:10], [1.0, 0.0, 0.0, 0.0])


# An x500 candidate of a GWO run (tune_x500.yaml, seed 1, #24-#35): on the ground with one rotor spun down and one
# at full command its state diverged within one control step at 3.75 s of composite_train (seed 0, turbulence).
X500_DIVERGING = {"MPC_XY_P": 0.3233493622819628, "MPC_Z_P": 1.064058299223635, "MPC_XY_VEL_P_ACC": 1.2,
                  "MPC_XY_VEL_I_ACC": 34.13916235396583, "MPC_XY_VEL_D_ACC": 1.5460070299045923,
                  "MPC_Z_VEL_P_ACC": 3.0, "MPC_Z_VEL_I_ACC": 1.19428023044522, "MPC_Z_VEL_D_ACC": 1.3368998457229295,
                  "MC_ROLL_P": 2.820848320516487, "MC_ROLLRATE_P": 0.38566696042958315, "MC_ROLLRATE_I": 0.672816,
                  "MC_ROLLRATE_D": 0.000334416, "IMU_GYRO_CUTOFF": 58.563133234506694, "IMU_DGYRO_CUTOFF": 10.0}


def test_a_flight_whose_state_diverges_is_a_crash_the_campaign_scores():
    """GIVEN that set flown as the campaign flies it THEN the flight ends as a crash ("diverged") and is scored
    (the abort penalty), where it raised ZeroDivisionError out of the kernel and stopped the campaign."""
    from conftest import CONFIGS
    from tuner.backends.base import EvalRequest
    from tuner.backends.evaluation import evaluate_in_process
    from tuner.campaign.config import load_campaign

    cfg = load_campaign(CONFIGS / "campaigns" / "tune_x500.yaml").with_overrides(backend="local")
    over = dict(X500_DIVERGING)
    for k in [k for k in over if "ROLL" in k]:
        over[k.replace("ROLL", "PITCH")] = over[k]
    res = evaluate_in_process(cfg.eval_setup(), EvalRequest(0, over))
    assert res.ok and math.isfinite(res.cost), res.error
    assert "diverged" in str(res.metrics.get("end_reason", "")) or "diverged" in str(res.metrics), res.metrics
