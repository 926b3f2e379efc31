"""Hover limit cycle of parameter files over a vehicle's baseline (issue 24's acceptance figures).

Each set (``zn`` for the baseline itself) flies ``configs/missions/hover.yaml`` over the baseline file, in still
air and in Dryden turbulence on seeds 0-2; printed per flight: the body-rate RMS above 8 Hz (worst axis, rad/s),
the motor-command standard deviation above 8 Hz (worst motor) and the dominant frequency, over the 10-m hold
from 3 s after reaching it (the climb's and the landing's transients left out). The limits are tuner verify's:
max(0.05 rad/s, 3x the baseline's) and max(0.02, 3x the baseline's).

    .venv/bin/python benchmarks/hover_limit_cycle.py --vehicle paper_quad \
        --baseline configs/baselines/zn_paper_quad.params zn logs/<run>/best.params
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
HOLD_ITEM = 1  # hover.yaml: takeoff, the 30-s hold, land
SKIP_S = 3.0
FLIGHTS = ((False, 0), (True, 0), (True, 1), (True, 2))  # (turbulence, seed)


def hold_oscillation(vehicle, params: dict, wind: bool, seed: int) -> dict:
    from sitl.control.nav_state import MODE_MISSION
    from sitl.sim.simulation import Simulation
    from tuner.verify.limit_cycle import hover_oscillation

    mission = yaml.safe_load((ROOT / "configs" / "missions" / "hover.yaml").read_text())
    sim = Simulation(vehicle=vehicle, params=params, wind=wind, seed=seed, full_record=True)
    sim.set_mission(mission)
    sim.arm()
    sim.set_mode(MODE_MISSION)
    sim.run(40.0)
    r = sim.record()
    item = np.asarray(r.mission_item)
    hold = np.flatnonzero(item == HOLD_ITEM)
    if not hold.size:
        raise SystemExit(f"hover_limit_cycle: the flight never reached the hold (seed {seed})")
    w = (r.t_s >= r.t_s[hold[0]] + SKIP_S) & (item == HOLD_ITEM)
    dt_s = float(np.median(np.diff(r.t_s)))
    return hover_oscillation(r.rates_body_rad_s[w], r.motor_cmd_norm[w], dt_s)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="paper_quad")
    ap.add_argument("--baseline", default=str(ROOT / "configs" / "baselines" / "zn_paper_quad.params"))
    ap.add_argument("sets", nargs="+", help="parameter files, or zn for the baseline alone")
    a = ap.parse_args()
    import sitl  # noqa: F401  (numba cache configuration)
    from sitl.params.store import read_params_file

    base = read_params_file(a.baseline)
    for name in a.sets:
        extra = {} if name == "zn" else read_params_file(name)
        cells = []
        for wind, seed in FLIGHTS:
            o = hold_oscillation(a.vehicle, {**base, **extra}, wind, seed)
            where = "still air" if not wind else f"seed {seed}"
            cells.append(f"{where}: {o['rate_rms_rad_s']:.4f} rad/s, motor {o['motor_std']:.4f} "
                         f"({o['dominant_hz']:.1f} Hz)")
        print(f"{a.vehicle} {name}: " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
