"""The readiness rule's quick checks in a generation's cost order against id order (tuner.campaign.check_order).

For a finished GWO run with the rule on: every candidate's whole quick check once (its deficit), then both
schedules replayed on the run's plain costs, each check's bound read as the campaign reads it (the leaders, and
the values of what its schedule has settled: ids ``workers`` or more before it, or places ``workers`` or more before
it in the cost order). Both give the same leaders in every generation (checked here); printed for each: the
checks flown, the ones stopped past their bound, the control steps flown, and the CPU, both schedules' checks
alternated on one core (the host's drift on both).

Run: .venv/bin/python benchmarks/bench_check_order.py RUN_DIR [--config CAMPAIGN] [--rounds N]
     (RUN_DIR: e.g. the run of `tuner run --config configs/campaigns/testcase3_warm_turbulence.yaml --optimizer gwo
     --seed 42 --budget 300 --backend local`; --config: default the run's own campaign under configs/campaigns/)
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def third(pool: list[float]) -> float | None:
    """GWO's irrelevant_above: the third-best value known (None under three, or not finite)."""
    s = sorted(pool)
    return s[2] if len(s) >= 3 and math.isfinite(s[2]) else None


def schedules(hist: list[dict], deficit: dict, population: int, lag: int, penalty: float):
    """(id order, cost order): each a list of (params, room) of the checks it flies, and the leaders each gives.
    The cost order is the campaign's own (tuner.campaign.check_order.GenerationChecks); the id order the one it
    replaced, each candidate's bound reading the values of the ids ``lag`` or more before it."""
    from tuner.backends.evaluation import deficit_room
    from tuner.campaign.check_order import GenerationChecks
    from tuner.campaign.readiness import penalised

    def told(e):
        return penalised(e["cost"], {"deficit": deficit[e["index"]]}, penalty)

    by_id = {e["index"]: e for e in hist}
    ids = sorted(by_id)
    out = {"id": ([], []), "cost": ([], [])}
    for name in out:
        checks, leaders_seen = out[name]
        leaders: list[float] = []
        for g in (ids[k:k + population] for k in range(0, len(ids), population)):
            members = [by_id[i] for i in g if by_id[i].get("cost") is not None]
            if name == "id":
                values: dict[int, float] = {}
                for e in members:
                    bound = third(leaders + [v for i, v in values.items() if i < e["index"] - lag])
                    if bound is not None and e["cost"] > bound:
                        values[e["index"]] = e["cost"]  # not checked: a lower bound above three known ones
                        continue
                    checks.append((e["params"], deficit_room(e["cost"], bound, penalty)))
                    values[e["index"]] = told(e)
            else:
                order = GenerationChecks([e["index"] for e in members], lag,
                                         lambda got, known=tuple(leaders): third(list(known) + list(got.values())))
                for e in members:
                    order.flown(e["index"], e["cost"])
                while not order.done():
                    for i, bound in order.advance()[0]:
                        checks.append((by_id[i]["params"], deficit_room(by_id[i]["cost"], bound, penalty)))
                        order.checked(i, told(by_id[i]))
            leaders = sorted(leaders + [told(e) for e in members])[:3]
            leaders_seen.append(leaders)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run")
    ap.add_argument("--config")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    from sitl.process_env import one_blas_thread

    one_blas_thread()
    import sitl.sim.simulation as S
    from tuner.campaign.config import load_campaign
    from tuner.campaign.readiness import DEFAULT_PENALTY, quick_readiness

    run = Path(args.run)
    snap = json.loads((run / "campaign.json").read_text())
    cfg = load_campaign(args.config or REPO / "configs" / "campaigns" / f"{snap.get('name')}.yaml")
    population = int((cfg.optimizer_options.get("gwo") or {}).get("population", 30))
    penalty = float(cfg.verify.get("penalty", DEFAULT_PENALTY))
    hist = [json.loads(line) for line in open(run / "history.jsonl")]
    hist = [e for e in hist if e.get("ok")]
    quick_readiness(cfg, hist[0]["params"], None)  # imports and kernels loaded
    deficit = {e["index"]: quick_readiness(cfg, e["params"], None)["deficit"] for e in hist if e.get("cost") is not None}
    plans = schedules(hist, deficit, population, max(1, int(cfg.workers)), penalty)
    assert plans["id"][1] == plans["cost"][1], "the two schedules gave different leaders"
    steps = [0]
    chunk = S.Simulation._step_chunk

    def counted(self, n):
        done = chunk(self, n)
        steps[0] += done
        return done

    S.Simulation._step_chunk = counted
    figures = {}
    for name, (checks, _) in plans.items():
        steps[0] = 0
        stopped = sum(1 for p, room in checks if quick_readiness(cfg, p, room).get("partial"))
        figures[name] = {"checks": len(checks), "stopped": stopped, "steps": steps[0], "cpu": []}
    for _ in range(args.rounds):
        for name in (("id", "cost") if _ % 2 == 0 else ("cost", "id")):
            t0 = time.process_time()
            for p, room in plans[name][0]:
                quick_readiness(cfg, p, room)
            figures[name]["cpu"].append(time.process_time() - t0)
    print(f"{run}: {len(hist)} flights, generations of {population}, {cfg.workers} workers; the same leaders in all "
          f"{len(plans['id'][1])} generations")
    for name, f in figures.items():
        cpu = sorted(f["cpu"])
        print(f"  {name + ' order':10s}: {f['checks']:4d} checks ({f['stopped']} stopped past the bound), "
              f"{f['steps']:8d} control steps, CPU {', '.join(f'{c:.2f}' for c in f['cpu'])} s "
              f"(median {cpu[len(cpu) // 2]:.2f})")
    a, b = figures["id"], figures["cost"]
    print(f"  cost order / id order: steps {b['steps'] / a['steps'] - 1:+.1%}, checks {b['checks'] / a['checks'] - 1:+.1%},"
          f" CPU (medians) {sorted(b['cpu'])[len(b['cpu']) // 2] / sorted(a['cpu'])[len(a['cpu']) // 2] - 1:+.1%}")


if __name__ == "__main__":
    main()
