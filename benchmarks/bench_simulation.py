"""Wall time of one 150-s composite mission at dt = 0.008 s, surrogate aerodynamics + turbulence.

Issue 2 target: <= 0.25 s (aim 0.1 s), median of 5 after a warm-up. Prints the
figure for 18 750 steps (150 s of simulated time: the vehicle keeps loitering
after the mission completes) and for the mission as flown (it ends on completion),
next to real time and the paper's 15 s per 150-s mission.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sitl.sim.simulation import Simulation  # noqa: E402
from sitl.control.nav_state import MODE_MISSION  # noqa: E402

MISSION = REPO / "configs" / "missions" / "composite_train.yaml"


def fly(full_150s: bool) -> tuple[float, int]:
    sim = Simulation(seed=0, wind=True)
    sim.set_mission(MISSION)
    sim.arm()
    sim.set_mode(MODE_MISSION)
    sim.set_stop_on_end(not full_150s)
    t0 = time.perf_counter()
    n = sim.run(150.0)
    return time.perf_counter() - t0, n


def main() -> None:
    fly(True)  # warm-up: numba compile or cache load
    for label, full in (("150 s simulated (18 750 steps)", True), ("mission as flown (ends on completion)", False)):
        runs = [fly(full) for _ in range(5)]
        wall = statistics.median(r[0] for r in runs)
        steps = runs[0][1]
        print(f"{label}: median {wall * 1e3:.1f} ms over 5 runs, {steps} steps, "
              f"{wall / steps * 1e6:.2f} us/step, {steps * 0.008 / wall:.0f}x real time, "
              f"{15.0 / wall:.0f}x faster than the paper's 15 s")
    print("target (issue 2): <= 250 ms for 150 s simulated; aim 100 ms")


if __name__ == "__main__":
    main()
