"""Robust scoring (flight_seeds, aggregate) and the receiver objectives as cost terms."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tuner.backends.base import EvalRequest, EvalResult
from tuner.objectives.robust import aggregate, combine, cvar
from conftest import history
from test_tuner_objectives import HOP, campaign, cli


def test_cvar_is_the_mean_of_the_worst_fifth_with_the_boundary_value_in_part():
    assert cvar([1.0, 5.0, 3.0]) == 5.0  # 3 seeds: the worst 20 % lie inside the worst one
    assert cvar(list(range(10))) == pytest.approx((9 + 8) / 2)  # 10: the worst 2
    # 7: the worst one whole (1/7) and 0.2 - 1/7 = 0.4/7 of the second
    assert cvar([0, 1, 2, 3, 4, 10, 20]) == pytest.approx((20 + 0.4 * 10) / 1.4)
    assert math.isnan(cvar([1.0, math.nan]))
    v = [2.0, 4.0, 9.0]
    assert (aggregate(v, "mean"), aggregate(v, "max"), aggregate(v, "cvar_0.8")) == (5.0, 9.0, 9.0)


def result(cost, time_s, completed=True):
    return EvalResult(7, {"MC_ROLL_P": 6.0}, True, cost, terms={"mission_time": time_s, "power": cost - time_s},
                      raw={"mission_time": time_s, "power": 10 * cost}, metrics={"completed": completed,
                                                                                 "end_reason": "landed"})


@pytest.mark.parametrize("how, pick", [("mean", np.mean), ("max", np.max), ("cvar_0.8", lambda v: (v[3] + 0.4 * v[1]) / 1.4)])
def test_combine_aggregates_every_value_by_hand(how, pick):
    costs, times = np.array([10.0, 30.0, 11.0, 40.0, 12.0, 13.0, 14.0]), np.array([5.0, 9.0, 6.0, 8.0, 7.0, 4.0, 3.0])
    seeds = list(range(7))
    res = combine(EvalRequest(7, {"MC_ROLL_P": 6.0}), seeds, [result(c, t) for c, t in zip(costs, times)], how)
    assert res.ok and res.cost == pytest.approx(pick(costs))
    if how == "cvar_0.8":  # the worst mission times are 9 (seed 1) and 8 (seed 3)
        assert res.raw["mission_time"] == pytest.approx((9.0 + 0.4 * 8.0) / 1.4)
    else:
        assert res.raw["mission_time"] == pytest.approx(pick(times))
    assert res.metrics["end_reason"] == "landed" and res.metrics["completed"] is True
    assert [p["seed"] for p in res.per_seed] == seeds and [p["cost"] for p in res.per_seed] == costs.tolist()
    res = combine(EvalRequest(7, {}), [0, 1], [result(1.0, 1.0), result(2.0, 1.0, completed=False)], how)
    assert res.metrics["completed"] is False  # completed means: on every seed


def test_a_robust_campaign_flies_every_candidate_on_the_same_seeds(tmp_path, capsys):
    from tuner.backends.base import EvalSetup
    from tuner.backends.evaluation import evaluate_in_process
    from tuner.campaign.config import load_campaign

    cfg = campaign(tmp_path, "flight_seeds: [3, 4, 5]\naggregate: max\n", optimizer="random", budget=2,
                   constraints="[completed]")
    r = cli(capsys, "run", "--config", str(cfg), "--out", str(tmp_path / "run"), "--quiet", "--no-rrd")
    assert r.returncode == 0, r.stderr
    h = history(tmp_path / "run")
    assert [[p["seed"] for p in e["per_seed"]] for e in h] == [[3, 4, 5], [3, 4, 5]]
    for e in h:
        per = e["per_seed"]
        assert len({p["cost"] for p in per}) == 3  # the seeds are different turbulence
        assert e["cost"] == max(p["cost"] for p in per)
        assert e["objectives"]["energy"] == max(p["raw"]["power"] for p in per)
        assert e["terms"]["overshoot"] == max(p["terms"]["overshoot"] for p in per)
    # each per-seed value is that seed's own flight, as an ordinary campaign on it would score it
    c = load_campaign(cfg)
    setup = EvalSetup(mission=c.mission, cost=c.cost(), seed=4, wind=True, fixed_params=c.fixed_params)
    again = evaluate_in_process(setup, EvalRequest(1, h[1]["params"]))
    assert again.cost == h[1]["per_seed"][1]["cost"]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["flight_seeds"] == [3, 4, 5] and summary["aggregate"] == "max"


def test_receiver_objectives_are_cost_terms_only_when_weighted_or_named(tmp_path):
    import sitl
    from tuner.scoring.cost import RECEIVER_TERMS, CostSpec, flight_cost
    from tuner.scoring.noise_source import receiver_levels, source_swl_dB

    (tmp_path / "hop.yaml").write_text(HOP.replace("x: 30", "x: 60"))  # receivers 30 m from both ends
    rec = sitl.simulate(str(tmp_path / "hop.yaml"), wind=False, acoustics=None)
    swl = source_swl_dB(rec)
    from sitl.acoustics.receivers import OBJECTIVES

    assert RECEIVER_TERMS == OBJECTIVES  # the cost names them without importing the acoustics
    plain = flight_cost(rec, CostSpec(), swl_dB=swl)
    assert not set(RECEIVER_TERMS) & set(plain.raw)  # today's costs: nothing added
    spec = CostSpec(weights={**CostSpec().weights, "lamax_max_dBA": 2.0}, receivers=("exposed_area_m2",))
    assert spec.receiver_terms() == ("lamax_max_dBA", "exposed_area_m2")
    heard = receiver_levels(rec, spec.receiver_terms())
    c = flight_cost(rec, spec, swl_dB=swl, receivers=heard)
    assert c.raw["lamax_max_dBA"] == heard["lamax_max_dBA"] and 40.0 < heard["lamax_max_dBA"] < 120.0
    assert c.terms["lamax_max_dBA"] == 2.0 * heard["lamax_max_dBA"] and c.terms["exposed_area_m2"] == 0.0
    assert c.total == pytest.approx(plain.total + 2.0 * heard["lamax_max_dBA"])
    assert c.metrics["exposed_area_m2"] == heard["exposed_area_m2"]
    off = CostSpec(weights=spec.weights, acoustics=False)
    assert off.receiver_terms() == () and flight_cost(rec, off).metrics["noise_model"] == "off"


def test_a_runaway_flight_is_heard_up_to_its_last_sound_row(tmp_path):
    """GIVEN a flight whose position runs off to 1e127 m before its crash row (an x500 ZN validation flight
    did), WHEN its receiver levels are computed, THEN they are those of the rows before the runaway, not a
    receiver grid too large for numpy (the campaign's validation died on that)."""
    import sitl
    from tuner.scoring.noise_source import DIVERGED_POSITION_M, receiver_levels

    (tmp_path / "hop.yaml").write_text(HOP.replace("x: 30", "x: 60"))
    rec = sitl.simulate(str(tmp_path / "hop.yaml"), wind=False, acoustics=None)
    n = len(rec.t_s)
    sound = receiver_levels(rec, ("lamax_max_dBA",))
    pos = np.array(rec.position_ned_m)
    pos[n - 5:] = 1e200 * np.sign(pos[n - 5:] + 0.5)  # (1e127 in that flight; squared here it overflows too)
    class Runaway:  # the record with the run-off position
        position_ned_m = pos

        def __getattr__(self, name):
            return getattr(rec, name)

    runaway = Runaway()
    assert np.abs(runaway.position_ned_m).max() > DIVERGED_POSITION_M
    heard = receiver_levels(runaway, ("lamax_max_dBA",))
    assert np.isfinite(heard["lamax_max_dBA"]) and abs(heard["lamax_max_dBA"] - sound["lamax_max_dBA"]) < 3.0
    # AND the whole scoring of it says nothing on the way: the overflows are its answer, not the user's warnings
    import warnings

    from tuner.backends.base import EvalSetup
    from tuner.backends.evaluation import score_flight
    from tuner.scoring.cost import CostSpec

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = score_flight(EvalSetup(mission=str(tmp_path / "hop.yaml"), cost=CostSpec(),
                                     seed=0, wind=False, fixed_params={}), EvalRequest(0, {}), runaway, None, 0.0)
    assert res.ok


def test_tuner_fly_reports_the_receiver_objectives_in_json_and_when_asked(tmp_path, capsys):
    from tuner.scoring.cost import RECEIVER_TERMS

    hop = tmp_path / "hop.yaml"
    hop.write_text(HOP.replace("x: 30", "x: 60"))
    plain = cli(capsys, "fly", "--mission", str(hop), "--no-wind").stdout
    asked = cli(capsys, "fly", "--mission", str(hop), "--no-wind", "--receivers").stdout
    b = json.loads(cli(capsys, "fly", "--mission", str(hop), "--no-wind", "--json").stdout)
    assert not any(k in plain for k in RECEIVER_TERMS) and all(k in asked for k in RECEIVER_TERMS)
    assert set(RECEIVER_TERMS) <= set(b["metrics"])
    assert f"{b['cost']:.6g}" in plain  # weight 0 in configs/cost.yaml: the same cost
    assert all(isinstance(b["metrics"][k], float) for k in RECEIVER_TERMS)
