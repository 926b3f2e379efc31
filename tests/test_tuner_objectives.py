"""Multi-objective campaigns in `tuner run`: config errors, front.jsonl against brute force, hypervolume, resume, pick."""
from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import CONFIGS, history, one_line_error
from tuner.cli import main

HOP = """name: hop
frame: local_enu
acceptance_radius_m: 1.0
time_limit_s: 40
items:
  - {type: takeoff, alt: 5}
  - {type: waypoint, x: 30, y: 0, z: 5}
  - {type: land}
"""


def campaign(tmp_path: Path, extra: str = "", *, name="mo", optimizer="nsga2", budget=12,
             objectives="[mission_time, energy]",
             constraints='[completed, "mission_time <= 1.05 * baseline"]') -> Path:
    (tmp_path / "hop.yaml").write_text(HOP)
    p = tmp_path / f"{name}.yaml"
    p.write_text(f"""name: {name}
mission: hop.yaml
search_space: {CONFIGS / 'search_spaces' / 'tight.yaml'}
cost: {CONFIGS / 'cost.yaml'}
fixed_params: {CONFIGS / 'baselines' / 'zn_paper_quad.params'}
wind: true
seed: 3
optimizer: {optimizer}
optimizer_options: {{nsga2: {{population: 4}}, random: {{population: 4}}}}
objectives: {objectives}
constraints: {constraints}
budget: {{evaluations: {budget}}}
backend: local
workers: 1
verify: false        # these tests pin the search and its front; the readiness rule: tests/test_readiness.py
validation: false
""" + extra)
    return p


def cli(capsys, *argv):
    rc = main(list(argv))
    cap = capsys.readouterr()
    return SimpleNamespace(returncode=rc, stdout=cap.out, stderr=cap.err)


def front(run: Path) -> list[dict]:
    return [json.loads(line) for line in (run / "front.jsonl").read_text().splitlines()]


@pytest.mark.parametrize("change, fragments", [
    (dict(objectives="[mission_time, speed]"), ("objectives: unknown objective 'speed'",)),
    (dict(objectives="[mission_time]"), ("objectives: need at least two",)),
    (dict(objectives="[mission_time, lamax_max_dBA]", extra="acoustics: false\n"),
     ("objectives: lamax_max_dBA needs the acoustic model", "acoustics: false")),
    (dict(constraints='["lamax_max_dBA <= 70"]', extra="acoustics: false\n"), ("constraints: lamax_max_dBA needs",)),
    (dict(constraints='[completed, "speed <= 3"]'), ("constraints[1]:", "unknown term 'speed'")),
    (dict(constraints='["mission_time <= nan"]'), ("constraints[0]:", "'nan' is not a finite number")),
    (dict(extra="reference_point: {energy: .nan}\n"), ("reference_point.energy: must be a finite number",)),
    (dict(extra="flight_seeds: [1, 2]\naggregate: worst\n"), ("aggregate: unknown 'worst'", "cvar_0.8")),
    (dict(extra="flight_seeds: []\n"), ("flight_seeds: must list at least one turbulence seed",)),
    (dict(extra="aggregate: max\n"), ("aggregate: only with flight_seeds",)),
    (dict(optimizer="gwo"), ("optimizer: gwo is single-objective",)),
])
def test_bad_objective_fields_are_one_line_errors_and_write_nothing(tmp_path, capsys, change, fragments):
    cfg = campaign(tmp_path, **change)
    r = cli(capsys, "run", "--config", str(cfg), "--out", str(tmp_path / "run"), "--quiet")
    one_line_error(r, f"{cfg}: ", *fragments)
    assert not (tmp_path / "run").exists()


def test_nan_bounds_and_multi_objective_optimizer_without_objectives(tmp_path, capsys):
    cfg = campaign(tmp_path, objectives="[]", constraints="[]")
    one_line_error(cli(capsys, "run", "--config", str(cfg), "--quiet"), "optimizer: nsga2 is multi-objective")
    space = tmp_path / "space.yaml"
    space.write_text("parameters:\n  MPC_XY_P: {lower: .nan, upper: 2}\n")
    cfg = campaign(tmp_path, constraints="[energy <= 9000]")
    cfg.write_text(cfg.read_text().replace(str(CONFIGS / "search_spaces" / "tight.yaml"), str(space)))
    r = cli(capsys, "run", "--config", str(cfg), "--out", str(tmp_path / "run"), "--quiet")
    one_line_error(r, "MPC_XY_P", "nan")
    assert not (tmp_path / "run").exists()


@pytest.fixture(scope="module")
def nsga2_run(tmp_path_factory):
    from tuner.campaign.loop import Campaign
    from tuner.campaign.config import load_campaign

    tmp = tmp_path_factory.mktemp("mo")
    run = tmp / "run"
    summary = Campaign(load_campaign(campaign(tmp)), run, progress=False, write_rrd=False).run()
    return run, summary


def brute_force_front(rows: list[dict], names) -> list[int]:
    ok = [e for e in rows if e["ok"] and e["violation"] == 0]
    F = {e["index"]: np.array([e["objectives"][k] for k in names]) for e in ok}
    return sorted(i for i, f in F.items()
                  if not any(np.all(g <= f) and np.any(g < f) for j, g in F.items() if j != i))


def test_front_file_holds_exactly_the_non_dominated_feasible_evaluations(nsga2_run):
    run, summary = nsga2_run
    h = history(run)
    names = ["mission_time", "energy"]
    # GIVEN a relative constraint THEN it was resolved from the baseline (#0, the warm start)
    obj = summary["objectives"]
    assert obj["constraints_resolved"][1] == f"mission_time <= {1.05 * h[0]['objectives']['mission_time']:.6g}"
    assert any(e["violation"] for e in h) or all(e["violation"] == 0 for e in h)
    rows = front(run)
    assert [r["index"] for r in rows] == brute_force_front(h, names) and rows
    by_index = {e["index"]: e for e in h}
    for r in rows:
        e = by_index[r["index"]]
        assert r["params"] == e["params"] and r["objectives"] == {k: e["objectives"][k] for k in names}
        assert r["terms"] == e["terms"]
    assert obj["front_size"] == len(rows) and obj["knee"] in [r["index"] for r in rows]
    assert summary["best"]["index"] == obj["knee"]


def test_hypervolume_never_falls_and_its_reference_point_is_stated(nsga2_run):
    from tuner.objectives.pareto import first_front, hypervolume

    run, summary = nsga2_run
    h = history(run)
    obj = summary["objectives"]
    ref = [obj["reference_point"][k] for k in obj["names"]]
    base = h[0]["objectives"]
    assert ref == pytest.approx([base[k] + max(0.2 * abs(base[k]), 1.0) for k in obj["names"]])
    per_gen = obj["hypervolume_per_generation"]
    assert [g["generation"] for g in per_gen] == [0, 1, 2] and [g["evaluations"] for g in per_gen] == [4, 8, 12]
    hv = [g["hypervolume"] for g in per_gen]
    assert all(b >= a for a, b in zip(hv, hv[1:])) and hv[-1] > 0 and obj["hypervolume"] == hv[-1]
    rows = [e["hypervolume"] for e in h]
    assert all(b >= a for a, b in zip(rows, rows[1:])) and rows[-1] == pytest.approx(hv[-1])
    F = np.array([[e["objectives"][k] for k in obj["names"]] for e in h if e["ok"] and e["violation"] == 0])
    assert hypervolume(F[first_front(F)], ref) == pytest.approx(hv[-1])


def test_an_interrupted_run_resumes_to_the_same_front(tmp_path, monkeypatch, nsga2_run):
    import tuner.campaign.loop
    from tuner.campaign.loop import Campaign
    from tuner.campaign.config import load_campaign

    real = tuner.campaign.loop._Loop._advance

    def interrupt_at_six(loop):
        real(loop)
        if len(loop.history) == 6:  # in the history, not yet told: the resume tells it from there
            raise KeyboardInterrupt

    monkeypatch.setattr(tuner.campaign.loop._Loop, "_advance", interrupt_at_six)
    run = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        Campaign(load_campaign(campaign(tmp_path)), run, progress=False, write_rrd=False).run()
    monkeypatch.setattr(tuner.campaign.loop._Loop, "_advance", real)
    assert len(history(run)) == 6
    summary = Campaign.resume_from(run, progress=False, write_rrd=False).run()
    assert summary["sessions"] == 2 and sorted(e["index"] for e in history(run)) == list(range(12))
    assert front(run) == front(nsga2_run[0])
    assert summary["objectives"]["hypervolume_per_generation"] == nsga2_run[1]["objectives"]["hypervolume_per_generation"]


def test_pick_exports_the_knee_and_a_bounded_minimum_of_the_run(tmp_path, capsys, nsga2_run):
    from sitl.params.store import read_params_file

    run, summary = nsga2_run
    rows = front(run)
    r = cli(capsys, "pick", str(run), "--knee", "--out", str(tmp_path / "knee.params"))
    assert r.returncode == 0 and f"point #{summary['objectives']['knee']}" in r.stdout
    knee = next(x for x in rows if x["index"] == summary["objectives"]["knee"])
    got = read_params_file(tmp_path / "knee.params")
    fixed = json.loads((run / "campaign.json").read_text()).get("fixed_params") or {}
    # the point's values over the campaign's fixed parameters, as best.params is written
    assert {k: got[k] for k in knee["params"]} == pytest.approx(knee["params"], rel=1e-6)
    assert set(got) == set(knee["params"]) | set(fixed)
    assert {k: got[k] for k in set(fixed) - set(knee["params"])} == pytest.approx(
        {k: v for k, v in fixed.items() if k not in knee["params"]}, rel=1e-6)
    limit = max(x["objectives"]["mission_time"] for x in rows)
    r = cli(capsys, "pick", str(run), "--min", "energy", "--max", f"mission_time={limit}", "--out",
            str(tmp_path / "e.params"))
    lowest = min(rows, key=lambda x: x["objectives"]["energy"])
    assert r.returncode == 0 and f"point #{lowest['index']}" in r.stdout
    one_line_error(cli(capsys, "pick", str(run), "--min", "lamax_max_dBA", "--out", str(tmp_path / "x.params")),
                   "unknown objective 'lamax_max_dBA'")


def test_random_search_runs_the_same_campaign_and_its_front_reaches_run_rrd(tmp_path, capsys):
    cfg = campaign(tmp_path, optimizer="random", budget=5)
    r = cli(capsys, "run", "--config", str(cfg), "--out", str(tmp_path / "run"), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "front: " in r.stdout and "knee of the front" in r.stdout
    h = history(tmp_path / "run")
    assert [e["generation"] for e in h] == [0, 0, 0, 0, 1]
    assert all(math.isfinite(e["hypervolume"]) for e in h)
    assert (tmp_path / "run" / "front.jsonl").is_file()
    from rerun.chunk import RrdReader

    paths = set(RrdReader(tmp_path / "run" / "run.rrd").store().schema().entity_paths())
    assert {"/front/evaluations", "/front/hypervolume", "/world/best/trajectory"} <= paths


def test_report_plots_the_front_and_rescores_on_an_unseen_mission_and_seeds(tmp_path, capsys, nsga2_run):
    from tuner.report.run_report import Run
    from tuner.report.front import plot_front, rescore, rescore_markdown

    # (tuner report's own figures are the single-objective ones; its multi-objective part is this)
    run, summary = nsga2_run
    unseen = tmp_path / "unseen.yaml"
    unseen.write_text(HOP.replace("name: hop", "name: unseen").replace("x: 30, y: 0", "x: 0, y: 25"))
    r = Run(run)
    assert plot_front(r, tmp_path) == ["front_pairs.png", "front_gains.png"]
    got = rescore(r, unseen, 2)
    assert got["seeds"] == [1, 2]  # the search flew seed 0
    chosen, base = got["flights"]["chosen"], got["flights"]["warm start"]
    assert chosen["index"] == summary["objectives"]["knee"] and base["index"] == 0
    assert base["per_seed"][0]["mission_time"] != base["per_seed"][1]["mission_time"]  # two turbulence seeds
    assert chosen["mean"]["mission_time"] == pytest.approx(np.mean([p["mission_time"] for p in chosen["per_seed"]]))
    md = "\n".join(rescore_markdown(got))
    assert f"`{unseen}` in turbulence, seeds 1, 2 (none used in the search)" in md and "| lamax_max_dBA |" in md
    one_line_error(cli(capsys, "report", str(run), "--rescore-mission", str(tmp_path / "nope.yaml")),
                   "nope.yaml: mission file not found")


def test_the_example_config_is_a_valid_robust_multi_objective_campaign():
    from tuner.campaign.config import load_campaign

    cfg = load_campaign(CONFIGS / "campaigns" / "multi_objective_example.yaml")
    spec = cfg.objective_spec()
    assert spec.objectives == ("mission_time", "energy", "lamax_max_dBA") and cfg.optimizer == "nsga2"
    assert cfg.flight_seeds == [0, 1, 2] and cfg.flight_seed == 0 and cfg.aggregate == "cvar_0.8"
    assert cfg.cost().receiver_terms() == ("lamax_max_dBA",)  # named, so computed at weight 0
