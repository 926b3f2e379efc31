"""BEMT solver: physics checks, robustness over the whole (rpm, V) plane, UIUC validation."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sitl.aero.bemt import (
    STATUS_SOLVED,
    bemt_annuli,
    bemt_solve,
    bemt_sweep,
    inflow_ratio,
    load_rotor,
)
from sitl.aero import validation
from sitl.errors import ParamError

UIUC_DIR = Path(__file__).resolve().parents[2] / "shared" / "data" / "propellers"
RHO = 1.225


@pytest.fixture(scope="module")
def rotor():
    return load_rotor()


def test_hover_obeys_momentum_theory(rotor):
    # GIVEN the paper rotor in hover at 3000 rpm
    res = bemt_solve(rotor, 3000.0, 0.0)
    # THEN it lifts, absorbs power, and its figure of merit is physical (0.5 < FM < 1)
    area = math.pi * rotor.radius_m**2
    ideal_power = res.thrust_N**1.5 / math.sqrt(2 * RHO * area)
    assert res.thrust_N > 0 and res.torque_Nm > 0
    assert 0.5 < ideal_power / res.power_W < 1.0
    assert res.power_W == pytest.approx(res.torque_Nm * 3000 * 2 * math.pi / 60)
    n, d = 50.0, rotor.diameter_m
    assert res.CT == pytest.approx(res.thrust_N / (RHO * n**2 * d**4))
    assert res.CP == pytest.approx(2 * math.pi * res.CQ)


def test_every_annulus_balances_axial_and_angular_momentum(rotor):
    # Paper appendix A: blade-element loads equal momentum theory per annulus,
    # dT = 4 pi r rho F U_a (U_a - V) dr and dQ = 4 pi r^2 rho F U_a w dr (w: swirl at the disc).
    rpm, v_axial = 2500.0, 3.0
    a = bemt_annuli(rotor, rpm, v_axial)
    assert np.all(a["status"] == STATUS_SOLVED)
    omega = rpm * math.pi / 30
    for k in range(rotor.r_m.size):
        r, dr, phi = rotor.r_m[k], rotor.dr_m[k], a["phi_rad"][k]
        f_tip = 0.5 * rotor.blades * (rotor.radius_m - r) / (r * math.sin(phi))
        f_hub = 0.5 * rotor.blades * (r - rotor.hub_radius_m) / (rotor.hub_radius_m * math.sin(phi))
        loss = (2 / math.pi) ** 2 * math.acos(math.exp(-f_tip)) * math.acos(math.exp(-f_hub))
        u_a, u_t = a["u_axial_m_s"][k], a["u_tangential_m_s"][k]
        assert a["dT_N"][k] == pytest.approx(4 * math.pi * r * RHO * loss * u_a * (u_a - v_axial) * dr, rel=1e-6)
        assert a["dQ_Nm"][k] == pytest.approx(4 * math.pi * r**2 * RHO * loss * u_a * (omega * r - u_t) * dr,
                                              rel=1e-6)


def test_thrust_grows_with_rpm_and_falls_with_climb_speed(rotor):
    rpm = np.linspace(200, 4000, 40)
    t0 = bemt_sweep(rotor, rpm, 0.0)["thrust_N"]
    assert np.all(np.diff(t0) > 0)
    # Nearly constant CT in hover (Reynolds effects only).
    ct = bemt_sweep(rotor, rpm, 0.0)["CT"]
    assert np.ptp(ct[rpm > 1000]) / ct.mean() < 0.1
    v = np.linspace(0, 20, 41)
    t_climb = bemt_sweep(rotor, 3000.0, v)["thrust_N"]
    assert np.all(np.diff(t_climb) < 0)


def test_zero_rpm_is_exactly_zero(rotor):
    for v in (-10.0, 0.0, 15.0):
        assert bemt_solve(rotor, 0.0, v) == (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_finite_everywhere_including_descent_low_rpm_and_large_speeds(rotor):
    rpm = np.array([1e-3, 0.5, 1, 10, 100, 500, 1000, 2000, 3000, 4000, 8000])
    v = np.array([-60, -20, -10, -6, -4, -2, -0.5, 0, 0.5, 5, 20, 60])
    out = bemt_sweep(rotor, rpm[:, None], v[None, :])
    for key, val in out.items():
        assert np.all(np.isfinite(val)), key
    for r in rpm:
        for vv in v:
            assert np.all(bemt_annuli(rotor, r, vv)["status"] == STATUS_SOLVED), (r, vv)
    # A windmilling rotor (fast climb, slow spin) is pushed back: negative thrust.
    assert out["thrust_N"][rpm == 100][0, v == 20][0] < 0
    # Fast descent at speed: windmill-brake state, thrust above hover at the same rpm.
    i3000 = int(np.where(rpm == 3000)[0][0])
    assert out["thrust_N"][i3000, v == -20][0] > out["thrust_N"][i3000, v == 0][0]


def test_descent_is_continuous_enough_to_fly_through(rotor):
    # Through the vortex-ring state the empirical inflow curve keeps thrust free of jumps
    # larger than a few % of hover thrust per 0.05 m/s.
    v = np.linspace(-8, 0, 161)
    t = bemt_sweep(rotor, 2000.0, v)["thrust_N"]
    assert np.max(np.abs(np.diff(t))) < 0.05 * t[-1]


def test_thrust_slope_is_continuous_through_hover_and_negative_both_sides(rotor):
    # Momentum theory's normal working state continues into slow descent: at fixed rpm a rotor
    # gains thrust as it sinks and loses it as it climbs, with the same slope either side of V = 0.
    for rpm in (1925.0, 3000.0):
        h = 0.02
        t_m, t_0, t_p = bemt_sweep(rotor, rpm, np.array([-h, 0.0, h]))["thrust_N"]
        below, above = (t_0 - t_m) / h, (t_p - t_0) / h
        assert below < 0.0 and above < 0.0, (rpm, below, above)
        assert below == pytest.approx(above, rel=0.03), rpm
    t = bemt_sweep(rotor, 1925.0, np.linspace(-1.0, 0.0, 11))["thrust_N"]
    assert np.all(np.diff(t) < 0.0)  # thrust rises steadily in slow descent


def test_inflow_curve_is_c1_through_hover():
    d = 1e-6
    for x0 in (0.0, -0.3, -1.0):  # hover, and both ends of the blend into the vortex-ring fit
        left = (inflow_ratio(x0 - d) - inflow_ratio(x0 - 2 * d)) / d
        right = (inflow_ratio(x0 + 2 * d) - inflow_ratio(x0 + d)) / d
        assert left == pytest.approx(right, abs=1e-3), x0
    assert (inflow_ratio(1e-4) - inflow_ratio(-1e-4)) / 2e-4 == pytest.approx(-0.5, abs=1e-3)  # momentum theory
    assert inflow_ratio(-0.2) == pytest.approx(0.1 + math.sqrt(1.01))  # normal working state in slow descent


def test_inflow_curve_is_continuous_and_matches_momentum_theory():
    assert inflow_ratio(0.0) == pytest.approx(1.0)
    assert inflow_ratio(-2.0) == pytest.approx(1.0)
    assert inflow_ratio(3.0) == pytest.approx(-1.5 + math.sqrt(2.25 + 1))
    assert inflow_ratio(-3.0) == pytest.approx(1.5 - math.sqrt(2.25 - 1))
    for x0 in (0.0, -2.0):  # the empirical branch meets both momentum branches
        assert inflow_ratio(x0 - 1e-10) == pytest.approx(inflow_ratio(x0 + 1e-10), abs=1e-4)
    x = np.linspace(-4, 4, 8001)
    f = np.array([inflow_ratio(xx) for xx in x])
    assert np.max(np.abs(np.diff(f))) < 0.05  # no jumps (the windmill-brake branch is steep near -2)
    assert f[np.argmin(np.abs(x + 1.5))] > 1.5  # vortex ring: induced flow well above hover


def test_bad_operating_point_raises_param_error(rotor):
    with pytest.raises(ParamError, match="rpm"):
        bemt_solve(rotor, float("nan"), 0.0)
    with pytest.raises(ParamError, match="rho"):
        bemt_solve(rotor, 1000.0, 0.0, rho_kg_m3=-1.0)


uiuc_missing = pytest.mark.skipif(not (UIUC_DIR / "uiuc_apcsf_11x4.7_static.csv").is_file(),
                                  reason="UIUC measurements not found at ../shared/data/propellers")


@pytest.fixture(scope="module")
def uiuc():
    data = validation.read_static(UIUC_DIR)
    elastic = validation.static_errors(validation.uiuc_rotor(UIUC_DIR), data)
    rigid = validation.static_errors(validation.uiuc_rotor(UIUC_DIR, 0.0), data)
    return data, elastic, rigid


def _over(rpm, err, limit=0.10):
    return {int(r): round(100 * e, 1) for r, e in zip(rpm, err) if abs(e) > limit}


@uiuc_missing
def test_uiuc_static_thrust_coefficient_within_10_percent(uiuc):
    data, (ct_err, _), (ct_rigid, _) = uiuc
    assert not _over(data.rpm, ct_err), f"CT error above 10 % at rpm: {_over(data.rpm, ct_err)}"
    assert not _over(data.rpm, ct_rigid), f"rigid-blade CT error above 10 % at rpm: {_over(data.rpm, ct_rigid)}"


@uiuc_missing
def test_uiuc_static_power_coefficient_within_10_percent(uiuc):
    data, (_, cp_err), _ = uiuc
    assert not _over(data.rpm, cp_err), f"CP error above 10 % at rpm: {_over(data.rpm, cp_err)}"


@uiuc_missing
def test_uiuc_rigid_blade_misses_the_power_rise_that_wash_in_explains(uiuc):
    # Without wash-in the CP error grows with rpm past 10 %: the elastic model is what closes it.
    data, (_, cp_err), (_, cp_rigid) = uiuc
    high = data.rpm > 5000
    assert np.all(cp_rigid[high] < -0.10)
    assert np.all(np.abs(cp_err[high]) < np.abs(cp_rigid[high]) / 2)


@uiuc_missing
def test_uiuc_wash_in_fitted_on_half_the_points_predicts_the_other_half():
    data = validation.read_static(UIUC_DIR)
    index = np.arange(data.rpm.size)
    kappa = validation.fit_elastic_twist(UIUC_DIR, validation.subset(data, index[::2]))
    assert kappa == pytest.approx(validation.ELASTIC_TWIST_DEG_PER_N, rel=0.05)
    held_out = validation.subset(data, index[1::2])
    ct_err, cp_err = validation.static_errors(validation.uiuc_rotor(UIUC_DIR, kappa), held_out)
    assert not _over(held_out.rpm, ct_err) and not _over(held_out.rpm, cp_err), (ct_err, cp_err)


def test_elastic_blade_is_self_consistent_and_zero_compliance_is_the_rigid_blade():
    rigid = load_rotor()
    assert bemt_solve(load_rotor(elastic_twist_deg_per_N=0.0), 2500.0, 2.0) == bemt_solve(rigid, 2500.0, 2.0)
    flex = load_rotor(elastic_twist_deg_per_N=0.2)
    for rpm, v in ((1500.0, 0.0), (3000.0, 0.0), (3000.0, 8.0)):
        a = bemt_annuli(flex, rpm, v)
        assert np.all(a["status"] == STATUS_SOLVED)
        blade_thrust = a["dT_N"].sum() / flex.blades
        span = (flex.r_m - flex.hub_radius_m) / (flex.radius_m - flex.hub_radius_m)
        np.testing.assert_allclose(a["elastic_twist_rad"], flex.elastic_twist_rad_per_N * blade_thrust * span,
                                   rtol=1e-8, atol=1e-12)
        # wash-in loads the blade more than the rigid one at the same operating point
        assert bemt_solve(flex, rpm, v).thrust_N > bemt_solve(rigid, rpm, v).thrust_N


def test_bad_elastic_twist_is_one_clear_error():
    from sitl.errors import ConfigError

    for bad in (float("nan"), float("inf"), 50.0, "stiff"):
        with pytest.raises(ConfigError, match="elastic twist"):
            load_rotor(elastic_twist_deg_per_N=bad)
