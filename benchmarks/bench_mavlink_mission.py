"""Wall time of the 150-s composite mission flown over MAVLink, as the tuner flies it.

Starts ``sitl --udp PORT --speedup max`` and, per evaluation: SITL reset (seed, 150-s
limit) -> 3 parameters set and echo-checked -> mission uploaded (10 items) -> armed ->
AUTO.MISSION -> flight -> record-closed announcement -> flight record fetched over
MAVLink FTP, size and CRC-32 verified, loaded as a FlightRecord: the tuner's own sequence,
:func:`tuner.link.flight_sequence.fly`. Issue 4 target: <= 3 s
wall (50x real time), aim 1.5 s. Prints the median of 5 after a warm-up, the phases of the
median run, the first-HEARTBEAT latency of the launch, and checks the record against
``sitl.simulate`` (same rows, bit for bit).
"""
from __future__ import annotations

import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from sitl.mission.mission import load_mission  # noqa: E402
from tuner.link.flight_sequence import fly  # noqa: E402
from tuner.link.system import udp_system  # noqa: E402

MISSION = REPO / "configs" / "missions" / "composite_train.yaml"
PARAMS = {"MC_ROLLRATE_P": 0.14, "MC_PITCHRATE_P": 0.14, "MPC_XY_P": 0.9}


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def evaluation(link, mission, seed: int) -> tuple[float, dict, object]:
    phases = {}
    t0 = last = time.perf_counter()

    def lap(name):
        nonlocal last
        now = time.perf_counter()
        phases[name] = now - last
        last = now

    record = fly(link, mission, PARAMS, seed=seed, time_limit_s=mission.time_limit_s, timeout_s=60, lap=lap)
    return time.perf_counter() - t0, phases, record


def main() -> None:
    port = free_port()
    launched = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "sitl", "--udp", str(port), "--speedup", "max"], cwd=REPO,
                            stderr=subprocess.DEVNULL)
    try:
        link = udp_system(f"127.0.0.1:{port}")
        link.wait_heartbeat(240, ready=False)
        first_hb = time.perf_counter() - launched
        link.wait_heartbeat(240)
        ready = time.perf_counter() - launched
        link.commands.quiet()
        mission = load_mission(MISSION)
        evaluation(link, mission, 0)  # warm-up
        runs = [evaluation(link, mission, seed) for seed in range(1, 6)]
        walls = [r[0] for r in runs]
        median = statistics.median(walls)
        seed = walls.index(median) + 1
        _, phases, record = runs[seed - 1]
        flown_s = float(record.t_s[-1])
        print(f"first HEARTBEAT {first_hb:.2f} s after launch (vehicle ready after {ready:.2f} s)")
        print(f"150-s composite mission over MAVLink: median {median:.3f} s wall over 5 "
              f"(min {min(walls):.3f}, max {max(walls):.3f}); flown {flown_s:.1f} s simulated, "
              f"{flown_s / median:.0f}x real time ({150.0 / median:.0f}x for the 150-s budget)")
        for name, dt in phases.items():
            print(f"  {name:>32}: {dt * 1e3:7.1f} ms")
        size = link.records.index()["records"][-1]["size"]
        print(f"  record: {len(record)} rows, {size / 1e6:.2f} MB npz, "
              f"{size / phases['record (FTP, verified, loaded)'] / 1e6:.1f} MB/s over MAVLink FTP")
        from sitl.sim.api import simulate

        ref = simulate(mission, params=record.meta["params"], seed=seed, acoustics=None)
        same = len(ref) == len(record) and all(np.array_equal(ref.arrays[k], record.arrays[k], equal_nan=True)
                                               for k in ref.arrays)
        print(f"  record equals sitl.simulate (seed {seed}): {same}")
        print("target (issue 4): <= 3 s wall (50x real time); aim 1.5 s")
        link.close()
    finally:
        proc.terminate()
        proc.wait(10)


if __name__ == "__main__":
    main()
