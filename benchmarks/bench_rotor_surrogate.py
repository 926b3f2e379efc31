"""Rotor loads: BEMT vs the DNN surrogate, wall time per operating point.

    .venv/bin/python benchmarks/bench_rotor_surrogate.py [--points N] [--calls M]

Prints the BEMT time per point (Python call and compiled batch) on N random points,
the surrogate time per point on M random points (single numba call, with and
without its scratch allocation; the batch call on all points, in calls of 1024, 64
and 4 points -- 4 is the simulation's per-step call for its rotors --; the batch
without the piecewise-affine table, i.e. the full network on every point; numpy),
the speedups of each over the compiled BEMT, the piecewise-affine table's coverage
and the surrogate's accuracy on the BEMT points. Best of 5 interleaved repeats:
the machine is shared.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from sitl.aero.bemt import bemt_solve, bemt_sweep, load_rotor
from sitl.aero.metrics import smape_pct
from sitl.aero.surrogate import load_surrogate
from sitl.aero.surrogate_network import OUTPUTS, surrogate_predict
from sitl.aero.surrogate_table import affine_table_coverage
from sitl.aero.surrogate_training import time_surrogate

SURROGATE_ROWS = (
    ("numba_call_s", "single call (allocates its scratch)"),
    ("numba_call_no_alloc_s", "single call, caller's scratch"),
    ("numba_batch_s", "batch, one call for all points"),
    ("numba_batch_1024_s", "batch, calls of 1024 points"),
    ("numba_batch_64_s", "batch, calls of 64 points"),
    ("numba_batch_4_s", "batch, calls of 4 (sim, per step)"),
    ("numba_full_network_batch_s", "batch, full network (no table)"),
    ("numpy_batch_s", "numpy surrogate_predict (6 outputs)"),
)


def _best(fn, repeats=5):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=4000, help="BEMT points")
    ap.add_argument("--calls", type=int, default=400_000, help="surrogate points")
    args = ap.parse_args()
    n = args.points
    rotor, s = load_rotor(), load_surrogate()
    rng = np.random.default_rng(7)
    rpm, v = rng.uniform(0.0, 4000.0, n), rng.uniform(0.0, 20.0, n)
    # Warm up: compile or load every numba cache before timing.
    bemt_sweep(rotor, rpm[:4], v[:4])
    bemt_solve(rotor, 2000.0, 1.0)

    m = min(n, 1000)
    t_py = _best(lambda: [bemt_solve(rotor, rpm[i], v[i]) for i in range(m)], 3) / m
    t_batch = _best(lambda: bemt_sweep(rotor, rpm, v)) / n
    times = time_surrogate(s, n_calls=args.calls)  # the same timing the train command reports

    truth, pred = bemt_sweep(rotor, rpm, v), surrogate_predict(s, rpm, v)
    smape = {k: smape_pct(pred[k], truth[k]) for k in OUTPUTS}
    cov = affine_table_coverage(s)

    print(f"rotor: paper vehicle rotor, {rotor.r_m.size} sections; BEMT on {n} random points, surrogate on "
          f"{args.calls}, rpm 0-4000, V 0-20 m/s")
    print(f"BEMT, bemt_solve() from Python          {t_py * 1e6:9.2f} us/point")
    print(f"BEMT, compiled batch (bemt_sweep)        {t_batch * 1e6:9.2f} us/point")
    for key, label in SURROGATE_ROWS:
        print(f"surrogate, {label:36s} {times[key] * 1e9:8.1f} ns/point   speedup vs compiled BEMT "
              f"{t_batch / times[key]:7.0f}x")
    print(f"speedup, bemt_solve() / single call (caller's scratch) {t_py / times['numba_call_no_alloc_s']:8.0f}x")
    print(f"simulation cost, 4 rotors per 8 ms step, 150 s:  {4 * 18750 * times['numba_batch_4_s'] * 1e3:8.2f} ms "
          f"surrogate, {4 * 18750 * t_batch:6.2f} s BEMT")
    print(f"affine table: {cov['regions']} regions; cells proven affine {cov['clean'] * 100:.1f} %, boundary "
          f"{cov['boundary'] * 100:.1f} % (two-candidate form {cov['pair_form'] * 100:.1f} %, three "
          f"{cov['tri_form'] * 100:.1f} %)")
    print("surrogate SMAPE on the BEMT points: " + ", ".join(f"{k} {val:.2f} %" for k, val in smape.items())
          + f"; mean {np.mean(list(smape.values())):.2f} %")


if __name__ == "__main__":
    main()
