"""Each preset's rotor through hover: thrust vs axial speed at the hover rpm, BEMT and surrogate, and dT/dV either side.

    .venv/bin/python benchmarks/rotor_descent_slope.py [--vehicle paper_quad,x500,m300] [--json]

Per vehicle: the hover rpm (the BEMT's rpm where one rotor carries SIH_MASS g / 4 at V = 0), the hover
induced velocity v_h = sqrt(T / (2 rho A)), thrust T(V) of the BEMT and of the vehicle's surrogate at that
rpm for V in [-3, 3] m/s (climb positive), and dT/dV (N per m/s) by one-sided differences of 0.05 m/s just
below and just above V = 0. A rotor at fixed rpm gains thrust when it sinks into its own wake slowly and
loses it when it climbs (momentum theory's normal working state): both slopes negative and equal.
"""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

G0_M_S2 = 9.80665
H_M_S = 0.05  # one-sided difference step
SPEEDS_M_S = (-3.0, -2.0, -1.0, -0.5, -0.2, -0.1, -0.05, 0.0, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 3.0)


def hover_rpm(rotor, thrust_N: float) -> float:
    """rpm where the BEMT rotor gives thrust_N at V = 0 (bisection; thrust rises with rpm there)."""
    from sitl.aero.bemt import bemt_solve

    lo, hi = 100.0, 20000.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if bemt_solve(rotor, mid, 0.0).thrust_N < thrust_N:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def measure(vehicle: str) -> dict:
    from sitl.aero.bemt import RHO_SEA_LEVEL, bemt_sweep
    from sitl.aero.rotor_spec import rotor_from_mapping
    from sitl.aero.surrogate import load_surrogate
    from sitl.aero.surrogate_network import surrogate_predict
    from sitl.vehicle.airframe import load_airframe, resolve_vehicle
    from sitl.yaml_io import read_yaml

    path = resolve_vehicle(vehicle)
    doc = read_yaml(path, "vehicle file")
    af = load_airframe(str(path))
    rotor = rotor_from_mapping(doc["rotor"], str(path))
    surrogate = load_surrogate(af.rotor.surrogate_path)
    t_hover = float(doc["params"]["SIH_MASS"]) * G0_M_S2 / 4.0
    rpm = hover_rpm(rotor, t_hover)
    v_h = math.sqrt(t_hover / (2.0 * RHO_SEA_LEVEL * math.pi * (0.5 * rotor.diameter_m) ** 2))
    v = np.array(SPEEDS_M_S)
    t_bemt = bemt_sweep(rotor, rpm, v)["thrust_N"]
    t_sur = surrogate_predict(surrogate, np.full_like(v, rpm), v)["thrust_N"]
    h = np.array([-H_M_S, 0.0, H_M_S])
    b3 = bemt_sweep(rotor, rpm, h)["thrust_N"]
    s3 = surrogate_predict(surrogate, np.full(3, rpm), h)["thrust_N"]
    return {
        "vehicle": vehicle, "hover_thrust_N": t_hover, "hover_rpm": rpm, "v_h_m_s": v_h,
        "surrogate_v_domain_m_s": [float(surrogate.domain[2]), float(surrogate.domain[3])],
        "v_m_s": v.tolist(), "bemt_thrust_N": t_bemt.tolist(), "surrogate_thrust_N": t_sur.tolist(),
        "bemt_dT_dV_below": (b3[1] - b3[0]) / H_M_S, "bemt_dT_dV_above": (b3[2] - b3[1]) / H_M_S,
        "surrogate_dT_dV_below": (s3[1] - s3[0]) / H_M_S, "surrogate_dT_dV_above": (s3[2] - s3[1]) / H_M_S,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="paper_quad,x500,m300", help="comma-separated vehicle names or files")
    ap.add_argument("--json", action="store_true", help="print a JSON list, one object per vehicle")
    args = ap.parse_args()
    rows = [measure(name.strip()) for name in args.vehicle.split(",") if name.strip()]
    if args.json:
        print(json.dumps(rows))
        return 0
    for r in rows:
        print(f"{r['vehicle']}: hover {r['hover_thrust_N']:.3f} N/rotor at {r['hover_rpm']:.1f} rpm (BEMT), "
              f"v_h {r['v_h_m_s']:.2f} m/s, surrogate V domain {r['surrogate_v_domain_m_s']}")
        print(f"  {'V m/s':>6} {'BEMT T N':>9} {'surr T N':>9}")
        for vv, tb, ts in zip(r["v_m_s"], r["bemt_thrust_N"], r["surrogate_thrust_N"]):
            print(f"  {vv:6.2f} {tb:9.4f} {ts:9.4f}")
        print(f"  dT/dV N/(m/s), V = 0- / 0+: BEMT {r['bemt_dT_dV_below']:+.3f} / {r['bemt_dT_dV_above']:+.3f}, "
              f"surrogate {r['surrogate_dT_dV_below']:+.3f} / {r['surrogate_dT_dV_above']:+.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
