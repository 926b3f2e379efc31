"""The readiness rule (only sets that pass `tuner verify` are recommended), robust_vehicles, held-out validation."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from conftest import CONFIGS, in_process, one_line_error
from test_tuner_objectives import HOP
from tuner.cli import main


def campaign(tmp: Path, extra: str = "", *, name="ready", budget=8, wind="false", multi=False) -> Path:
    (tmp / "hop.yaml").write_text(HOP)
    p = tmp / f"{name}.yaml"
    head = ("optimizer: nsga2\noptimizer_options: {nsga2: {population: 4}}\n"
            "objectives: [mission_time, energy]\nconstraints: [completed]\n") if multi else \
        "optimizer: gwo\noptimizer_options: {gwo: {population: 4}}\n"
    p.write_text(f"""name: {name}
mission: hop.yaml
search_space: {CONFIGS / 'search_spaces' / 'tight.yaml'}
cost: {CONFIGS / 'cost.yaml'}
fixed_params: {CONFIGS / 'baselines' / 'zn_paper_quad.params'}
wind: {wind}
acoustics: false
seed: 5
{head}budget: {{evaluations: {budget}}}
backend: local
workers: 1
""" + extra)
    return p


class Result:
    """What tuner.verify.verify_params returns, as far as the campaign reads it."""

    def __init__(self, passed: bool, why: str = "phase_margin_roll") -> None:
        self.passed = passed
        self.criteria = [{"name": why, "value": 30.0 if not passed else 60.0, "limit": 45.0, "passed": passed,
                          "vehicle": "nominal"}]

    def to_dict(self) -> dict:
        return {"passed": self.passed, "criteria": self.criteria}

    def summary_line(self) -> str:
        return f"{'PASS' if self.passed else 'FAIL'} {self.criteria[0]['name']}"


class Verifier:
    """A test double: fails the sets ``fails(params, history)`` picks; records every call."""

    def __init__(self, run: Path, fails) -> None:
        self.run, self.fails, self.calls = run, fails, []

    def __call__(self, params, vehicle=None, criteria=None, robust=True):
        self.calls.append(dict(params))
        hist = [json.loads(line) for line in (self.run / "history.jsonl").read_text().splitlines()]
        return Result(not self.fails(params, hist))


def ranked(hist):
    """In order of merit: the value the search ranked on (the penalised cost under the search constraint)."""
    from tuner.campaign.readiness import told_cost

    return sorted((e for e in hist if e["ok"]), key=lambda e: (told_cost(e), e["index"]))


def same(params, entry) -> bool:
    return all(params[k] == v for k, v in entry["params"].items())


def read_params(p: Path) -> dict:
    from sitl.params.store import read_params_file

    return read_params_file(p)


def run_campaign(cfg_path: Path, run: Path, verifier, **kw):
    from tuner.campaign.loop import Campaign
    from tuner.campaign.config import load_campaign

    return Campaign(load_campaign(cfg_path), run, progress=False, write_rrd=False, verifier=verifier, **kw).run()


def test_a_set_that_fails_verify_never_becomes_best_params(tmp_path):
    run = tmp_path / "run"
    v = Verifier(run, lambda p, h: same(p, ranked(h)[0]))  # the best-cost candidate fails
    summary = run_campaign(campaign(tmp_path, "validation: false\n"), run, v)
    hist = json.loads("[" + ",".join((run / "history.jsonl").read_text().splitlines()) + "]")
    order = ranked(hist)
    # THEN best.params is the second-best candidate, which passes
    assert summary["best"]["index"] == order[1]["index"] != order[0]["index"]
    best = read_params(run / "best.params")
    assert all(best[k] == pytest.approx(v_) for k, v_ in order[1]["params"].items())
    assert not (run / "best_unverified.params").exists()
    # AND the summary records both results, the failure named
    s = json.loads((run / "summary.json").read_text())
    r = s["readiness"]
    assert r["verified"] is True and r["best"] == order[1]["index"] and r["failed"] == [order[0]["index"]]
    assert {x["index"]: x["passed"] for x in r["results"]} == {order[0]["index"]: False, order[1]["index"]: True}
    assert r["results"][0]["result"]["criteria"][0]["name"] == "phase_margin_roll"
    assert f"#{order[0]['index']} (phase_margin_roll" in r["message"]
    assert len(v.calls) == 2  # best first, stopping at the first pass
    # the fixed (baseline) parameters are part of what is verified, as best.params holds them
    assert v.calls[0]["MC_ROLLRATE_K"] == pytest.approx(read_params(CONFIGS / "baselines" / "zn_paper_quad.params")
                                                        ["MC_ROLLRATE_K"])


def test_no_passing_set_writes_no_best_params_and_says_so(tmp_path, capsys):
    run = tmp_path / "run"
    v = Verifier(run, lambda p, h: True)
    cfg = campaign(tmp_path, "validation: false\nverify: {candidates: 3}\n")
    run.mkdir()
    (run / "best.params").write_text("stale\n")  # nothing of an earlier answer may survive
    import shutil

    shutil.rmtree(run)
    summary = run_campaign(cfg, run, v)
    assert summary["best"] is None and len(v.calls) == 4  # the 3 best, then the baseline for comparison
    assert summary["readiness"]["baseline"]["passed"] is False and "the baseline" in summary["readiness"]["message"]
    assert v.calls[3]["MC_ROLLRATE_P"] == pytest.approx(read_params(CONFIGS / "baselines" / "zn_paper_quad.params")
                                                        ["MC_ROLLRATE_P"])
    assert not (run / "best.params").exists()
    order = ranked([json.loads(x) for x in (run / "history.jsonl").read_text().splitlines()])
    unverified = read_params(run / "best_unverified.params")
    assert all(unverified[k] == pytest.approx(x) for k, x in order[0]["params"].items())
    s = json.loads((run / "summary.json").read_text())
    assert s["readiness"]["verified"] is False and s["readiness"]["message"].startswith("NO FLYABLE SET")
    assert s["best_unverified"]["index"] == order[0]["index"] and s["files"]["best_params"] is None
    # tried best first, in order of cost, and no more than verify.candidates
    assert [x["index"] for x in s["readiness"]["results"]] == [e["index"] for e in order[:3]]
    assert s["readiness"]["failed"] == [e["index"] for e in order[:3]]
    # the command's last lines say it plainly
    from tuner.cli import _print_recommendation
    from types import SimpleNamespace

    capsys.readouterr()
    _print_recommendation(s, SimpleNamespace(paths=SimpleNamespace(root=run)))
    out = capsys.readouterr().out.strip().splitlines()
    assert "NO FLYABLE SET" in out[-2] and "best_unverified.params" in out[-1]


def test_a_resumed_run_verifies_at_its_end_and_an_interrupted_one_leaves_no_best_params(tmp_path, monkeypatch):
    from tuner.campaign.loop import Campaign, _Loop

    run = tmp_path / "run"
    v = Verifier(run, lambda p, h: False)
    cfg = campaign(tmp_path, "validation: false\n", budget=8)
    real = _Loop._record
    count = [0]

    def record(self, cand, res):
        count[0] += 1
        if count[0] == 5:
            raise KeyboardInterrupt
        return real(self, cand, res)

    monkeypatch.setattr(_Loop, "_record", record)
    with pytest.raises(KeyboardInterrupt):
        run_campaign(cfg, run, v)
    monkeypatch.setattr(_Loop, "_record", real)
    assert not (run / "best.params").exists() and (run / "best_unverified.params").exists()
    s = json.loads((run / "summary.json").read_text())
    assert s["status"] == "interrupted" and "not verified" in s["readiness"]["message"] and not v.calls
    summary = Campaign.resume_from(run, progress=False, write_rrd=False, verifier=v).run()
    assert summary["status"] == "finished" and summary["readiness"]["verified"] and len(v.calls) == 1
    assert (run / "best.params").exists() and not (run / "best_unverified.params").exists()


def test_verify_false_keeps_the_best_cost_set_and_says_it_is_not_verified(tmp_path):
    run = tmp_path / "run"
    summary = run_campaign(campaign(tmp_path, "validation: false\nverify: false\n", budget=4), run,
                           lambda *a, **k: pytest.fail("verify: false must not verify"))
    assert summary["best"]["index"] == ranked([json.loads(x) for x in (run / "history.jsonl").read_text()
                                               .splitlines()])[0]["index"]
    assert (run / "best.params").exists() and "not verified" in summary["readiness"]["message"]


@pytest.mark.parametrize("extra, fragments", [
    ("verify: {candidates: 0}\n", ("verify.candidates: must be a positive integer",)),
    ("verify: {tries: 3}\n", ("verify.tries: unknown field",)),
    ("verify: maybe\n", ("verify: must be true, false or a mapping",)),
    ("verify: {criteria: nowhere.yaml}\n", ("nowhere.yaml",)),
    ("validation: {seeds: [0, 1, 2, 3, 4, 5]}\n", ("validation.seeds: seed 0 is also a seed the search flies",)),
    ("validation: {seeds: [100, 101]}\n", ("validation.seeds: at least 6 seeds",)),
    ("validation: {seeds: [100, 100, 101, 102, 103, 104]}\n", ("validation.seeds: seed 100 twice",)),
    ("validation: {mission: missing.yaml}\n", ("missing.yaml",)),
    ("validation: {runs: 3}\n", ("validation.runs: unknown field",)),
    ("validation: {baseline: missing.params}\n", ("missing.params",)),
    ("robust_vehicles: [inertia_+30, heavy]\n", ("robust_vehicles: unknown perturbed vehicle 'heavy'", "inertia_-30")),
    ("robust_vehicles: []\n", ("robust_vehicles: must list at least one",)),
    ("robust_vehicles: [motor_tau_x0.7, motor_tau_x0.7]\n", ("robust_vehicles: motor_tau_x0.7 twice",)),
])
def test_bad_readiness_keys_are_one_line_naming_file_and_field(tmp_path, capsys, extra, fragments):
    cfg = campaign(tmp_path, extra)
    r = in_process(main, ["run", "--config", cfg, "--out", tmp_path / "out", "--quiet"], capsys)
    one_line_error(r, *fragments)
    assert not (tmp_path / "out").exists()
    if "robust_vehicles" in extra or "verify." in fragments[0] or "validation." in fragments[0]:
        assert str(cfg) in r.stderr


def test_robust_vehicles_fly_each_candidate_on_every_perturbed_vehicle_and_aggregate(tmp_path):
    from tuner.backends.base import EvalRequest, EvalSetup
    from tuner.backends.evaluation import evaluate_in_process
    from tuner.campaign.config import load_campaign
    from tuner.objectives.perturbed import request_params

    cfg_path = campaign(tmp_path, "robust_vehicles: [inertia_+30, motor_tau_x1.5]\naggregate: max\n"
                                  "flight_seeds: [1, 2]\nvalidation: false\nverify: false\n", budget=2, wind="true")
    run = tmp_path / "run"
    run_campaign(cfg_path, run, None)
    h = [json.loads(x) for x in (run / "history.jsonl").read_text().splitlines()]
    c = load_campaign(cfg_path)
    for e in h:
        per = e["per_seed"]
        assert [(p["vehicle"], p["seed"]) for p in per] == [("inertia_+30", 1), ("inertia_+30", 2),
                                                            ("motor_tau_x1.5", 1), ("motor_tau_x1.5", 2)]
        assert e["cost"] == max(p["cost"] for p in per)
        # each flight is that perturbed vehicle's own: flown here directly, the same cost
        setup = EvalSetup(mission=c.mission, cost=c.cost(), seed=2, wind=True, fixed_params=c.fixed_params)
        again = evaluate_in_process(setup, EvalRequest(0, request_params(None, c.fixed_params, e["params"],
                                                                         "motor_tau_x1.5")))
        assert again.cost == per[3]["cost"]
        nominal = evaluate_in_process(setup, EvalRequest(0, e["params"]))
        assert nominal.cost != per[3]["cost"]  # a perturbed vehicle really flies differently
        assert e["params"] == {k: v for k, v in e["params"].items() if not k.startswith("SIH_")}  # the candidate's
    # the perturbation scales what the vehicle has: 1.5 x the airframe's 0.05 s motor time constant
    assert request_params(None, c.fixed_params, {}, "motor_tau_x1.5")["SIH_T_TAU"] == pytest.approx(0.075)
    assert request_params(None, c.fixed_params, {}, "inertia_-30")["SIH_IXX"] == pytest.approx(0.7 * 0.0038)


# --- validation statistics ------------------------------------------------------------------------------

def test_paired_t_interval_on_known_data():
    from tuner.objectives.paired_stats import compare, paired_t

    d = np.array([1.2, 0.3, -0.5, 2.0, 1.1, 0.8, 0.9, 1.5, -0.2, 0.7])
    t = paired_t(d)
    # mean 0.78, sd 0.75542, t(0.975, 9) = 2.262157: half width 0.540398
    assert t["estimate"] == pytest.approx(0.78)
    assert t["high"] - t["estimate"] == pytest.approx(2.262157 * 0.755425 / math.sqrt(10), rel=1e-5)
    row = compare("mission_time", np.zeros(10) + 50.0, 50.0 + d)
    assert row["statistic"] == "paired_t" and row["significant"] and row["verdict"] == "higher"


def test_hodges_lehmann_and_signed_rank_interval_on_known_data():
    from tuner.objectives.paired_stats import compare, hodges_lehmann, wilcoxon_k

    # exact two-sided 5 % critical values of the signed-rank statistic (tables: n=6: 0, 8: 3, 10: 8, 20: 52)
    assert [wilcoxon_k(n) for n in (5, 6, 8, 10, 20)] == [None, 1, 4, 9, 53]
    d = np.arange(1.0, 11.0) - 3.0  # -2 .. 7
    hl = hodges_lehmann(d)
    walsh = sorted((d[i] + d[j]) / 2 for i in range(10) for j in range(i, 10))
    assert hl["estimate"] == pytest.approx(np.median(walsh)) and hl["estimate"] == pytest.approx(2.5)
    assert (hl["low"], hl["high"]) == (walsh[8], walsh[-9])
    # a maximum over receivers is judged by the robust statistic; one wild seed does not make it significant
    base = np.array([70.1, 72.3, 68.9, 71.0, 73.8, 69.5, 70.7, 72.0, 71.4, 69.9])
    cand = base + np.array([-0.4, 0.3, -0.2, 0.1, -9.0, 0.2, -0.3, 0.4, -0.1, 0.2])
    row = compare("lamax_max_dBA", base, cand)
    assert row["statistic"] == "hodges_lehmann" and row["low"] < 0 < row["high"]
    assert row["significant"] is False and row["verdict"] == "not significant"
    # an outlier in the differences switches any value to the robust statistic
    assert compare("energy", base, cand)["statistic"] == "hodges_lehmann"


def test_not_significant_is_said_when_the_interval_contains_zero():
    from tuner.objectives.paired_stats import compare, describe

    rng = np.random.default_rng(0)
    base = 100 + rng.normal(0, 1, 10)
    row = compare("energy", base, base + rng.normal(0, 1, 10))
    assert row["low"] < 0 < row["high"]
    assert describe("energy", row, "J").endswith("not significant")
    assert compare("energy", base, base)["verdict"] == "no difference"


def test_validation_seeds_default_to_unseen_ones(tmp_path):
    from tuner.campaign.config import load_campaign
    from tuner.campaign.validation import seeds_of

    c = load_campaign(campaign(tmp_path, "flight_seeds: [999, 1000, 1003]\n", wind="true"))
    assert seeds_of(c) == list(range(1004, 1014))
    c = load_campaign(campaign(tmp_path, "validation: {seeds: {first: 50, count: 7}}\n", wind="true"))
    assert seeds_of(c) == list(range(50, 57))


def test_a_validated_single_objective_run_reports_paired_differences(tmp_path, capsys):
    run = tmp_path / "run"
    v = Verifier(run, lambda p, h: False)
    cfg = campaign(tmp_path, "validation: {seeds: {first: 500, count: 6}}\n", budget=4, wind="true")
    summary = run_campaign(cfg, run, v)
    val = json.loads((run / "validation.json").read_text())
    i = summary["best"]["index"]
    s = val["sets"][str(i)]
    assert val["seeds"] == list(range(500, 506)) and s["roles"] == ["best"]
    assert len(s["per_seed"]) == 6 and len(val["baseline"]["per_seed"]) == 6
    for k in ("cost", "mission_time", "energy"):
        row = s["comparison"][k]
        d = np.array([c[k] - b[k] for c, b in zip(s["per_seed"], val["baseline"]["per_seed"])])
        assert row["differences"] == pytest.approx(d.tolist())
        assert row["verdict"] in ("lower", "higher", "not significant", "no difference")
    # every validation flight is the seed's own: the baseline on seed 503, flown again here
    from tuner.backends.base import EvalRequest, EvalSetup
    from tuner.backends.evaluation import evaluate_in_process
    from tuner.campaign.config import load_campaign

    c = load_campaign(cfg)
    again = evaluate_in_process(EvalSetup(mission=c.mission, cost=c.cost(), seed=503, wind=True,
                                          fixed_params=c.fixed_params), EvalRequest(0, val["baseline"]["params"]))
    assert again.cost == pytest.approx(val["baseline"]["per_seed"][3]["cost"])
    assert summary["validation"]["sets"][str(i)]["lines"][0].startswith("cost: ")
    # and `tuner report` shows it
    r = in_process(main, ["report", str(run), "--rescore-seeds", "0"], capsys)
    assert r.returncode == 0, r.stderr
    text = (run / "report" / "report.md").read_text()
    assert "Held-out validation" in text and "readiness" in text.lower()


def test_a_front_chooses_knee_and_quietest_on_validated_values_and_pick_exports_only_passing(tmp_path, capsys):
    run = tmp_path / "run"
    failing: set = set()
    v = Verifier(run, lambda p, h: any(same(p, e) for e in h if e["index"] in failing))
    cfg = campaign(tmp_path, "validation: {seeds: {first: 500, count: 6}}\n", budget=16, wind="true", multi=True)
    summary = run_campaign(cfg, run, v)
    val = json.loads((run / "validation.json").read_text())
    front = [json.loads(x) for x in (run / "front.jsonl").read_text().splitlines()]
    assert {int(k) for k in val["sets"]} == {r["index"] for r in front}  # every front point re-flown
    obj = summary["objectives"]
    assert obj["chosen_on"] == "validated" and summary["best"]["index"] == obj["knee"]
    # the knee is the knee of the validated values
    from tuner.objectives.pareto import FrontRow, ranked

    held = [FrontRow(r["index"], r["params"], {k: val["sets"][str(r["index"])]["validated"][k]
                                                for k in ("mission_time", "energy")}, {}) for r in front]
    feasible = [h for h in held if val["sets"][str(h.index)]["completed_all"]] or held
    assert obj["knee"] == ranked(feasible, knee=True)[0].index
    # tuner pick exports the knee when it passes ...
    out = tmp_path / "knee.params"
    from tuner.campaign.pick import pick_and_export

    row = pick_and_export(run / "front.jsonl", out, knee=True, verifier=v)
    assert row.index == obj["knee"]
    # ... and never a failing point: the next in its order instead, with one line saying why
    assert len(front) > 1
    failing.add(obj["knee"])
    # (the campaign's own verdicts are reused by pick: drop them so this double decides)
    s = json.loads((run / "summary.json").read_text())
    assert [x["index"] for x in s["readiness"]["results"]][0] == obj["knee"]
    s["readiness"]["results"] = []
    (run / "summary.json").write_text(json.dumps(s))
    lines = []
    row = pick_and_export(run / "front.jsonl", out, knee=True, verifier=Verifier(run, v.fails),
                          log=lines.append)
    assert row.index != obj["knee"] and lines and f"#{obj['knee']} fails tuner verify" in lines[0]
    # all failing: refused, nothing written
    failing.update(r["index"] for r in front)
    out2 = tmp_path / "none.params"
    with pytest.raises(Exception) as exc:
        pick_and_export(run / "front.jsonl", out2, knee=True, verifier=Verifier(run, v.fails))
    assert "no point passes tuner verify" in str(exc.value) and not out2.exists()


def test_pick_exports_the_campaigns_fixed_parameters_under_the_point(tmp_path):
    # GIVEN a front campaign with a fixed parameter outside its search space (as MC_ROLLRATE_K on m300)
    run = tmp_path / "run"
    cfg = campaign(tmp_path, "validation: false\n", budget=8, multi=True)
    text = cfg.read_text().replace(f"fixed_params: {CONFIGS / 'baselines' / 'zn_paper_quad.params'}",
                                   "fixed_params: {MC_ROLLRATE_K: 0.8, MC_PITCHRATE_K: 0.8}")
    cfg.write_text(text)
    run_campaign(cfg, run, Verifier(run, lambda p, h: False))
    # WHEN tuner pick exports the knee
    from tuner.campaign.pick import pick_and_export

    out = tmp_path / "knee.params"
    row = pick_and_export(run / "front.jsonl", out, knee=True, verifier=Verifier(run, lambda p, h: False))
    # THEN the file is the set that was verified and flown: the fixed values and the point's own
    got = read_params(out)
    assert got["MC_ROLLRATE_K"] == pytest.approx(0.8) and got["MC_PITCHRATE_K"] == pytest.approx(0.8)
    assert all(got[k] == pytest.approx(v, rel=1e-6) for k, v in row.params.items())


def test_the_real_readiness_check_runs_on_a_campaign_when_installed(tmp_path):
    pytest.importorskip("tuner.verify")
    run = tmp_path / "run"
    summary = run_campaign(campaign(tmp_path, "validation: false\nverify: {candidates: 2}\n", budget=4), run, None)
    r = summary["readiness"]
    assert r["results"] and all("result" in x or "error" in x for x in r["results"])
    assert (run / "best.params").exists() == (summary["best"] is not None)


def test_the_study_marks_winners_that_fail_verify(tmp_path):
    from tuner.study.render import _readiness_md
    from tuner.study.tables import winner_readiness

    ok, bad, none = tmp_path / "ok", tmp_path / "bad", tmp_path / "none"
    for d in (ok, bad, none):
        d.mkdir()
    (ok / "summary.json").write_text(json.dumps({"readiness": {"verified": True, "best": 3, "results": [
        {"index": 3, "passed": True}]}}))
    (bad / "summary.json").write_text(json.dumps({"readiness": {"verified": True, "best": 5, "results": [
        {"index": 2, "passed": False}, {"index": 5, "passed": True}]}}))
    (none / "summary.json").write_text(json.dumps({"readiness": {"enabled": False, "verified": False}}))
    assert winner_readiness(ok, 3)["passes"] is True
    assert winner_readiness(bad, 2) == {"passes": False, "recommended": 5, "verified": True, "message": None}
    assert winner_readiness(none, 1)["passes"] is None
    res = {"campaigns": {"tc3": {"gwo": {"42": {"best_index": 3, "readiness": winner_readiness(ok, 3)},
                                         "43": {"best_index": 2, "readiness": winner_readiness(bad, 2)}}}}}
    text = "\n".join(_readiness_md(res))
    assert "| tc3 | gwo | 43 | #2 | **fails tuner verify** | #5 |" in text and "| 42 |" not in text


def test_a_knee_that_fails_verify_gives_way_to_the_knee_of_the_rest(tmp_path):
    from tuner.objectives.pareto import FrontRow, ranked as pick_order

    extra = "validation: {seeds: {first: 500, count: 6}}\n"
    ref_run = tmp_path / "ref"
    ref = run_campaign(campaign(tmp_path, extra, budget=16, wind="true", multi=True, name="a"), ref_run,
                       Verifier(ref_run, lambda p, h: False))
    knee = ref["best"]["index"]
    run = tmp_path / "run"
    summary = run_campaign(campaign(tmp_path, extra, budget=16, wind="true", multi=True, name="b"), run,
                           Verifier(run, lambda p, h: any(same(p, e) for e in h if e["index"] == knee)))
    val = json.loads((run / "validation.json").read_text())
    rows = [FrontRow(int(k), {}, {n: s["validated"][n] for n in ("mission_time", "energy")}, {})
            for k, s in val["sets"].items() if s["completed_all"]]
    expected = [r.index for r in pick_order(rows, knee=True) if r.index != knee][0]
    assert summary["best"]["index"] == expected and summary["objectives"]["knee"] == expected
    assert summary["readiness"]["failed"] == [knee] and summary["objectives"]["knee_training"] is not None
    assert "knee" in val["sets"][str(expected)]["roles"] and summary["recommended"][str(expected)][0] == "knee"
    assert read_params(run / "best.params")["MPC_XY_P"] == pytest.approx(summary["best"]["params"]["MPC_XY_P"])


def test_the_quietest_point_is_the_lowest_validated_loudness_that_passes(tmp_path):
    run = tmp_path / "run"
    cfg = campaign(tmp_path, "validation: {seeds: {first: 500, count: 6}}\n", budget=16, wind="true", multi=True)
    cfg.write_text(cfg.read_text().replace("acoustics: false", "acoustics: true")
                   .replace("objectives: [mission_time, energy]", "objectives: [mission_time, lamax_max_dBA]"))
    # a hop long enough to pass receivers (those within 20 m of take-off and landing are left out)
    (tmp_path / "hop.yaml").write_text(HOP.replace("x: 30, y: 0", "x: 90, y: 0").replace("time_limit_s: 40",
                                                                                       "time_limit_s: 60"))
    summary = run_campaign(cfg, run, Verifier(run, lambda p, h: False))
    val = json.loads((run / "validation.json").read_text())
    ok = {int(k): s for k, s in val["sets"].items() if s["completed_all"]}
    quiet = min(ok, key=lambda i: (ok[i]["validated"]["lamax_max_dBA"], i))
    assert summary["objectives"]["quietest"] == quiet
    assert "quietest (lamax_max_dBA)" in val["sets"][str(quiet)]["roles"]
    row = val["sets"][str(quiet)]["comparison"]["lamax_max_dBA"]
    assert row["statistic"] == "hodges_lehmann"  # a maximum over receivers: the robust statistic
    assert str(quiet) in summary["validation"]["sets"]


@pytest.mark.parametrize("first_fails", [False, True])
def test_the_baselines_held_out_flights_are_under_way_while_the_candidates_are_verified(tmp_path, monkeypatch,
                                                                                        first_fails):
    """GIVEN a single-objective campaign with validation WHEN it recommends THEN the baseline's held-out flights,
    and then those of the first set in order of merit, are submitted before the first tuner verify call (they
    fly on the validation backend's thread meanwhile); when that set fails, its flights are dropped and the chosen
    set's follow its verify; validation.json holds the chosen set alone, every seed."""
    import tuner.campaign.validation as V

    events = []
    submit, drop = V.Flights.submit, V.Flights.drop

    def logged(self, label, params):
        events.append(("submit", label))
        return submit(self, label, params)

    def dropped(self, label):
        events.append(("drop", label))
        return drop(self, label)

    monkeypatch.setattr(V.Flights, "submit", logged)
    monkeypatch.setattr(V.Flights, "drop", dropped)
    run = tmp_path / "run"
    failed = []

    def fails(p, h):  # the first set verified fails when first_fails
        if first_fails and not failed:
            failed.append(p)
            return True
        return False

    inner = Verifier(run, fails)

    def verifier(params, **kw):
        events.append(("verify", None))
        return inner(params, **kw)

    summary = run_campaign(campaign(tmp_path, "validation: {seeds: {first: 500, count: 6}}\n", budget=4,
                                    wind="true"), run, verifier)
    i = summary["best"]["index"]
    first = ranked(_lines(run))[0]["index"]
    kinds = [k for k, _ in events]
    assert events[:2] == [("submit", "baseline"), ("submit", f"#{first}")] and kinds[2] == "verify"
    if first_fails:
        assert i != first and ("drop", f"#{first}") in events
        assert events.index(("submit", f"#{i}")) > max(j for j, k in enumerate(kinds) if k == "verify")
    else:
        assert i == first and "drop" not in kinds
    val = json.loads((run / "validation.json").read_text())
    assert list(val["sets"]) == [str(i)] and len(val["baseline"]["per_seed"]) == 6


def _lines(run: Path) -> list[dict]:
    return [json.loads(line) for line in (run / "history.jsonl").read_text().splitlines()]
