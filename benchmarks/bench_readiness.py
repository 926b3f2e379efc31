"""What the readiness rule adds to a campaign's wall time (issue 24: <= 15 %); the held-out seeds' scatter.

The acceptance, measured as it reads: the same campaign run to its end with the rule (as configured)
and without it (``verify: false``: no quick check during the search, no ``tuner verify`` after it),
search + recommendation (``summary.json``'s ``wall_s`` + ``recommend_s``: the validation flights are in
both), in alternated rounds (with/without, then without/with, ...) so that a drifting machine load
falls on both alike. Each run is a process of its own, as a `tuner run` is (cold imports and kernel loads in
each: the first campaign of a process pays them, which had made the first run of a round look ~20 points
dearer). Prints each run (its load average when it started, search and recommendation
times, the quick checks' and ``tuner verify``'s share), each round's overhead, and their median; beside
the wall time, the CPU time of the whole command (workers and SITL processes included), which another
job on the machine does not move.

Default: the demo (``configs/campaigns/demo.yaml``, over MAVLink as ``make demo`` does); ``--config``
another campaign (test case 3: ``configs/campaigns/testcase3_warm_turbulence.yaml --budget 300``),
``--backend local`` the in-process backend. ``--scatter``: afterwards, the last with-rule run's
validation (seed-to-seed scatter of the baseline and the recommended set, and each paired difference).

``--concurrent``: each round's two campaigns side by side (each with half the host), so that the host's own drift
(identical work moves by up to ~2x here from one minute to the next) falls on both at once: then the CPU ratio is
the figure (the wall times are not comparable: the run that ends first leaves the whole host to the other).
Also printed: the fastest run of each kind against the other's (the least disturbed).

Run: .venv/bin/python benchmarks/bench_readiness.py [--config FILE] [--backend local] [--budget N]
     [--rounds N] [--concurrent] [--scatter] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


class TimedVerifier:
    def __init__(self) -> None:
        self.seconds: list[float] = []

    def __call__(self, params, vehicle=None, criteria=None, robust=True):
        from tuner.campaign.readiness import default_verifier

        t0 = time.perf_counter()
        try:
            return default_verifier(params, vehicle=vehicle, criteria=criteria, robust=robust)
        finally:
            self.seconds.append(time.perf_counter() - t0)


def cpu_s() -> float:
    """CPU seconds of this process and of its children that have ended (the local backend's workers, the SITL
    vehicle processes): what the campaign costs the machine, whatever else shares it."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _command(args, run: Path, rule: bool) -> list[str]:
    import sys

    cmd = [sys.executable, str(Path(__file__).resolve()), "--one", "--config", args.config, "--out", str(run)]
    cmd += ["--rule"] if rule else []
    cmd += ["--backend", args.backend] if args.backend else []
    cmd += ["--budget", str(args.budget)] if args.budget else []
    return cmd


def fly_pair(args, base: Path, k: int) -> dict:
    """``--concurrent``: the two campaigns of round ``k`` started together, side by side, so that whatever the
    host does to its speed meanwhile it does to both (each has half the machine): {rule: run}, each run's CPU
    its own (the process and its workers, measured in it)."""
    import subprocess

    runs, procs = {}, {}
    base.mkdir(parents=True, exist_ok=True)
    for rule in (True, False):
        run = base / f"round{k + 1}-{'with' if rule else 'without'}"
        out, err = open(f"{run}.out", "w+"), open(f"{run}.err", "w+")  # files: a full pipe would stall a child
        procs[rule] = (run, time.perf_counter(), subprocess.Popen(_command(args, run, rule), stdout=out, stderr=err,
                                                                   text=True), out, err)
    load = os.getloadavg()[0]
    ended: dict = {}
    while len(ended) < len(procs):  # each one's own end
        for rule, (_, _, p, _, _) in procs.items():
            if rule not in ended and p.poll() is not None:
                ended[rule] = time.perf_counter()
        time.sleep(0.01)
    for rule, (run, t0, p, out_f, err_f) in procs.items():
        out_f.seek(0)
        err_f.seek(0)
        out, err = out_f.read(), err_f.read()
        out_f.close()
        err_f.close()
        if p.returncode != 0:
            raise SystemExit(f"bench_readiness: the campaign failed ({' '.join(p.args)}):\n{err[-2000:]}")
        r = json.loads(out.strip().splitlines()[-1])
        runs[rule] = r | {"load": load, "command_s": ended[rule] - t0, "cpu_s": r["own_cpu_s"], "run": run}
    return runs


def fly(args, run: Path, rule: bool) -> dict:
    """One campaign to its end in a process of its own, as a `tuner run` is (cold imports and kernel loads,
    its own worker processes): its times, and with the rule its quick checks and tuner verify calls."""
    import subprocess

    cmd = _command(args, run, rule)
    load = os.getloadavg()[0]
    cpu0 = cpu_s()
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    command = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"bench_readiness: the campaign failed ({' '.join(cmd)}):\n{done.stderr[-2000:]}")
    r = json.loads(done.stdout.strip().splitlines()[-1])
    return r | {"load": load, "command_s": command, "cpu_s": cpu_s() - cpu0, "run": run}


def fly_here(cfg, run: Path, rule: bool) -> dict:
    """The campaign in this process (``--one``): summary times, quick checks, tuner verify calls."""
    from tuner.campaign.loop import Campaign

    cfg = cfg if rule else replace(cfg, verify={**cfg.verify, "enabled": False})
    verifier = TimedVerifier()
    summary = Campaign(cfg, run, progress=False, write_rrd=False, verifier=verifier).run()
    hist = [json.loads(line) for line in (run / "history.jsonl").read_text().splitlines()]
    quick = [e["readiness"]["wall_s"] for e in hist if (e.get("readiness") or {}).get("wall_s") is not None]
    return {"rule": rule, "search_s": summary["wall_s"], "recommend_s": summary["recommend_s"],
            "evaluations": summary["evaluations"], "verify_s": verifier.seconds,
            "quick_s": quick, "skipped": sum(1 for e in hist if (e.get("readiness") or {}).get("skipped")),
            "stopped": sum(1 for e in hist if (e.get("readiness") or {}).get("partial")),
            "message": (summary.get("readiness") or {}).get("message"), "own_cpu_s": cpu_s()}


def line(r: dict) -> str:
    total = r["search_s"] + r["recommend_s"]
    s = (f"  {'with   ' if r['rule'] else 'without'} load {r['load']:4.1f}: search {r['search_s']:6.2f} s + "
         f"recommendation {r['recommend_s']:5.2f} s = {total:6.2f} s (command {r['command_s']:6.2f} s, "
         f"CPU {r['cpu_s']:6.2f} s)")
    if r["rule"]:
        q = r["quick_s"]
        s += (f"; {len(q)} quick checks x {1e3 * sum(q) / max(1, len(q)):.1f} ms wall"
              + (f" ({r['stopped']} stopped once past the bound)" if r["stopped"] else "")
              + (f", {r['skipped']} not needed" if r["skipped"] else "")
              + f", tuner verify {len(r['verify_s'])} x = {sum(r['verify_s']):.2f} s")
    return s


def scatter(run: Path) -> None:
    from tuner.objectives.paired_stats import describe

    vpath = run / "validation.json"
    if not vpath.is_file():
        print("  (no validation.json)")
        return
    val = json.loads(vpath.read_text())
    print(f"validation: {val['mission']}, seeds {val['seeds'][0]}..{val['seeds'][-1]} "
          f"({len(val['seeds'])}), baseline {val['baseline']['source']}")
    for key, s in val["sets"].items():
        print(f"  #{key} ({', '.join(s['roles'])}):")
        print(f"    {'value':>20} {'sd baseline':>12} {'sd candidate':>12} {'sd paired':>10}  "
              f"paired difference (chosen statistic)  | paired t interval")
        for k, row in s["comparison"].items():
            sb, sc = row.get("baseline_scatter_sd"), row.get("candidate_scatter_sd")
            t = row.get("paired_t") or {}
            sd = t.get("sd")
            tt = f"[{t['low']:+.4g}, {t['high']:+.4g}]" if t else "-"
            print(f"    {k:>20} {'-' if sb is None else f'{sb:.4g}':>12} "
                  f"{'-' if sc is None else f'{sc:.4g}':>12} {'-' if sd is None else f'{sd:.4g}':>10}  "
                  f"{describe(k, row)}  | {tt}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(REPO / "configs/campaigns/demo.yaml"))
    ap.add_argument("--backend", help="override the campaign's backend")
    ap.add_argument("--budget", type=int, help="override the campaign's budget (evaluations)")
    ap.add_argument("--rounds", type=int, default=2, help="alternated with/without pairs (default 2)")
    ap.add_argument("--scatter", action="store_true", help="print the last with-rule run's validation scatter")
    ap.add_argument("--concurrent", action="store_true",
                    help="fly each round's two campaigns side by side (half the host each), not one after the other")
    ap.add_argument("--out", help="keep the runs under this directory (default: a temporary one)")
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)  # one run here (--out its directory)
    ap.add_argument("--rule", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    from sitl.process_env import one_blas_thread

    one_blas_thread()
    from tuner.campaign.config import load_campaign

    cfg = load_campaign(args.config).with_overrides(backend=args.backend, budget_evaluations=args.budget)
    if args.one:
        print(json.dumps(fly_here(cfg, Path(args.out), args.rule)))
        return
    if not cfg.verify.get("enabled"):
        raise SystemExit(f"{args.config}: verify: false, nothing to compare")
    print(f"{cfg.name}: budget {cfg.budget_evaluations} evaluations on {cfg.backend} with {cfg.workers} workers, "
          f"{args.rounds} {'concurrent' if args.concurrent else 'alternated'} rounds (overhead = with / without - 1, "
          f"search + recommendation)")
    overheads, cpu_over, last_with, kinds = [], [], None, {True: [], False: []}
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(args.out) if args.out else Path(tmp)
        for k in range(args.rounds):
            order = (True, False) if k % 2 == 0 or args.concurrent else (False, True)
            if args.concurrent:
                runs = fly_pair(args, base, k)
            else:
                runs = {}
                for rule in order:
                    runs[rule] = fly(args, base / f"round{k + 1}-{'with' if rule else 'without'}", rule)
            for rule in order:
                kinds[rule].append(runs[rule])
            w, wo = runs[True], runs[False]
            over = (w["search_s"] + w["recommend_s"]) / (wo["search_s"] + wo["recommend_s"]) - 1.0
            overheads.append(over)
            cpu_over.append(w["cpu_s"] / wo["cpu_s"] - 1.0)
            print(f"round {k + 1} ({'side by side' if args.concurrent else 'with first' if order[0] else 'without first'}):")
            for rule in order:
                print(line(runs[rule]))
            print(f"  overhead {100 * over:+.1f} % (search alone {100 * (w['search_s'] / wo['search_s'] - 1):+.1f} %, "
                  f"command {100 * (w['command_s'] / wo['command_s'] - 1):+.1f} %, CPU {100 * cpu_over[-1]:+.1f} %); "
                  f"{w['message']}")
            last_with = w["run"]
        print(f"median overhead over {len(overheads)} rounds: {100 * statistics.median(overheads):+.1f} % "
              f"(rounds: {', '.join(f'{100 * o:+.1f}' for o in overheads)} %; target <= 15 %); CPU (the whole "
              f"command, workers and vehicles included: what a machine to itself would wait for) "
              f"{100 * statistics.median(cpu_over):+.1f} % ({', '.join(f'{100 * o:+.1f}' for o in cpu_over)} %)")
        fastest = {r: min(x["search_s"] + x["recommend_s"] for x in kinds[r]) for r in kinds}
        least = {r: min(x["cpu_s"] for x in kinds[r]) for r in kinds}
        print(f"fastest run of each kind (the least disturbed): {100 * (fastest[True] / fastest[False] - 1):+.1f} % wall "
              f"({fastest[True]:.2f} against {fastest[False]:.2f} s), {100 * (least[True] / least[False] - 1):+.1f} % CPU")
        if args.scatter and last_with is not None:
            scatter(last_with)


if __name__ == "__main__":
    main()
