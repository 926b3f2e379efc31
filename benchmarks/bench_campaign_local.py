"""Campaign speed on the local backend, and GWO against the Ziegler-Nichols baseline.

GWO, 30 wolves x 10 generations (300 flights) on the composite training mission in
Dryden turbulence (test case 3's space, cost and warm start), ``--backend local
--workers 2``. Targets (issue 10), each printed next to the bare kernel measured in
this run: per-evaluation CPU <= 1.3x one bare ``sitl.simulate(..., acoustics="source")``
of the warm-start gains, >= 35 evaluations/s with 2 workers, and the whole command
at most 60 s. Per-evaluation CPU: the workers' CPU on their evaluations plus the
tuner process's over the loop (hand-off, history, checkpoints), over the evaluations;
"core time": workers x loop wall time over the evaluations (what a loaded machine
charges, worker start-up included). Then the best gains and the baseline fly the
training mission and the unseen test mission (same turbulence seed, and without
turbulence), and their costs are printed.

Run: .venv/bin/python benchmarks/bench_campaign_local.py [--workers 2] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", help="run directory (default: a temporary one)")
    args = ap.parse_args()

    from sitl.params.store import read_params_file

    from tuner.backends.base import EvalRequest, EvalSetup
    from tuner.campaign import Campaign
    from tuner.config import load_campaign
    from tuner.backends.evaluation import evaluate_in_process

    cfg = load_campaign(REPO / "configs/campaigns/testcase3_warm_turbulence.yaml").with_overrides(
        optimizer="gwo", budget_evaluations=300, workers=args.workers, backend="local")
    cfg.optimizer_options = {"gwo": {"population": 30, "iterations": 10}}
    bare_s = bare_kernel_s(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(args.out) if args.out else Path(tmp) / "bench"
        t0 = time.perf_counter()
        summary = Campaign(cfg, run_dir, progress=False, write_rrd=True).run()
        total_s = time.perf_counter() - t0
        n = summary["evaluations"]
        # the workers' CPU on their evaluations, and this process's over the loop (hand-off, history, checkpoints)
        per_eval_cpu = (summary["cpu_s"]["evaluations"] + summary["cpu_s"]["tuner_process"]) / n
        core = args.workers * summary["wall_s"] / n
        print(f"GWO 30 x 10 = {n} evaluations, local backend, {args.workers} workers:")
        print(f"  bare sitl.simulate(..., acoustics='source') {1e3 * bare_s:.1f} ms CPU (median of 7, this run)")
        print(f"  per-evaluation CPU {1e3 * per_eval_cpu:.1f} ms = {per_eval_cpu / bare_s:.2f}x bare (target <= 1.3x); "
              f"core time {1e3 * core:.1f} ms = {core / bare_s:.2f}x bare")
        print(f"    of which in the workers {1e3 * summary['cpu_s']['evaluations'] / n:.1f} ms, "
              f"in the tuner process {1e3 * summary['cpu_s']['tuner_process'] / n:.1f} ms")
        print(f"  campaign loop {summary['wall_s']:.1f} s ({summary['evaluations_per_s']:.1f} evaluations/s, target >= 35; "
              f"the bare kernel on {args.workers} cores: {args.workers / bare_s:.1f}/s), "
              f"whole command incl. start-up, replay and run.rrd {total_s:.1f} s  (target <= 60 s)")
        print(f"  first (ZN warm start) cost {summary['first']['cost']:.2f}, best cost {summary['best']['cost']:.2f} "
              f"(#{summary['best']['index']}), {summary['aborted_evaluations']} aborted")
        best_params = summary["best"]["params"]
        zn = read_params_file(REPO / "configs/baselines/zn_paper_quad.params")
        fixed = cfg.fixed_params
        cost = cfg.cost()
        print("\n  mission              turbulence   ZN baseline        GWO best   change")
        rows = {}
        for mission in ("composite_train", "unseen_test"):
            for wind in (True, False):
                setup = EvalSetup(mission=str(REPO / "configs/missions" / f"{mission}.yaml"), cost=cost,
                                  seed=cfg.flight_seed, wind=wind)
                a = evaluate_in_process(setup, EvalRequest(0, {**zn}))
                b = evaluate_in_process(setup, EvalRequest(1, {**fixed, **best_params}))
                rows[f"{mission}/{'turbulence' if wind else 'calm'}"] = {"zn": a.cost, "gwo": b.cost,
                                                                         "zn_terms": a.terms, "gwo_terms": b.terms}
                print(f"  {mission:<20} {'on' if wind else 'off':<10} {a.cost:12.2f} {b.cost:15.2f} "
                      f"{100 * (b.cost - a.cost) / a.cost:+7.1f} %")
        unseen = rows["unseen_test/turbulence"]
        print("\n  unseen test mission in turbulence, term by term (ZN -> GWO):")
        for k, v in unseen["zn_terms"].items():
            if v or unseen["gwo_terms"][k]:
                print(f"    {k:>22}: {v:9.2f} -> {unseen['gwo_terms'][k]:9.2f}")
        if args.out:
            (run_dir / "bench_costs.json").write_text(json.dumps(rows, indent=1))


def bare_kernel_s(cfg) -> float:
    """CPU seconds of one bare ``sitl.simulate`` with source acoustics, warm-start gains (median of 7, warm)."""
    import statistics

    import sitl
    from sitl.params.store import vehicle_values

    space = cfg.space()
    params = vehicle_values({**cfg.fixed_params, **space.to_params(space.warm_start)})
    times = []
    for _ in range(8):
        t0 = time.process_time()
        sitl.simulate(cfg.mission, params=params, seed=cfg.flight_seed, wind=cfg.wind, acoustics="source")
        times.append(time.process_time() - t0)
    return statistics.median(times[1:])


if __name__ == "__main__":
    main()
