"""Where the quick margin check's CPU goes (tuner/verify/quick.py), on real candidates of a campaign's history.

For N candidates spread over a run's ``history.jsonl`` (the fixed parameters of its ``campaign.json``
under each candidate's), flies :func:`tuner.verify.quick.quick_margins` with its phases timed: the
simulation's construction, the climb to the hover point, the settle to a steady hover, the multisine
identification (both passes, where the low band is flown again), the unexcited tail (gap included),
the rate steps, and the rest (margins, loop factors). Prints per phase the mean CPU (process time) per
candidate, its share, and the simulated seconds flown; then the settle times (median, max) and the
whole check's CPU (mean, median).

Run: .venv/bin/python benchmarks/bench_quick_parts.py RUN_DIR [-n 50] [--repeat 1]
"""
from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import time
from pathlib import Path

PHASES = ("construct", "climb", "settle", "identify", "tail", "steps", "rest")


class Clock:
    """Process time and simulated time charged to the phase that is running."""

    def __init__(self) -> None:
        self.phase = None  # outside the check
        self.cpu = dict.fromkeys(PHASES, 0.0)
        self.sim_s = dict.fromkeys(PHASES, 0.0)

    @contextlib.contextmanager
    def charge(self, phase: str):
        outer, self.phase = self.phase, phase
        if outer == phase:  # already charged by the enclosing block
            yield
            return
        t0 = time.process_time()
        try:
            yield
        finally:
            dt = time.process_time() - t0
            self.cpu[phase] += dt
            if outer is not None:
                self.cpu[outer] -= dt  # the outer phase's own time excludes this one
            self.phase = outer


def instrument(clock: Clock) -> None:
    """Wrap the quick check's pieces so that each charges its phase (the module attributes it calls)."""
    import tuner.verify.flights as F
    import tuner.verify.quick as Q
    from sitl.sim.simulation import Simulation

    def wrap(mod, name, phase):
        fn = getattr(mod, name)

        def inner(*a, **k):
            with clock.charge(phase):
                return fn(*a, **k)

        setattr(mod, name, inner)

    wrap(F, "settle", "settle")
    for name, phase in (("_identify", "identify"), ("_free_growth", "tail"), ("_rate_steps", "steps")):
        wrap(Q, name, phase)
    init, step = Simulation.__init__, Simulation.step

    def new_init(self, *a, **k):
        with clock.charge("construct"):
            init(self, *a, **k)

    def new_step(self, n):
        phase = clock.phase
        if phase == "rest" and self.waypoints_reached < 1:
            phase = "climb"
        with clock.charge(phase):
            out = step(self, n)
        clock.sim_s[phase] += out * self.dt_s  # steps flown (a restore rewinds the clock)
        return out

    Simulation.__init__, Simulation.step = new_init, new_step


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="a campaign run directory (history.jsonl, campaign.json)")
    ap.add_argument("-n", type=int, default=50, help="candidates, spread evenly over the history")
    ap.add_argument("--repeat", type=int, default=1, help="fly the set this many times (the first warms up)")
    args = ap.parse_args()
    from sitl.process_env import one_blas_thread

    one_blas_thread()
    from sitl.params.store import vehicle_values
    from tuner.verify import criteria as C
    from tuner.verify.quick import quick_margins

    run = Path(args.run)
    camp = json.loads((run / "campaign.json").read_text())
    hist = [json.loads(line) for line in (run / "history.jsonl").read_text().splitlines() if line.strip()]
    hist = [e for e in hist if e.get("ok")]
    pick = [hist[round(i * (len(hist) - 1) / max(1, args.n - 1))] for i in range(min(args.n, len(hist)))]
    crit = C.load_criteria((camp.get("verify") or {}).get("criteria"))
    vehicle = camp.get("vehicle")
    fixed = camp.get("fixed_params") or {}
    quick_margins(vehicle_values({**fixed, **pick[0]["params"]}), vehicle, crit)  # imports, kernels loaded
    clock = Clock()
    instrument(clock)
    import tuner.verify.quick as Q

    totals, settles, deficits = [], [], []
    import tuner.verify.flights as F

    settle = F.settle

    def timed_settle(sim, *a, **k):
        s = settle(sim, *a, **k)
        settles.append(s)
        return s

    F.settle = timed_settle
    for _ in range(args.repeat):
        for e in pick:
            t0 = time.process_time()
            with clock.charge("rest"):
                r = Q.quick_margins(vehicle_values({**fixed, **e["params"]}), vehicle, crit)
            totals.append(time.process_time() - t0)
            deficits.append(r.deficit)
    n = len(totals)
    cpu = sum(totals)
    print(f"{run}: {len(pick)} candidates x {args.repeat}, quick check CPU {1e3 * cpu / n:.2f} ms mean, "
          f"{1e3 * statistics.median(totals):.2f} ms median")
    print(f"  {'phase':>10} {'ms/cand':>8} {'share':>6} {'sim s/cand':>10}")
    for p in PHASES:
        print(f"  {p:>10} {1e3 * clock.cpu[p] / n:8.2f} {100 * clock.cpu[p] / cpu:5.1f}% {clock.sim_s[p] / n:10.2f}")
    if settles:
        print(f"  settle: {len(settles)} settled, median {statistics.median(settles):.2f} s, max {max(settles):.2f} s "
              f"of simulated time")
    print(f"  deficit 0: {sum(d == 0 for d in deficits)}, unflyable: {sum(d >= Q.UNFLYABLE for d in deficits)} of {n}")


if __name__ == "__main__":
    main()
