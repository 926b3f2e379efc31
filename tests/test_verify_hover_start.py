"""Where the rate-step figures start from: the converged hover (tuner.verify.flights.hover_equilibrium) and a
bench that holds the hover's collective (tuner.verify.flights.hold_collective)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sitl.params.store import read_params_file
from tuner.verify import criteria as C
from tuner.verify import flights as F
from tuner.verify.quick import quick_margins
from tuner.verify.step_response import step_metrics

REPO = Path(__file__).resolve().parents[1]
ZN = read_params_file(REPO / "configs/baselines/zn_paper_quad.params")
# a slow vertical loop: settled from its own climb, its velocity integrator holds 0.13 of the 0.16 m/s^2 it
# converges to
FRONT_13180 = {**ZN, **read_params_file(REPO / "tests/data/noise_front_13180.params")}
FRONT_8456 = {**ZN, **read_params_file(REPO / "tests/data/noise_front_8456.params")}


@pytest.fixture(scope="module")
def crit():
    return C.load_criteria(None)


def _steps(hover, crit, held=True, loops=("roll_rate", "pitch_rate")):
    st = crit["steps"]
    s = F.step_tests(hover, loops, st["rate_rad_s"], st["attitude_rad"], st["rate_window_s"],
                     st["attitude_window_s"], held_collective=held)
    return {k: step_metrics(v.t_s, v.y, v.amplitude).overshoot_pct for k, v in s.items()}


def _roll_step(hover, crit, held):
    k0 = hover.sim.rows
    st = crit["steps"]
    s = F.step_tests(hover, ("roll_rate",), st["rate_rad_s"], st["attitude_rad"], st["rate_window_s"],
                     st["attitude_window_s"], held_collective=held)["roll_rate"]
    n = len(s.t_s) - 1
    collective = np.array(hover.sim.view("thrust_sp_norm", k0 + 2 * n, k0 + 3 * n))  # the step flight's window
    return step_metrics(s.t_s, s.y, s.amplitude).overshoot_pct, collective


@pytest.fixture
def own_climb(monkeypatch):
    """Hovers settled from their own climb, as before the converged start."""
    monkeypatch.setattr(F, "START_AT_EQUILIBRIUM", False)


def test_the_held_bench_flies_the_collective_the_hover_was_flying(crit, own_climb):
    """GIVEN a settled hover whose velocity integrator has not converged WHEN a roll-rate step is flown on the
    bench THEN the held bench keeps the hover's last collective through the step, where the plain bench
    drops the velocity loop's P share and flies another one."""
    h = F.SettledHover(FRONT_13180, None)
    last = float(h.snap.state.hold[0])
    _, plain = _roll_step(h, crit, held=False)
    _, held = _roll_step(h, crit, held=True)
    assert np.max(np.abs(held - last)) < 1e-9
    assert np.min(np.abs(plain - last)) > 1e-3


def test_the_held_bench_does_not_depend_on_how_the_loop_split_its_output(crit, own_climb):
    """GIVEN the same settled hover with its velocity integrator moved by 0.05 m/s^2 (the loop's output, the
    P and I terms summed, kept) WHEN the roll-rate step is flown THEN the held bench reads the same
    overshoot, the plain one (which flies the integrator alone) more than a point apart."""
    h = F.SettledHover(FRONT_13180, None)
    plain0, _ = _roll_step(h, crit, held=False)
    held0, _ = _roll_step(h, crit, held=True)
    h.snap.state.vel_int[2] += 0.05
    plain1, _ = _roll_step(h, crit, held=False)
    held1, _ = _roll_step(h, crit, held=True)
    assert held1 == pytest.approx(held0, abs=1e-9)
    assert abs(plain1 - plain0) > 1.0


@pytest.mark.parametrize("name,params", [("zn", ZN), ("front_8456", FRONT_8456)])
def test_the_step_figures_are_the_converged_hovers(name, params, crit, monkeypatch):
    """GIVEN a set WHEN tuner verify's rate steps start from the converged hover (the default) THEN they read
    within 0.05 points what they read after the set's own climb held 40 s longer, where the old start (its own
    climb, settled to 5 mm/s, the plain bench) reads them 2-5 points lower (measured: ZN 40.8 against 45.1 %)."""
    start = _steps(F.SettledHover(params, None), crit)
    monkeypatch.setattr(F, "START_AT_EQUILIBRIUM", False)
    old = _steps(F.SettledHover(params, None), crit, held=False)
    h = F.SettledHover(params, None)
    h.sim.run(40.0)
    h.snap, h.acc_sp = h.sim.snapshot(), F.last_acc_sp(h.sim)
    converged = _steps(h, crit)
    for loop in start:
        assert start[loop] == pytest.approx(converged[loop], abs=0.05), (name, loop)
        assert abs(old[loop] - converged[loop]) > 2.0, (name, loop)


def test_the_quick_check_reads_tuner_verifys_steps(crit):
    """GIVEN a slow-vertical-loop set WHEN the quick check (2-m hover) and tuner verify (10-m hover) fly their
    rate steps THEN both start from the converged hover and read the same overshoot within 0.05 points
    (before, the two settles left different integrators: 0.3-2.2 points apart)."""
    q = quick_margins(FRONT_13180, None, crit)
    assert q.error is None
    verify = _steps(F.SettledHover(FRONT_13180, None), crit, loops=("roll_rate", "pitch_rate", "yaw_rate"))
    for loop, v in verify.items():
        assert q.steps[loop]["overshoot_pct"] == pytest.approx(v, abs=0.05), loop


def test_the_converged_hover_is_shared_by_sets_that_differ_only_in_tuning():
    """GIVEN ZN and a front point (other gains, limits and trajectory) and ZN on a heavier vehicle WHEN their start is taken
    THEN the first two share one (it does not depend on the gains), the third has its own."""
    a = F.hover_equilibrium(ZN, None, F.HOVER_ALT_M)
    b = F.hover_equilibrium(FRONT_13180, None, F.HOVER_ALT_M)
    c = F.hover_equilibrium({**ZN, "SIH_MASS": 5.5}, None, F.HOVER_ALT_M)
    assert a is not None and a is b
    assert c is not a
    assert not np.allclose(c.state.vel_int, a.state.vel_int)


M300_UNSETTLED = REPO / "tests/data/m300_takeoff_unsettled.params"


def test_a_set_stable_only_at_rest_fails_the_takeoff_screen(crit, monkeypatch):
    """GIVEN an m300 set whose small-signal loops pass from rest but which never settles after its own takeoff
    WHEN the quick check and tuner verify judge it THEN both fail it on its takeoff, in one line, where the
    small-signal readings from the converged hover alone would not call it unflyable (a measured deficit: its
    lightly damped attitude mode reads by how long the identification warms up, attitude PM 52 deg after 41 s,
    18-24 deg after the low band's 10 s, 1-3 deg in tuner verify's own identification)."""
    from tuner.verify.check import verify_params
    from tuner.verify.quick import UNFLYABLE

    params = {**read_params_file(REPO / "configs/baselines/zn_m300.params"), **read_params_file(M300_UNSETTLED)}
    q = quick_margins(params, "m300", crit)
    assert q.deficit == UNFLYABLE and q.error.startswith("from its own takeoff: no steady hover"), q.error
    with pytest.raises(F.NotSettled):
        F.takeoff_screen(params, "m300")
    r = verify_params(params, "m300", robust=False)
    assert not r.passed and r.errors["nominal"].startswith("from its own takeoff"), r.errors
    # from rest alone, the quick check measures it: only the takeoff screen tells it unflyable
    monkeypatch.setattr(F, "takeoff_screen", lambda *a, **k: None)
    rest = quick_margins(params, "m300", crit)
    assert rest.error is None and rest.deficit < UNFLYABLE, rest.to_dict()
