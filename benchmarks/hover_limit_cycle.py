"""Hover limit cycle of parameter files over a vehicle's baseline (issue 24's acceptance figures).

Each set (``zn`` for the baseline itself) flies ``configs/missions/hover.yaml`` over the baseline file, in still
air and in Dryden turbulence on seeds 0-2; printed per flight: the body-rate RMS above 8 Hz (worst axis, rad/s),
the motor-command standard deviation above 8 Hz (worst motor) and the dominant frequency, over the 10-m hold
from 3 s after reaching it (the climb's and the landing's transients left out). The limits are tuner verify's:
max(0.05 rad/s, 3x the baseline's) and max(0.02, 3x the baseline's). The flight is tuner verify's
(:func:`tuner.verify.flights.hover_flight`), here in turbulence too.

    .venv/bin/python benchmarks/hover_limit_cycle.py --vehicle paper_quad \
        --baseline configs/baselines/zn_paper_quad.params zn logs/<run>/best.params
"""
from __future__ import annotations

import argparse
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FLIGHTS = ((False, 0), (True, 0), (True, 1), (True, 2))  # (turbulence, seed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="paper_quad")
    ap.add_argument("--baseline", default=str(ROOT / "configs" / "baselines" / "zn_paper_quad.params"))
    ap.add_argument("sets", nargs="+", help="parameter files, or zn for the baseline alone")
    a = ap.parse_args()
    import sitl  # noqa: F401  (numba cache configuration)
    from sitl.params.store import read_params_file
    from tuner.verify.flights import hover_flight
    from tuner.verify.limit_cycle import hover_oscillation

    base = read_params_file(a.baseline)
    for name in a.sets:
        extra = {} if name == "zn" else read_params_file(name)
        cells = []
        for wind, seed in FLIGHTS:
            o = hover_oscillation(*hover_flight({**base, **extra}, a.vehicle, wind=wind, seed=seed))
            where = "still air" if not wind else f"seed {seed}"
            cells.append(f"{where}: {o['rate_rms_rad_s']:.4f} rad/s, motor {o['motor_std']:.4f} "
                         f"({o['dominant_hz']:.1f} Hz)")
        print(f"{a.vehicle} {name}: " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
