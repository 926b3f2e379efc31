"""The quick margin check (tuner.verify.quick) against the full tuner verify, and its campaign key."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sitl.params.store import read_params_file
from tuner.errors import TunerError
from tuner.verify import check as K
from tuner.verify import criteria as C
from tuner.verify.quick import UNFLYABLE, quick_margins

REPO = Path(__file__).resolve().parents[1]
ZN = read_params_file(REPO / "configs/baselines/zn_paper_quad.params")


@pytest.fixture(scope="module")
def crit():
    return C.load_criteria(None)


def _full(params, crit):
    margins, _ = K.measure_loops(params, None, crit)
    return margins


@pytest.mark.parametrize("name,over", [
    ("zn", {}),
    # two random points of the tight space with the yaw gains (a 600-point sweep), margins from 6 to 50 deg
    ("random_a", {"MC_ROLLRATE_P": 0.120387, "MC_ROLLRATE_I": 1.452948, "MC_ROLLRATE_D": 0.00227, "MC_ROLL_P": 11.046867,
                  "MC_YAW_P": 1.966145, "MC_YAWRATE_P": 0.52619, "MC_YAWRATE_I": 1.046383, "MC_YAWRATE_D": 0.005056}),
    ("random_b", {"MC_ROLLRATE_P": 0.103774, "MC_ROLLRATE_I": 1.064765, "MC_ROLLRATE_D": 0.001253, "MC_ROLL_P": 10.013143,
                  "MC_YAW_P": 1.320735, "MC_YAWRATE_P": 0.488, "MC_YAWRATE_I": 0.860147, "MC_YAWRATE_D": 0.002445}),
])
def test_rate_loop_margins_agree_with_full_verify(name, over, crit):
    for k in list(over):
        if "ROLL" in k:
            over[k.replace("ROLL", "PITCH")] = over[k]
    params = {**ZN, **over}
    q = quick_margins(params, None, crit)
    full = _full(params, crit)
    for loop in ("roll_rate", "pitch_rate", "yaw_rate"):
        f, m = full[loop], q.margins[loop]
        assert abs(m["gain_margin_dB"] - f["gain_margin_dB"]) <= 1.0, (name, loop, m, f)
        assert abs(m["phase_margin_deg"] - f["phase_margin_deg"]) <= 5.0, (name, loop, m, f)


# Two sets a GWO-300 search of test case 3 found (history #296: passes tuner verify; #286: its margins
# look fine over one short period, but a 0.75-Hz attitude/position mode grows e-fold in ~9 s).
FLYABLE = {"MPC_XY_P": 1.755605, "MPC_Z_P": 1.016667, "MPC_XY_VEL_P_ACC": 3.973861, "MPC_XY_VEL_I_ACC": 18.465121,
           "MPC_XY_VEL_D_ACC": 0.578249, "MPC_Z_VEL_P_ACC": 6.18449, "MPC_Z_VEL_I_ACC": 2.193501,
           "MPC_Z_VEL_D_ACC": 1.365108, "MC_ROLL_P": 7.24806, "MC_ROLLRATE_P": 0.105375, "MC_ROLLRATE_I": 1.603406,
           "MC_ROLLRATE_D": 0.001905, "MC_YAW_P": 3.824216, "MC_YAWRATE_P": 0.215896, "MC_YAWRATE_I": 0.235559,
           "MC_YAWRATE_D": 0.009088}
SLOWLY_UNSTABLE = {"MPC_XY_P": 1.552859, "MPC_Z_P": 0.963478, "MPC_XY_VEL_P_ACC": 3.73627, "MPC_XY_VEL_I_ACC": 23.942419,
                   "MPC_XY_VEL_D_ACC": 0.439497, "MPC_Z_VEL_P_ACC": 7.940644, "MPC_Z_VEL_I_ACC": 1.651894,
                   "MPC_Z_VEL_D_ACC": 1.079554, "MC_ROLL_P": 7.478726, "MC_ROLLRATE_P": 0.08809,
                   "MC_ROLLRATE_I": 2.017045, "MC_ROLLRATE_D": 0.002333, "MC_YAW_P": 3.284884,
                   "MC_YAWRATE_P": 0.211597, "MC_YAWRATE_I": 0.226141, "MC_YAWRATE_D": 0.0099}


def _tied(over: dict) -> dict:
    out = dict(over)
    for k, v in over.items():
        if "ROLL" in k:
            out[k.replace("ROLL", "PITCH")] = v
    return {**ZN, **out}


def test_a_flyable_set_agrees_on_every_break(crit):
    params = _tied(FLYABLE)
    q = quick_margins(params, None, crit)
    full = _full(params, crit)
    assert q.error is None
    for loop, f in full.items():
        assert abs(q.margins[loop]["gain_margin_dB"] - f["gain_margin_dB"]) <= 1.0, (loop, q.margins[loop], f)
        assert abs(q.margins[loop]["phase_margin_deg"] - f["phase_margin_deg"]) <= 5.0, (loop, q.margins[loop], f)


def test_a_slowly_unstable_set_is_unflyable(crit):
    params = _tied(SLOWLY_UNSTABLE)
    q = quick_margins(params, None, crit)
    assert q.deficit == UNFLYABLE and "growing oscillation" in q.error
    # the full check sees it too: the attitude break's identification is incoherent (the mode grows under it)
    assert _full(params, crit)["roll_attitude"]["coherence"] < 0.8


def test_zn_attitude_margins_and_yaw_overshoot_agree(crit):
    q = quick_margins(ZN, None, crit)
    full = _full(ZN, crit)
    steps, _ = K.measure_steps(ZN, None, crit)
    for loop in ("roll_attitude", "pitch_attitude"):
        assert abs(q.margins[loop]["gain_margin_dB"] - full[loop]["gain_margin_dB"]) <= 1.0
        assert abs(q.margins[loop]["phase_margin_deg"] - full[loop]["phase_margin_deg"]) <= 5.0
    assert abs(q.steps["yaw_rate"]["overshoot_pct"] - steps["yaw_rate"]["overshoot_pct"]) <= 3.0
    assert q.deficit > 0  # ZN fails the nominal limits (PM 22 deg)


def test_limit_cycling_set_has_a_large_deficit(crit):
    old = {**ZN, **read_params_file(REPO / "tests/data/demo_old_best.params")}
    q = quick_margins(old, None, crit)
    zn = quick_margins(ZN, None, crit)
    assert q.deficit > 2 * zn.deficit or q.deficit == UNFLYABLE


def test_search_constraint_key_bad_input_is_one_line():
    from tuner.campaign.readiness import check_verify, default_verify

    v = default_verify() | {"search_constraint": "yes"}
    with pytest.raises(TunerError, match="verify.search_constraint: must be true or false"):
        check_verify(v, "x.yaml")
    v = default_verify() | {"penalty": -1}
    with pytest.raises(TunerError, match="verify.penalty"):
        check_verify(v, "x.yaml")


def test_a_penalised_candidate_never_leads_the_search(tmp_path, monkeypatch):
    """GIVEN a tiny GWO on the local backend whose quick check (faked: a deficit of 1 for every set with the
    ZN rate gain or more) penalises part of the candidates, THEN the history keeps the plain cost, the
    deficit and the penalised value apart, the optimizer's leaders are the lowest *penalised* values, and
    best.params is the best penalised candidate even where a penalised one has the lowest plain cost."""
    import json
    import math

    import tuner.backends.evaluation as ev
    from test_readiness import Result, campaign, run_campaign

    def fake(params, vehicle, criteria):
        return {"deficit": 1.0 if params["MC_ROLLRATE_P"] >= 0.15 else 0.0, "margins": {}, "steps": {},
                "error": None, "wall_s": 0.0}

    monkeypatch.setattr(ev, "quick_readiness", fake)
    run = tmp_path / "run"
    summary = run_campaign(campaign(tmp_path, "validation: false\n", budget=12), run,
                           lambda p, **kw: Result(True))
    hist = [json.loads(x) for x in (run / "history.jsonl").read_text().splitlines()]
    for e in hist:
        if e["readiness"].get("skipped"):  # above GWO's delta on its plain cost alone (tests/test_readiness_skip.py)
            assert e["cost"] > e["readiness"]["bound"] and e["penalised_cost"] == e["cost"]
            continue
        assert e["readiness"]["deficit"] == (1.0 if e["params"]["MC_ROLLRATE_P"] >= 0.15 else 0.0)
        assert e["penalised_cost"] == pytest.approx(e["cost"] * (1 + 10.0 * e["readiness"]["deficit"]))
    checked = [e for e in hist if not e["readiness"].get("skipped")]
    assert any(e["readiness"]["deficit"] for e in checked) and any(not e["readiness"]["deficit"] for e in checked)
    best = min(hist, key=lambda e: (e["penalised_cost"], e["index"]))
    assert summary["best"]["index"] == best["index"] and best["readiness"]["deficit"] == 0.0
    # the optimizer was told the penalised values: its leaders are the lowest of them
    state = json.loads((run / "checkpoint.json").read_text())["optimizer"]
    assert state["best_cost"] == pytest.approx(best["penalised_cost"])
    # and where a penalised set flew the lowest plain cost, it is not the one the search followed
    plain = min(checked, key=lambda e: (e["cost"], e["index"]))
    if plain["readiness"]["deficit"]:
        assert plain["index"] != summary["best"]["index"] and state["best_cost"] > plain["cost"]
    assert math.isfinite(best["penalised_cost"])


# A real front point (tests/data/noise_front_13180.params: the quietest within +15 % of the 13 337-evaluation
# noise front the nominal-only quick check constrained): nominal limits all met, tuner verify fails it only on
# perturbed vehicles (extra_delay rate GM 2.83 dB; rate-step overshoot 31 % on motor_tau_x1.5, 26 % on inertia_+30).
FRONT_POINT = REPO / "tests/data/noise_front_13180.params"


@pytest.fixture(scope="module")
def front_point(crit):
    params = {**ZN, **read_params_file(FRONT_POINT)}
    return params, quick_margins(params, None, crit), K.verify_params(params, None, crit)


def test_a_set_failing_only_on_perturbed_vehicles_is_flagged(front_point, crit):
    """GIVEN a front point tuner verify fails only on perturbed vehicles (its nominal margins and steps pass),
    THEN the quick check flags it (deficit > 0), and the shortfall comes from the perturbed vehicles: the
    extra-delay rate gain margin below 3 dB and the motor-lag x1.5 rate-step overshoot above 25 %."""
    from tuner.verify.quick import deficit_of, overshoot_deficit, search_limits

    _, q, full = front_point
    failed = {(c["vehicle"], c["name"]) for c in full.failed}
    assert failed and all(v != "nominal" for v, _ in failed)
    assert ("extra_delay", "roll_rate.gain_margin_dB") in failed
    assert ("motor_tau_x1.5", "roll_rate.overshoot_pct") in failed
    assert q.error is None and q.deficit > 0
    # what the search saw before: the nominal margins alone meet even the search's inward-moved limits
    assert deficit_of(q.margins, search_limits(C.limits_for(crit, "nominal"))) == 0.0
    delay, lag = q.perturbed["extra_delay"], q.perturbed["motor_tau_x1.5"]
    p_lim = search_limits(C.limits_for(crit, "extra_delay"))
    for loop in ("roll_rate", "pitch_rate"):
        assert delay["margins"][loop]["gain_margin_dB"] < 3.0
        assert lag["steps"][loop]["overshoot_pct"] > 25.0
    assert deficit_of(delay["margins"], p_lim) > 0 and overshoot_deficit(lag["steps"], p_lim) > 0


def test_perturbed_figures_agree_with_full_verify(front_point):
    """The quick check's perturbed rate margins (nominal lines x the delay / motor-lag factor) and its steps
    (vehicle switched in flight) against tuner verify's flights of the perturbed vehicles themselves."""
    _, q, full = front_point
    for v in ("extra_delay", "motor_tau_x1.5"):
        for loop in ("roll_rate", "pitch_rate"):
            m, f = q.perturbed[v]["margins"][loop], full.margins[v][loop]
            assert abs(m["gain_margin_dB"] - f["gain_margin_dB"]) <= 0.5, (v, loop, m, f)
            assert abs(m["phase_margin_deg"] - f["phase_margin_deg"]) <= 3.0, (v, loop, m, f)
            os_q, os_f = q.perturbed[v]["steps"][loop]["overshoot_pct"], full.steps[v][loop]["overshoot_pct"]
            assert abs(os_q - os_f) <= 2.0, (v, loop, os_q, os_f)
    for loop in ("roll_rate", "pitch_rate", "yaw_rate"):
        assert abs(q.steps[loop]["overshoot_pct"] - full.steps["nominal"][loop]["overshoot_pct"]) <= 2.0


def test_perturbation_factors_are_the_delay_and_the_lag_ratio():
    from tuner.verify.quick import perturbation_factor

    f, dt, tau = np.array([0.01, 1.0, 10.0, 40.0]), 0.008, 0.05
    d = perturbation_factor("extra_delay", f, dt, tau)
    assert np.allclose(np.abs(d), 1.0) and np.allclose(np.angle(d), -2 * np.pi * f * dt)
    g = perturbation_factor("motor_tau_x1.5", f, dt, tau)
    # well below the Nyquist frequency the exact discrete lags are the continuous ones: (1 + s tau) / (1 + 1.5 s tau)
    s = 2j * np.pi * f[:2]
    assert np.allclose(g[:2], (1 + s * tau) / (1 + 1.5 * s * tau), rtol=0.01)
    assert np.all(np.abs(g[1:]) < 1.0) and np.all(np.angle(g[1:]) < 0)
    # inertia x k: the body 1/(I s) behind the break, the loop / k
    assert np.allclose(perturbation_factor("inertia_+30", f, dt, tau), 1 / 1.3)
    assert np.allclose(perturbation_factor("inertia_-30", f, dt, tau), 1 / 0.7)
    with pytest.raises(ValueError, match="no loop factor"):
        perturbation_factor("sensor_noise_x3", f, dt, tau)
