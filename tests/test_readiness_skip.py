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


def test_gwo_bound_tightens_with_the_values_known_for_its_pending_generation():
    """GIVEN a GWO pack of 4 THEN values of pending members (and only of members) tighten the bound: the first
    generation already has one once three of its values are known; a value above it, told for any other member,
    leaves the leaders and the next generation as the true value would."""
    opt = GreyWolfOptimizer(dim=3, seed=2, population=4)
    gen = opt.ask()
    ids = [c.id for c in gen]
    assert opt.irrelevant_above({ids[0]: 4.0, ids[1]: 2.0}) is None  # two values: any third may lead
    assert opt.irrelevant_above({ids[0]: 4.0, ids[1]: 2.0, ids[2]: 3.0}) == 4.0
    assert opt.irrelevant_above({ids[0]: 4.0, ids[1]: 2.0, 99: 1.0}) is None  # 99 is no member
    assert opt.irrelevant_above({ids[0]: 4.0, ids[1]: 2.0, ids[2]: math.inf}) is None
    bound = opt.irrelevant_above({ids[0]: 4.0, ids[1]: 2.0, ids[2]: 3.0})
    states = []
    for last in (bound + 0.5, 1e9):  # the fourth member above the bound: its value changes nothing
        o = GreyWolfOptimizer(dim=3, seed=2, population=4)
        o.load_state_dict(opt.state_dict())
        o.tell(ids, [4.0, 2.0, 3.0, last])
        states.append((o._leaders_cost.copy(), o._leaders_x.copy(), np.array([c.x for c in o.ask()])))
    for a, b in zip(*states):
        assert np.array_equal(a, b)
    opt.tell(ids, [4.0, 2.0, 3.0, 5.0])
    nxt = [c.id for c in opt.ask()]
    assert opt.irrelevant_above() == 4.0  # the leaders' third
    assert opt.irrelevant_above({nxt[0]: 1.0, nxt[1]: 0.5}) == 2.0
    assert opt.irrelevant_above({ids[0]: 0.1, ids[1]: 0.1}) == 4.0  # told members of the last generation: ignored


def test_deficit_room_puts_the_told_value_above_the_bound_once_rounded():
    from tuner.backends.evaluation import deficit_room

    assert deficit_room(10.0, None, 10.0) is None and deficit_room(10.0, 20.0, None) is None
    assert deficit_room(0.0, 1.0, 10.0) is None and deficit_room(10.0, math.inf, 10.0) is None
    room = deficit_room(100.0, 150.0, 10.0)
    assert room == pytest.approx(0.05, abs=2e-6) and room > 0.05
    d = round(room + 1e-9, 6)  # just past the room, as the history keeps it
    assert R.penalised(100.0, {"deficit": d}, 10.0) > 150.0
    assert deficit_room(-100.0, -50.0, 10.0) == pytest.approx(0.05, abs=2e-6)  # |cost| scales the penalty


def test_the_real_quick_check_stopped_past_its_room_reports_a_lower_bound():
    """GIVEN ZN (paper_quad: short of the limits on several loops) THEN the check stopped at a room below its
    deficit (and below UNFLYABLE) reports a partial deficit above the room and at most the whole one; with room
    above the whole deficit, or at least UNFLYABLE, it is the whole check, reading for reading."""
    from tuner.verify import criteria as C
    from tuner.verify.quick import UNFLYABLE, quick_margins
    from conftest import CONFIGS
    from sitl.params.store import read_params_file

    crit = C.load_criteria(None)
    zn = read_params_file(CONFIGS / "baselines" / "zn_paper_quad.params")
    full = quick_margins(zn, None, crit)
    assert full.deficit > 1.0 and not full.partial and full.error is None
    for room in (0.0, 0.5 * min(full.deficit, UNFLYABLE)):
        r = quick_margins(zn, None, crit, deficit_above=room)
        assert r.partial and room < r.deficit <= full.deficit + 1e-12
        assert r.to_dict()["partial"] is True
    assert quick_margins(zn, None, crit, deficit_above=full.deficit + 0.1).to_dict() == full.to_dict()
    if full.deficit > UNFLYABLE:
        assert quick_margins(zn, None, crit, deficit_above=UNFLYABLE).to_dict() == full.to_dict()


def test_skipped_readiness_only_above_the_bound():
    assert skipped_readiness(10.0, None) is None
    assert skipped_readiness(10.0, 10.0) is None  # ties are checked (a tie can be a leader)
    assert skipped_readiness(math.inf, 1.0) is None
    s = skipped_readiness(10.5, 10.0)
    assert s["skipped"] and s["deficit"] is None and s["bound"] == 10.0
    assert R.penalised(10.5, s, 10.0) == 10.5  # told its plain cost: a lower bound of the penalised value


def _history(run):
    return [json.loads(x) for x in (run / "history.jsonl").read_text().splitlines()]


def _fake_check(params, vehicle, criteria, deficit_above=None):
    """The quick check faked: a deficit that grows with the rate gain; stopped early (a lower bound above the
    room) once past the room it is given."""
    d = max(0.0, params["MC_ROLLRATE_P"] - 0.12) * 20.0
    out = {"deficit": d, "margins": {}, "steps": {}, "error": None, "wall_s": 0.0}
    if deficit_above is not None and d > deficit_above:
        out.update(deficit=0.5 * (deficit_above + d), partial=True)
    return out


def test_a_skipped_check_changes_nothing_the_search_does_and_never_makes_a_set_look_good(tmp_path, monkeypatch):
    """GIVEN a small GWO (local backend, packs of 4) whose quick check is faked (a deficit that grows with the
    rate gain; stopped early, a lower bound, once it is past the room it is given), flown once checking every
    candidate in full and once skipping or stopping the checks above the optimizer's bound THEN both fly the
    same candidates with the same costs, tell the same values wherever a check ran in full, end with the same
    optimizer leaders and the same best.params; some checks were skipped and some stopped, and every such
    candidate's told value, and its true penalised value, is above the bound (never a leader, never the best
    so far)."""
    import tuner.backends.evaluation as ev
    from test_readiness import Result, campaign, run_campaign

    monkeypatch.setattr(ev, "quick_readiness", _fake_check)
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
    skipped = [e for e in h1 if (e.get("readiness") or {}).get("skipped")]
    stopped = [e for e in h1 if (e.get("readiness") or {}).get("partial")]
    assert skipped and stopped, "the bound never applied: the test does not test the skip and the stop"
    assert not any(R.skipped(e) for e in h0)
    by0 = {e["index"]: e for e in h0}
    for e in h1:
        b = (e.get("readiness") or {}).get("bound")
        if e in skipped:
            assert e["cost"] > b and by0[e["index"]]["penalised_cost"] > b
            assert e["penalised_cost"] == e["cost"]
        elif e in stopped:  # told a lower bound of its value, above the bound
            assert b < e["penalised_cost"] < by0[e["index"]]["penalised_cost"]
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


class _Scrambled:
    """A backend double: flies each request (and quick check) in-process at once, but hands the results back in
    an order of its own (a seeded random pick among those out, or in order): how flights of unequal length come
    back."""

    name = "scrambled"
    notes: list = []

    def __init__(self, setup, workers: int, seed: int | None) -> None:
        import random
        import threading

        self.setup, self.workers = setup, workers
        self.rng = None if seed is None else random.Random(seed)
        self.out: list = []
        self.lock = threading.Lock()
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._resolve, daemon=True)

    def _resolve(self) -> None:
        import time

        idle = 0
        while not self.done.is_set():
            time.sleep(0.0003)
            with self.lock:
                if not self.out:
                    continue
                if self.rng is not None and len(self.out) < self.workers and idle < 200:
                    # give the loop ~60 ms to send another, so there is a choice (the flights release the GIL,
                    # so this thread wakes while one is flown: a shorter wait mostly found one out)
                    idle += 1
                    continue
                idle = 0
                k = 0 if self.rng is None else self.rng.randrange(len(self.out))
                fut, res = self.out.pop(k)
            fut.set_result(res)

    def submit(self, req):
        from concurrent.futures import Future

        from tuner.backends.evaluation import evaluate_in_process

        fut = Future()
        res = evaluate_in_process(self.setup, req)
        with self.lock:
            self.out.append((fut, res))
        return fut

    def submit_check(self, values, vehicle, criteria, deficit_above):
        from concurrent.futures import Future

        from tuner.backends.evaluation import quick_readiness

        fut = Future()
        out = quick_readiness(values, vehicle, criteria, deficit_above)
        with self.lock:
            self.out.append((fut, out))
        return fut

    def evaluate(self, req):
        return self.submit(req).result()

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.done.set()
        self.thread.join()


def test_the_bounds_and_what_they_skip_do_not_depend_on_the_order_results_come_back(tmp_path, monkeypatch):
    """GIVEN the faked quick check of the test above and 2 workers whose results come back in order, and in two
    scrambled orders (flights and quick checks) THEN every history line (bounds, skips, stopped checks, told
    values) is the same: a check's bound reads only the values of the places two or more before it in its
    generation's cost order (tuner.campaign.check_order), each waited for, and one handed out while the last
    flight flies (early) is one the order gives the same bound."""
    import tuner.backends.evaluation as ev
    from test_readiness import campaign
    from tuner.campaign.config import load_campaign
    from tuner.campaign.loop import Campaign

    from tuner.campaign.check_order import GenerationChecks

    monkeypatch.setattr(ev, "quick_readiness", _fake_check)
    handed_early = []
    early = GenerationChecks.early
    monkeypatch.setattr(GenerationChecks, "early", lambda self: handed_early.extend(out := early(self)) or out)
    cfg_path = campaign(tmp_path, "validation: false\n", name="order", budget=24)
    lines = {}
    for order in (None, 1, 2):
        cfg = load_campaign(cfg_path).with_overrides(workers=2)
        run = tmp_path / f"run-{order}"
        c = Campaign(cfg, run, progress=False, write_rrd=False, verifier=lambda p, **kw: _Passes())
        c._backend = _Scrambled(cfg.eval_setup(), 2, order)
        c.run()
        hist = _history(run)
        for e in hist:
            for k in ("wall_s", "t_s", "sum"):
                e.pop(k, None)
        lines[order] = sorted(hist, key=lambda e: e["index"])  # written as they come back
    came = [[e["index"] for e in _history(tmp_path / f"run-{k}")] for k in (1, 2)]
    assert all(c != sorted(c) for c in came), "the results came back in order: the test does not test the order"
    assert any(R.skipped(e) for e in lines[None])
    assert handed_early, "no check was handed out before its generation had flown: the test does not test that"
    assert lines[1] == lines[None] and lines[2] == lines[None]


class _Passes:
    passed = True

    def to_dict(self):
        return {"passed": True, "criteria": []}


@pytest.mark.parametrize("name", ["zn", "growing", "takeoff"])
def test_a_stopped_check_tells_what_the_whole_check_would_wherever_it_matters(name):
    """GIVEN ZN (short of margin, flyable) and a set whose closed loop grows in the tail (deficit UNFLYABLE) while its
    rate steps alone read ~280 (tests/data/tc1_growing_overshooting.params) WHEN checked with rooms on both sides of
    their whole deficit and of UNFLYABLE (below it the rate steps go first, at or above it the identification
    and the tail) THEN at or below the room it is the whole check, reading for reading, and above it the stopped
    check is above the room too: the search sees the same whatever the order. Fails when the steps go first at a
    room above UNFLYABLE (the growing set then stops on its ~280 where the whole check tells 10). The same for a
    set whose margins and steps sum ~45 and that finds no steady hover from its own takeoff, the last experiment
    (tests/data/tc1_takeoff_unsettled.params): fails when a check stops at a room between 10 and ~45 (it then
    tells ~45 where the whole check tells 10: tc1 diverged so at generation 1 with the checks in cost order)."""
    from tuner.verify import criteria as C
    from tuner.verify.quick import UNFLYABLE, quick_margins
    from conftest import CONFIGS, REPO
    from sitl.params.store import read_params_file

    crit = C.load_criteria(None)
    params = (read_params_file(CONFIGS / "baselines" / "zn_paper_quad.params") if name == "zn"
              else read_params_file(REPO / "tests" / "data" / "tc1_growing_overshooting.params"))
    if name == "takeoff":
        params = read_params_file(REPO / "tests" / "data" / "tc1_takeoff_unsettled.params")
    full = quick_margins(params, None, crit)
    if name == "growing":
        assert full.deficit == UNFLYABLE and "growing" in full.error
    if name == "takeoff":
        assert full.deficit == UNFLYABLE and "own takeoff" in full.error
        assert quick_margins(params, None, crit, deficit_above=9.99).deficit > 9.99  # its other readings alone
    for room in (0.05, 0.5 * full.deficit, full.deficit + 0.01, 0.99 * UNFLYABLE, UNFLYABLE + 2.0, 20.6, 300.0):
        r = quick_margins(params, None, crit, deficit_above=room)
        if full.deficit <= room:
            assert r.to_dict() == full.to_dict(), room
        else:
            assert r.deficit > room, (room, r.to_dict())


def _third_best(leaders):
    def bound_of(told):
        pool = sorted(list(leaders) + list(told.values()))
        return pool[2] if len(pool) >= 3 else None
    return bound_of


def test_a_generation_is_checked_lowest_cost_first_each_bound_reading_only_settled_places():
    """GIVEN a generation of six (ids 10-15) with two leaders (1, 2) known, checked two at a time THEN nothing is
    handed out before all six have flown; the two cheapest go first with the leaders' bound (none: two values);
    the third place waits for the first's value and reads it; a member whose plain cost is above its bound is
    decided without a check, and so is every dearer one; a failed flight (no cost) is never checked."""
    from tuner.campaign.check_order import GenerationChecks

    g = GenerationChecks(range(10, 16), 2, _third_best([1.0, 2.0]))
    costs = {10: 5.0, 11: 3.0, 12: 9.0, 13: None, 14: 4.0, 15: 8.0}
    for i, c in list(costs.items())[:-1]:
        g.flown(i, c)
        assert g.advance() == ([], [])
    g.flown(15, costs[15])
    assert g.advance() == ([(11, None), (14, None)], [])  # cost order 11, 14, 10, 15, 12
    assert g.advance() == ([], [])  # place 2 (#10) reads place 0 (#11): not back yet
    g.checked(14, 4.5)
    assert g.advance() == ([], [])
    # #11 told 30 (short of margin): place 2 (#10) reads it, the third of 1, 2, 30; place 3 (#15, 8.0) reads
    # places 0-1, the third of 1, 2, 4.5, 30: above it, decided without a check, while #10 is out
    g.checked(11, 30.0)
    assert g.advance() == ([(10, 30.0)], [(15, 4.5)])
    assert not g.done()
    g.checked(10, 6.0)  # place 4 (#12, 9.0) reads places 0-2
    assert g.advance() == ([], [(12, 4.5)])
    assert g.done()


def test_a_member_sure_of_a_first_place_is_checked_while_the_last_flight_flies_with_the_orders_bound():
    """GIVEN a generation of four checked two at a time, leaders 1, 2, 7 WHEN three have flown THEN the cheapest of
    them is handed out early, with the leaders' bound (its place is 0 or 1 whatever the last one costs), once;
    with two unflown nothing is; the order then hands out the rest as it would have, never that one again, and
    the places after it wait for its value: the same bounds and skips as without the early check."""
    from tuner.campaign.check_order import GenerationChecks

    def run(early: bool):
        g = GenerationChecks(range(10, 14), 2, _third_best([1.0, 2.0, 7.0]))
        out = []
        g.flown(10, 5.0)
        g.flown(11, 3.0)
        assert g.early() == []  # two unflown: #11 could still be third
        g.flown(12, 9.0)
        if early:
            assert g.early() == [(11, 7.0)] and g.early() == []
            out.append((11, 7.0))
        g.flown(13, 2.0)
        assert g.early() == []
        check, skip = g.advance()  # order 13, 11, 10, 12
        out += check
        assert skip == [] and (11, 7.0) in out and (13, 7.0) in out
        g.checked(13, 2.5)
        check, skip = g.advance()  # place 2 (#10) reads place 0: 2.5, below its 5.0; place 3 waits for #11
        assert (check, skip) == ([], [(10, 2.5)])
        assert not g.done()
        g.checked(11, 4.0)
        assert g.advance() == ([], [(12, 2.5)]) and g.done()
        return sorted(out)

    assert run(True) == run(False)


def test_a_generation_resumed_keeps_the_places_and_values_of_what_it_recorded_and_a_cut_one_orders_what_flew():
    """GIVEN the same generation with #11 and #10 resolved before a kill (known from the history) THEN the rest
    is handed out with the bounds an uninterrupted run gives; and a generation cut short by a budget orders
    what flew."""
    from tuner.campaign.check_order import GenerationChecks

    g = GenerationChecks(range(10, 16), 2, _third_best([1.0, 2.0]))
    g.known(11, 3.0, 30.0)
    g.known(10, 5.0, 6.0)
    for i, c in ((12, 9.0), (13, None), (14, 4.0), (15, 8.0)):
        g.flown(i, c)
    assert g.advance() == ([(14, None)], [])
    g.checked(14, 4.5)
    assert g.advance() == ([], [(15, 4.5), (12, 4.5)]) and g.done()
    cut = GenerationChecks(range(10, 16), 2, _third_best([1.0, 2.0]))
    cut.flown(12, 9.0)
    cut.flown(11, 3.0)
    assert cut.advance() == ([], [])
    cut.cut()
    assert cut.advance() == ([(11, None), (12, None)], [])


def test_a_run_interrupted_mid_generation_resumes_to_the_same_history_checks_included(tmp_path, monkeypatch):
    """GIVEN the faked quick check, packs of 4 and 2 workers, a run interrupted after its sixth history line
    (mid-way through the second generation's checks) and resumed THEN its history is the uninterrupted run's,
    line for line (bounds, skips, stopped checks, told values): the generation out keeps the places and values
    of what it recorded, and the rest is flown and checked again as it would have been."""
    import tuner.backends.evaluation as ev
    from test_readiness import campaign
    from tuner.campaign.config import load_campaign
    from tuner.campaign.loop import Campaign, _Loop

    monkeypatch.setattr(ev, "quick_readiness", _fake_check)
    cfg_path = campaign(tmp_path, "validation: false\n", name="resume", budget=16)
    cfg = load_campaign(cfg_path).with_overrides(workers=2)

    def go(run, resume=False):
        c = (Campaign.resume_from(run, progress=False, write_rrd=False, verifier=lambda p, **kw: _Passes())
             if resume else Campaign(cfg, run, progress=False, write_rrd=False, verifier=lambda p, **kw: _Passes()))
        c._backend = _Scrambled(cfg.eval_setup(), 2, None)
        return c.run()

    def lines(run):
        out = {}
        for e in _history(run):
            for k in ("wall_s", "t_s", "sum"):
                e.pop(k, None)
            out[e["index"]] = e
        return out

    go(tmp_path / "whole")
    real, count = _Loop._record, [0]

    def record(self, cand, res):
        entry = real(self, cand, res)
        count[0] += 1
        if count[0] == 6:
            raise KeyboardInterrupt
        return entry

    monkeypatch.setattr(_Loop, "_record", record)
    run = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        go(run)
    monkeypatch.setattr(_Loop, "_record", real)
    before = lines(run)
    assert len(before) == 6 and sorted(before)[-1] >= 4  # part of the second generation is in the history
    go(run, resume=True)
    whole, resumed = lines(tmp_path / "whole"), lines(run)
    assert any(R.skipped(e) for e in whole.values())
    assert resumed == whole
