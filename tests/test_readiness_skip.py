"""The readiness rule's cost: a quick check skipped where its deficit cannot change what the search does."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import tuner.campaign.readiness as R
from tuner.backends.evaluation import skipped_readiness
from tuner.optimizers.gwo import GreyWolfOptimizer


def test_gwo_says_above_which_cost_nothing_it_does_changes():
    """GIVEN a GWO pack of 4 THEN there is no bound before three leaders exist, and after a generation it is
    delta's (the third-best) cost; a value above it told for the next generation leaves the leaders as they
    would be with any other value above it."""
    opt = GreyWolfOptimizer(dim=3, seed=1, population=4)
    assert opt.irrelevant_above() is None
    gen = opt.ask()
    assert opt.irrelevant_above() is None
    opt.tell([c.id for c in gen], [5.0, 1.0, 3.0, 2.0])
    assert opt.irrelevant_above() == 3.0
    nxt = opt.ask()
    states = []
    for high in (3.5, 1e9):  # both above the bound: the same leaders, the same next generation
        o = GreyWolfOptimizer(dim=3, seed=1, population=4)
        o.load_state_dict(opt.state_dict())
        o.tell([c.id for c in nxt], [0.5, high, 2.5, 7.0])
        states.append((o._leaders_cost.copy(), o._leaders_x.copy(), np.array([c.x for c in o.ask()])))
    assert np.array_equal(states[0][0], states[1][0]) and np.array_equal(states[0][1], states[1][1])
    assert np.array_equal(states[0][2], states[1][2])


def test_skipped_readiness_only_above_the_bound():
    assert skipped_readiness(10.0, None) is None
    assert skipped_readiness(10.0, 10.0) is None  # ties are checked (a tie can be a leader)
    assert skipped_readiness(math.inf, 1.0) is None
    s = skipped_readiness(10.5, 10.0)
    assert s["skipped"] and s["deficit"] is None and s["bound"] == 10.0
    assert R.penalised(10.5, s, 10.0) == 10.5  # told its plain cost: a lower bound of the penalised value


def _history(run):
    return [json.loads(x) for x in (run / "history.jsonl").read_text().splitlines()]


def test_a_skipped_check_changes_nothing_the_search_does_and_never_makes_a_set_look_good(tmp_path, monkeypatch):
    """GIVEN a small GWO (local backend, packs of 4) whose quick check is faked (a deficit that grows with the
    rate gain), flown once checking every candidate and once skipping the checks above the optimizer's bound
    THEN both fly the same candidates with the same costs, tell the same values wherever a check ran, end with
    the same optimizer leaders and the same best.params; some checks were skipped, and every skipped candidate's
    plain cost, and so its penalised value, is above the bound (never a leader, never the best so far)."""
    import tuner.backends.evaluation as ev
    from test_readiness import Result, campaign, run_campaign

    def fake(params, vehicle, criteria):
        return {"deficit": max(0.0, params["MC_ROLLRATE_P"] - 0.12) * 20.0, "margins": {}, "steps": {},
                "error": None, "wall_s": 0.0}

    monkeypatch.setattr(ev, "quick_readiness", fake)
    runs = {}
    for skip in (False, True):
        monkeypatch.setattr(R, "SKIP_IRRELEVANT", skip)
        run = tmp_path / f"run-{skip}"
        summary = run_campaign(campaign(tmp_path, "validation: false\n", name=f"skip{skip}", budget=24), run,
                               lambda p, **kw: Result(True))
        runs[skip] = (summary, _history(run), json.loads((run / "checkpoint.json").read_text())["optimizer"])
    (s0, h0, o0), (s1, h1, o1) = runs[False], runs[True]
    assert [e["x"] for e in h0] == [e["x"] for e in h1]
    assert [e["cost"] for e in h0] == [e["cost"] for e in h1]
    skipped = [e for e in h1 if R.skipped(e)]
    assert skipped, "the bound never applied: the test does not test the skip"
    by0 = {e["index"]: e for e in h0}
    for e in h1:
        if R.skipped(e):
            b = e["readiness"]["bound"]
            assert e["cost"] > b and by0[e["index"]]["penalised_cost"] > b
            assert e["penalised_cost"] == e["cost"]
        else:
            assert e["penalised_cost"] == by0[e["index"]]["penalised_cost"]
    # the optimizer's own state (wolves, leaders, generation), its random stream and its best are the same
    for k in ("impl", "rng", "best_x", "best_cost", "n_told"):
        assert o0[k] == o1[k], k
    assert s0["best"]["index"] == s1["best"]["index"]
    assert (tmp_path / "run-True" / "best.params").read_text() == (tmp_path / "run-False" / "best.params").read_text()


class _Cfg:
    verify = {"candidates": 3, "penalty": 10.0}


def test_the_recommendation_order_checks_skipped_sets_that_reach_its_first_places():
    """GIVEN a history whose 2nd and 4th lowest plain costs were skipped (told their plain cost) THEN the order
    has them checked before it is used, and ranks the 2nd (found unflyable here) where its penalised value
    puts it; the first places are those of a search that checked everything."""
    def entry(i, cost, deficit):
        e = {"index": i, "ok": True, "cost": cost, "params": {"i": i}}
        if deficit is None:
            e["readiness"] = skipped_readiness(cost, cost - 1.0)
            e["penalised_cost"] = cost
        else:
            e["readiness"] = {"deficit": deficit}
            e["penalised_cost"] = R.penalised(cost, e["readiness"], 10.0)
        return e

    hist = [entry(1, 1.0, 0.0), entry(2, 2.0, None), entry(3, 3.0, 0.0), entry(4, 4.0, None), entry(5, 5.0, 0.0)]
    true_deficit = {2: 1.0, 4: 0.0}
    calls = []

    def check(cfg, params):
        calls.append(params["i"])
        return {"deficit": true_deficit[params["i"]], "wall_s": 0.0}

    order = R.recommendation_order(_Cfg(), hist, 3, check=check)
    assert [e["index"] for e in order[:3]] == [1, 3, 4]
    assert sorted(calls) == [2, 4]  # both reached the first three places at some point; nothing else is flown
    assert all(not R.skipped(e) for e in order[:3])
    assert order[-1]["index"] == 2 and order[-1]["penalised_cost"] == pytest.approx(22.0)
