"""Campaign speed over MAVLink: GWO 30 wolves x 10 iterations (300 flights) with 2 SITL processes.

Test case 3's campaign (composite training mission in Dryden turbulence, tight space,
ZN warm start) flown with ``--backend mavlink --workers 2``: the tuner starts two
``sitl --udp PORT --speedup max`` processes and every evaluation is a MAVLink flight
(reset, parameters echo-checked, mission upload, arm, AUTO.MISSION, flight record over
MAVLink FTP, CRC-verified). Targets: issue 5, at most 10 minutes; issue 10, at least 5
evaluations/s. The same campaign on the local backend (2 worker processes) runs after it
as the baseline, and the two histories are compared candidate by candidate: GWO is
generational, so equal costs give equal candidates, and the largest relative cost
difference is printed (the backends must agree to 1e-6).

Then ``tuner fly --backend mavlink`` (issue 10: <= 1.0 s including the SITL start-up)
is timed as a user runs it, a fresh process each time, beside ``tuner fly --backend
local`` and the bare ``sitl.simulate(..., acoustics="source")`` in this process.

Run: .venv/bin/python benchmarks/bench_campaign_mavlink.py [--workers 2] [--population 30 --iterations 10]
     [--no-local] [--fly-repeats 3]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


MISSION = REPO / "configs" / "missions" / "composite_train.yaml"


def run_campaign(backend: str, workers: int, run_dir: Path, population: int, iterations: int) -> tuple[dict, float]:
    from tuner.campaign import Campaign
    from tuner.config import load_campaign

    cfg = load_campaign(REPO / "configs/campaigns/testcase3_warm_turbulence.yaml").with_overrides(
        optimizer="gwo", budget_evaluations=population * iterations, workers=workers, backend=backend)
    cfg.optimizer_options = {"gwo": {"population": population, "iterations": iterations}}
    t0 = time.perf_counter()
    summary = Campaign(cfg, run_dir, progress=False, write_rrd=True).run()
    return summary, time.perf_counter() - t0


def history(run_dir: Path) -> dict[int, dict]:
    return {e["index"]: e for e in map(json.loads, (run_dir / "history.jsonl").read_text().splitlines())}


def report(name: str, summary: dict, total_s: float, target: str) -> None:
    print(f"GWO = {summary['evaluations']} evaluations, {name}:")
    print(f"  campaign loop {summary['wall_s']:.1f} s ({summary['evaluations_per_s']:.2f} evaluations/s), "
          f"whole run incl. vehicle start-up, replay of best/first and run.rrd {total_s:.1f} s  ({target})")
    print(f"  first (ZN warm start) cost {summary['first']['cost']:.2f}, best {summary['best']['cost']:.2f} "
          f"(#{summary['best']['index']}), {summary['aborted_evaluations']} aborted, "
          f"{summary['failed_evaluations']} failed")


def tuner_fly_s(backend: str) -> float:
    """Wall time of ``tuner fly --backend BACKEND`` on the training mission, a fresh process (as a user runs it)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "tuner", "fly", "--backend", backend, "--mission", str(MISSION), "--json"],
                   cwd=REPO, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def bare_flight_s() -> float:
    import sitl

    sitl.simulate(str(MISSION), seed=0, acoustics="source")  # compiled kernels loaded
    t0 = time.perf_counter()
    sitl.simulate(str(MISSION), seed=0, acoustics="source")
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--population", type=int, default=30)
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--no-local", action="store_true", help="skip the local-backend baseline")
    ap.add_argument("--fly-repeats", type=int, default=3, help="tuner fly runs per backend (0: skip)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        mav_dir = Path(tmp) / "mavlink"
        summary, total = run_campaign("mavlink", args.workers, mav_dir, args.population, args.iterations)
        report(f"mavlink backend, {args.workers} SITL processes", summary, total,
               "issue 5: <= 600 s for 300; issue 10: >= 5 evaluations/s")
        retried = sum(1 for e in history(mav_dir).values() if e.get("attempts", 1) > 1)
        print(f"  evaluations that needed a second attempt: {retried}")
        if not args.no_local:
            loc_dir = Path(tmp) / "local"
            lsummary, ltotal = run_campaign("local", args.workers, loc_dir, args.population, args.iterations)
            report(f"local backend, {args.workers} worker processes (baseline)", lsummary, ltotal,
                   "issue 5: <= 60 s for 300")
            a, b = history(loc_dir), history(mav_dir)
            same_params = a.keys() == b.keys() and all(a[i]["params"] == b[i]["params"] for i in a)
            diffs = [abs(a[i]["cost"] - b[i]["cost"]) / abs(a[i]["cost"]) for i in a
                     if i in b and a[i]["cost"] is not None and b[i]["cost"] is not None]
            failed_alike = all((a[i]["cost"] is None) == (b[i]["cost"] is None) for i in a if i in b)
            print(f"\n  local vs mavlink: same {len(a)} candidates {same_params}; failures alike {failed_alike}; "
                  f"largest relative cost difference {max(diffs):.3g} over {len(diffs)} flights (must be <= 1e-6)")
            print(f"  evaluations/s: mavlink {summary['evaluations_per_s']:.2f}, "
                  f"local {lsummary['evaluations_per_s']:.2f} "
                  f"(mavlink / local wall time {summary['wall_s'] / lsummary['wall_s']:.2f}x)")
    if args.fly_repeats > 0:
        bare = bare_flight_s()
        mav = statistics.median(tuner_fly_s("mavlink") for _ in range(args.fly_repeats))
        loc = statistics.median(tuner_fly_s("local") for _ in range(args.fly_repeats))
        print(f"\ntuner fly (150-s composite mission, fresh process, median of {args.fly_repeats}): "
              f"--backend mavlink {mav:.2f} s incl. SITL start-up (issue 10: <= 1.0 s), --backend local {loc:.2f} s; "
              f"bare sitl.simulate(acoustics='source') {bare:.3f} s")


if __name__ == "__main__":
    main()
