"""The readiness checks start from a steady hover (tuner.verify.flights.settle), not a fixed time."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sitl.params.store import read_params_file
from tuner.verify import check as K
from tuner.verify import criteria as C
from tuner.verify import flights as F
from tuner.verify.quick import UNFLYABLE, quick_margins

REPO = Path(__file__).resolve().parents[1]
ZN = read_params_file(REPO / "configs/baselines/zn_paper_quad.params")
# Roll/pitch gains tied on the symmetric paper_quad (SIH_IXX = SIH_IYY); its vertical loop settles slowly
# (still 3.4 cm/s and 14 cm low 3 s after reaching the hover point).
FRONT_8456 = {**ZN, **read_params_file(REPO / "tests/data/noise_front_8456.params")}
FRONT_13180 = {**ZN, **read_params_file(REPO / "tests/data/noise_front_13180.params")}


@pytest.fixture(scope="module")
def crit():
    return C.load_criteria(None)


def test_the_hover_is_steady_when_the_experiments_start(monkeypatch):
    """GIVEN a set whose climb ends slowly, flown from the ground WHEN the settled hover is built THEN the
    vehicle is within the speed and position tolerances, and it took longer than the old fixed 3 s to get there."""
    monkeypatch.setattr(F, "START_AT_EQUILIBRIUM", False)
    h = F.SettledHover(FRONT_8456, None)
    s = h.sim.state
    assert np.linalg.norm(s.vel) < F.SETTLE_SPEED_M_S
    assert np.linalg.norm(s.pos - np.array([0.0, 0.0, -F.HOVER_ALT_M])) < F.SETTLE_POS_M
    reached = float(h.sim.view("t_s")[np.flatnonzero(h.sim.view("mission_item") >= 1)[0]])
    assert h.sim.time_s - reached > 5.0


@pytest.mark.parametrize("first", ["roll_rate", "pitch_rate"])
def test_rate_margins_do_not_depend_on_which_loop_is_identified_first(first, crit):
    """GIVEN a symmetric vehicle with tied roll/pitch gains WHEN the rate loops are identified roll-first or
    pitch-first THEN roll and pitch read the same margins (the 3-s settle gave the first one +7.4 deg)."""
    other = "pitch_rate" if first == "roll_rate" else "roll_rate"
    c = {**crit, "loops": [first, other, "yaw_rate", "roll_attitude", "pitch_attitude"]}
    m, _ = K.measure_loops(FRONT_8456, None, c)
    assert abs(m[first]["phase_margin_deg"] - m[other]["phase_margin_deg"]) <= 0.5, m
    assert abs(m[first]["gain_margin_dB"] - m[other]["gain_margin_dB"]) <= 0.2, m
    assert 42.0 < m[first]["phase_margin_deg"] < 46.0  # settled: ~44 deg, not 51


def test_a_hover_that_never_settles_is_a_clear_flight_failure(monkeypatch, crit):
    """GIVEN a settle cap too short for the set, flown from the ground WHEN verify and the quick check fly it
    THEN both say so in one line (no margins measured on a vehicle still climbing)."""
    monkeypatch.setattr(F, "START_AT_EQUILIBRIUM", False)
    monkeypatch.setattr(F, "SETTLE_MAX_S", 1.5)
    with pytest.raises(F.NotSettled, match=r"no steady hover 1\.5 s after reaching the hover point"):
        F.hover_sim(FRONT_8456, None)
    q = quick_margins(FRONT_8456, None, crit)
    assert q.deficit == UNFLYABLE and "no steady hover" in q.error
    r = K.verify_params(FRONT_8456, robust=False)
    assert not r.passed and "no steady hover" in r.errors["nominal"]


def test_steps_from_the_restored_hover_equal_steps_from_a_fresh_one(crit):
    """The settled state is flown once and restored for each step: the same figures as a fresh hover each."""
    st = crit["steps"]
    args = (("roll_rate", "roll_attitude"), st["rate_rad_s"], st["attitude_rad"], st["rate_window_s"],
            st["attitude_window_s"])
    a = F.step_tests(F.SettledHover(ZN, None), *args)
    b = F.step_tests(lambda: F.hover_sim(ZN, None), *args)
    for loop in a:
        assert np.array_equal(a[loop].y, b[loop].y)


# Measured on ZN and the two front points (tests/data): rate loops within 0.2 dB / 1.0 deg, attitude PM
# 1.3-6.5 deg lower in the quick check (its one period of excitation), step overshoot 0.7-2.2 points higher.
@pytest.mark.parametrize("name,params", [("zn", ZN), ("front_13180", FRONT_13180), ("front_8456", FRONT_8456)])
def test_the_quick_check_agrees_with_verify_on_real_sets(name, params, crit):
    q = quick_margins(params, None, crit)
    h = F.SettledHover(params, None)
    full, _ = K.measure_loops(params, None, crit, h)
    steps, _ = K.measure_steps(params, None, crit, h)
    assert q.error is None
    for loop in ("roll_rate", "pitch_rate", "yaw_rate"):
        assert abs(q.margins[loop]["gain_margin_dB"] - full[loop]["gain_margin_dB"]) <= 0.5, (name, loop)
        assert abs(q.margins[loop]["phase_margin_deg"] - full[loop]["phase_margin_deg"]) <= 2.0, (name, loop)
        assert abs(q.steps[loop]["overshoot_pct"] - steps[loop]["overshoot_pct"]) <= 3.0, (name, loop)
    for loop in ("roll_attitude", "pitch_attitude"):
        assert abs(q.margins[loop]["gain_margin_dB"] - full[loop]["gain_margin_dB"]) <= 0.5, (name, loop)
        d = q.margins[loop]["phase_margin_deg"] - full[loop]["phase_margin_deg"]
        assert -8.0 <= d <= 1.0, (name, loop, d)  # never optimistic by more than 1 deg


def test_a_sensor_noise_perturbation_settles_on_the_vehicle_and_flies_its_experiments_noisy():
    """GIVEN the m300 with its IMU noise x 3 (sensor_noise_x3), WHEN tuner verify settles its hover, THEN it
    settles with the vehicle's own noise (3x noise alone moves the hover by more than the steady-hover
    thresholds: a flight-ready m300 set failed verify on that) and the experiments fly with the noise x 3."""
    from sitl.vehicle.perturbations import SENSOR_ONLY, perturbed_params

    zn = read_params_file(REPO / "configs/baselines/zn_m300.params")
    effective = K._effective(zn, K.resolve_vehicle("m300"))
    flown = {**zn, **perturbed_params(effective, "sensor_noise_x3")}
    assert "sensor_noise_x3" in SENSOR_ONLY
    hover = F.SettledHover(flown, "m300", settle_params=zn)
    plain = F.SettledHover(zn, "m300")
    assert hover.sim.fp.imu.gyro_noise_rad_s == pytest.approx(3.0 * plain.sim.fp.imu.gyro_noise_rad_s)
    assert hover.sim.fp.imu.gyro_noise_rad_s > 0
    assert hover().fp is hover.fp  # every experiment restores the noisy constants
