"""Kernel time of a 150-s composite mission with PX4's whole sensing chain and loop rates, against the
paper preset's, in the same run (issue 25: at most 2x).

The chain vehicle (default: the ``x500`` preset, its 10-inch rotor, motor/ESC electrics and battery)
flies 400-Hz physics and rate/attitude loops, the 50-Hz position loop, IMU noise and vibration, PX4's
gyro filters and a 100-Hz record; the paper preset flies its single 125-Hz step on the true state. Both
fly turbulence, 150 s simulated (the vehicle loiters after the mission), a lean record as a campaign's
evaluations do; interleaved, median of N after a warm-up each. Wall and CPU time (the process's: on a
shared machine the wall time also counts the waits for a core). The chain vehicle flies the gains its
preset ships unless ``--params FILE`` (e.g. configs/baselines/zn_x500.params); whether it completed the
mission is printed, and whether the kernels ran from the ahead-of-time build or under numba's JIT (after
an edit to sitl/ without ``python -m sitl.aot build``: other machine code, not the figures to report).

Usage: python benchmarks/bench_vehicle_chain.py [--vehicle NAME|FILE] [--params FILE] [--runs N] [--full-record]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sitl.control.nav_state import MODE_MISSION  # noqa: E402
from sitl.jit import aot_active  # noqa: E402
from sitl.sim.simulation import Simulation  # noqa: E402

MISSION = REPO / "configs" / "missions" / "composite_train.yaml"
CHAIN_VEHICLE = "x500"


def fly(vehicle, full_record: bool, params=None) -> tuple[float, float, int, Simulation]:
    sim = Simulation(vehicle=vehicle, params=params, seed=0, wind=True, full_record=full_record)
    sim.set_mission(MISSION)
    sim.arm()
    sim.set_mode(MODE_MISSION)
    sim.set_stop_on_end(False)
    sim.reserve(int(round(150.0 / sim.dt_s)))
    t0, c0 = time.perf_counter(), time.process_time()
    n = sim.run(150.0)
    return time.perf_counter() - t0, time.process_time() - c0, n, sim


def _completed(sim) -> str:
    """Whether the flight finished the mission within the 150 s (it loiters at the last item after)."""
    return "completed" if sim.mission_complete else f"NOT completed (end: {sim.end_reason})"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default=str(CHAIN_VEHICLE), help="vehicle with the chain (default: %(default)s)")
    ap.add_argument("--params", default=None, help="parameter file for the chain vehicle (default: its preset's)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--full-record", action="store_true", help="full records instead of lean ones")
    a = ap.parse_args(argv)
    cases = {"paper_quad": (None, None), "chain": (a.vehicle, a.params)}
    times: dict[str, list[float]] = {k: [] for k in cases}
    cpu: dict[str, list[float]] = {k: [] for k in cases}
    info = {}
    for name, (v, params) in cases.items():  # warm-up: compile or load the kernels
        _, _, n, sim = fly(v, a.full_record, params)
        fp = sim.fp
        info[name] = (n, fp.substeps, 1.0 / fp.dt_phys_s, 1.0 / (fp.rate_div * fp.dt_phys_s),
                      1.0 / (fp.pos_div * fp.dt_phys_s), 1.0 / fp.dt_s, sim.crashed, _completed(sim))
    for _ in range(a.runs):
        for name, (v, params) in cases.items():
            wall, c, *_ = fly(v, a.full_record, params)
            times[name].append(wall)
            cpu[name].append(c)
    med = {k: statistics.median(t) for k, t in times.items()}
    med_cpu = {k: statistics.median(t) for k, t in cpu.items()}
    for name in cases:
        n, sub, f_phys, f_rate, f_pos, f_rec, crashed, completed = info[name]
        print(f"{name:10s}: median {med[name] * 1e3:7.1f} ms wall, {med_cpu[name] * 1e3:6.1f} ms CPU over {a.runs} runs "
              f"(min {min(times[name]) * 1e3:.1f} wall, {min(cpu[name]) * 1e3:.1f} CPU), "
              f"{n} record rows at {f_rec:g} Hz, physics {f_phys:g} Hz ({n * sub} steps, "
              f"{med[name] / (n * sub) * 1e6:.2f} us each), rate loop {f_rate:g} Hz, position loop {f_pos:g} Hz"
              + (", CRASHED" if crashed else "") + f", mission {completed}")
    print(f"ratio chain / paper_quad: {med['chain'] / med['paper_quad']:.2f} wall, "
          f"{med_cpu['chain'] / med_cpu['paper_quad']:.2f} CPU (target <= 2); of the minima "
          f"{min(times['chain']) / min(times['paper_quad']):.2f} wall, "
          f"{min(cpu['chain']) / min(cpu['paper_quad']):.2f} CPU")
    print("kernels: " + ("ahead-of-time build (sitl.aot)" if aot_active() else
                         "numba JIT (no AOT build for these sources: run python -m sitl.aot build)"))


if __name__ == "__main__":
    main()
