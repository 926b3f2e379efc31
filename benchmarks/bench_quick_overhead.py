"""The quick check's readings and CPU on a run's own candidates: a digest to hold a change to, and its cost.

The jobs are the run's searched candidates whose quick check was flown (``readiness.wall_s`` set, not checked
after the search), each with the room its check had (tuner.backends.evaluation.deficit_room of its cost and
bound): ``digest`` flies them all stopped as the search did and again in full (room None) and prints a sha256
over their results (tuner.campaign.readiness.quick_readiness, wall time dropped) for each; ``time`` prints the
CPU (process time) of the stopped checks, ``--repeat`` times after a warm-up pass. A change to the check's
Python side must leave both digests as they were (test case 3 and an x500 run, which has IMU noise).

Run: .venv/bin/python benchmarks/bench_quick_overhead.py digest RUN_DIR CAMPAIGN_YAML
     .venv/bin/python benchmarks/bench_quick_overhead.py time RUN_DIR CAMPAIGN_YAML [--repeat 3]
e.g. RUN_DIR logs/s16/testcase3_warm_turbulence, CAMPAIGN_YAML configs/campaigns/testcase3_warm_turbulence.yaml
"""
from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path


def jobs(run_dir: Path, campaign: str):
    """(campaign config, [(candidate params, its check's room), ...]) of the run's searched candidates."""
    from tuner.backends.evaluation import deficit_room
    from tuner.campaign.config import load_campaign
    from tuner.campaign.readiness import DEFAULT_PENALTY

    cfg = load_campaign(campaign).with_overrides(backend="local")
    penalty = cfg.verify.get("penalty", DEFAULT_PENALTY)  # the campaign's, as its loop gave the rooms
    hist = sorted(map(json.loads, open(run_dir / "history.jsonl")), key=lambda e: e["index"])
    return cfg, [(e["params"], deficit_room(e["cost"], (e.get("readiness") or {}).get("bound"), penalty)) for e in hist
                 if (e.get("readiness") or {}).get("wall_s") is not None and not e["readiness"].get("checked_after_search")]


def digest(cfg, todo, full: bool) -> str:
    from tuner.campaign.readiness import quick_readiness

    h = hashlib.sha256()
    for params, room in todo:
        r = quick_readiness(cfg, params, None if full else room)
        r.pop("wall_s", None)
        h.update(json.dumps(r, sort_keys=True).encode())
    return h.hexdigest()


def cpu(cfg, todo) -> float:
    from tuner.campaign.readiness import quick_readiness

    t0 = time.process_time()
    for params, room in todo:
        quick_readiness(cfg, params, room)
    return time.process_time() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("digest", "time"))
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("campaign")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from sitl.process_env import one_blas_thread

    one_blas_thread()
    cfg, todo = jobs(args.run_dir, args.campaign)
    if args.mode == "digest":
        print(f"{len(todo)} checks  stopped {digest(cfg, todo, False)}")
        print(f"{len(todo)} checks  full    {digest(cfg, todo, True)}")
    else:
        cpu(cfg, todo)  # warm-up: the equilibria, the kernels' first calls
        print(f"{len(todo)} stopped checks: CPU " + ", ".join(f"{cpu(cfg, todo):.3f}" for _ in range(args.repeat)) + " s")


if __name__ == "__main__":
    main()
