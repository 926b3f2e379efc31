"""Study throughput and each optimizer's overhead over the bare simulation, measured in one run.

    .venv/bin/python benchmarks/bench_study.py                       # ~4 min on 2 quiet cores
    .venv/bin/python benchmarks/bench_study.py --budget 60 --workers 2

1. Throughput (evaluations/s) of the same set of campaigns (test case 3, every
   optimizer, one seed, ``--budget`` evaluations each) scheduled two ways:
   ``side by side`` (the study's way: ``--workers`` campaigns at once, one flight
   worker each) and ``one at a time`` (each campaign with ``--workers`` flight workers).
2. Per optimizer, from the side-by-side campaigns' histories (tuner.study.tables):
   time per iteration, bare simulation (the evaluations' own wall time) and the
   overhead in %, beside the paper's Table avg_time.
3. BO at 3 000 told evaluations with the study's options (configs/studies/paper.yaml):
   seconds per trust-region ask+tell against one bare flight of the training mission
   flown here in the same run; the overhead must stay below 100 % (the paper: 102.6 %).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

PAPER = REPO / "configs" / "studies" / "paper.yaml"
CASE = "testcase3_warm_turbulence"


def study_for(budget: int, workers: int, optimizers: list[str]):
    from tuner.study.config import load_study

    study = load_study(PAPER, seeds=1, scale=budget / 3000, workers=workers)
    study.campaigns = [c for c in study.campaigns if c.test_case == CASE and c.optimizer in optimizers]
    return study


def side_by_side(study, root: Path) -> float:
    from tuner.study.schedule import make_pool, run_campaigns

    t0 = time.perf_counter()
    pool = make_pool(study.workers)
    try:
        run_campaigns(study.campaigns, root, pool, progress=False)
    finally:
        pool.shutdown(wait=True)
    return time.perf_counter() - t0


def one_at_a_time(study, root: Path) -> float:
    from tuner.campaign import Campaign

    t0 = time.perf_counter()
    for spec in study.campaigns:
        Campaign(spec.cfg.with_overrides(workers=study.workers), root / spec.rel_dir, progress=False).run()
    return time.perf_counter() - t0


def bare_flight_s(study, n: int) -> float:
    from tuner.backends import make_backend
    from tuner.backends.base import EvalRequest

    cfg = study.campaigns[0].cfg
    with make_backend("local", cfg.eval_setup(), workers=1) as backend:
        zn = dict(study.generalisation.baseline)
        backend.evaluate(EvalRequest(0, zn))
        t = []
        for i in range(n):
            t0 = time.perf_counter()
            backend.evaluate(EvalRequest(i, zn))
            t.append(time.perf_counter() - t0)
    return float(np.median(t))


def bo_ask_s(study, told: int, asks: int) -> float:
    from bench_optimizers import per_evaluation

    from tuner.optimizers import make_optimizer

    options = dict(study.optimizer_options.get("bo", {}))
    opt = make_optimizer("bo", 15, 0, n_init=told, **options)
    per_evaluation(opt, told, batch=told)  # the Sobol design: no model involved
    t = per_evaluation(opt, told + asks)
    opt.close()
    return float(np.mean(t))


def main() -> None:
    from tuner.optimizers import OPTIMIZERS
    from tuner.study.tables import build

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=30, help="evaluations per campaign (default 30)")
    parser.add_argument("--workers", type=int, default=2, help="campaigns side by side / flight workers (default 2)")
    parser.add_argument("--optimizers", default=",".join(OPTIMIZERS), help="comma-separated (default: all)")
    parser.add_argument("--bo-asks", type=int, default=40, help="trust-region asks timed at 3000 told (default 40)")
    args = parser.parse_args()
    study = study_for(args.budget, args.workers, args.optimizers.split(","))
    n = sum(c.budget for c in study.campaigns)
    with tempfile.TemporaryDirectory() as d:
        t_side = side_by_side(study, Path(d) / "side")
        t_seq = one_at_a_time(study, Path(d) / "seq")
        res = build(study, Path(d) / "side", None)
    print(f"{len(study.campaigns)} campaigns x {args.budget} evaluations, {args.workers} workers:")
    print(f"  side by side ({args.workers} campaigns x 1 worker): {n / t_side:6.2f} evaluations/s ({t_side:.1f} s)")
    print(f"  one at a time (1 campaign x {args.workers} workers): {n / t_seq:6.2f} evaluations/s ({t_seq:.1f} s)")
    print("per optimizer (side by side): time per iteration, bare simulation, overhead  | paper")
    for opt, t in res["timing"].items():
        paper = "" if t["paper_s"] is None else f"{t['paper_s']:.2f} s, {t['paper_overhead_pct']:.1f} %"
        print(f"  {opt:6s} {t['time_per_iteration_s']:7.4f} s  {t['bare_simulation_s']:7.4f} s  "
              f"{t['overhead_pct']:6.1f} %  | {paper}")
    bare = bare_flight_s(study, 5)
    ask = bo_ask_s(study, 3000, args.bo_asks)
    print(f"bo at 3000 told, options {study.optimizer_options.get('bo', {})}: {ask:.3f} s per ask+tell; bare flight "
          f"{bare:.3f} s; overhead {100 * ask / bare:.1f} % (limit 100 %, paper 102.6 %)")


if __name__ == "__main__":
    main()
