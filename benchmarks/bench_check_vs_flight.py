"""The quick check's work against the flights' (issue 24's readiness overhead, its floor): for every candidate of a
run's history, its training flight (scored, no check) and its quick check with the room its bound gave in the run,
alternated on one core so that the host's drift falls on both; prints the CPU of each and checks / flights.

The search-phase share of the readiness rule is about this ratio (both run on the workers); what it adds to a
campaign's wall time is that share of the search plus tuner verify of the recommended set, if not hidden.

Run: .venv/bin/python benchmarks/bench_check_vs_flight.py RUN_DIR [--config CAMPAIGN]
     (RUN_DIR: a finished run with the rule on, e.g. logs/<testcase3 run>; --config: its campaign file, default the
     run's own campaign name under configs/campaigns/)
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run")
    ap.add_argument("--config")
    args = ap.parse_args()
    from sitl.process_env import one_blas_thread

    one_blas_thread()
    from tuner.backends.base import EvalRequest
    from tuner.backends.evaluation import deficit_room, evaluate_in_process
    from tuner.campaign.config import load_campaign
    from tuner.campaign.readiness import quick_readiness

    run = Path(args.run)
    name = json.loads((run / "campaign.json").read_text()).get("name")
    cfg = load_campaign(args.config or REPO / "configs" / "campaigns" / f"{name}.yaml").with_overrides(backend="local")
    setup = dataclasses.replace(cfg.eval_setup(), readiness=None)
    hist = sorted(map(json.loads, open(run / "history.jsonl")), key=lambda e: e["index"])
    penalty = cfg.verify.get("penalty", 10.0)
    evaluate_in_process(setup, EvalRequest(0, hist[0]["params"]))  # imports and kernels loaded
    quick_readiness(cfg, hist[0]["params"], None)
    flights = checks = 0.0
    n_checks = 0
    for e in hist:
        t0 = time.process_time()
        evaluate_in_process(setup, EvalRequest(e["index"], e["params"]))
        t1 = time.process_time()
        r = e.get("readiness") or {}
        if r.get("wall_s") is not None and not r.get("checked_after_search"):
            quick_readiness(cfg, e["params"], deficit_room(e["cost"], r.get("bound"), penalty))
            n_checks += 1
        checks += time.process_time() - t1
        flights += t1 - t0
    print(f"{run}: {len(hist)} flights, {flights:.2f} s CPU ({1e3 * flights / len(hist):.1f} ms each); {n_checks} quick "
          f"checks, {checks:.2f} s ({1e3 * checks / max(1, n_checks):.1f} ms each): checks / flights = "
          f"{100 * checks / flights:.1f} %")


if __name__ == "__main__":
    main()
