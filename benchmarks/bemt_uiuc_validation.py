"""BEMT against the UIUC static test of the APC 11x4.7 SF: rigid and elastic blade, and the wash-in fit.

    .venv/bin/python benchmarks/bemt_uiuc_validation.py [--data ../shared/data/propellers]

Prints, per measured rpm, the CT and CP errors of the rigid blade and of the
blade with the shipped wash-in (sitl.aero.validation.ELASTIC_TWIST_DEG_PER_N);
then the wash-in identified from all points, from the even and the odd points
(each checked on the other half) and from the lower half alone (extrapolation).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from sitl.aero import validation
from sitl.aero.bemt import bemt_annuli
from sitl.errors import SitlError

DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "propellers"


def _max_pct(err) -> float:
    return 100.0 * float(np.max(np.abs(err)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA), help="folder with the UIUC CSVs")
    data_dir = Path(ap.parse_args().data)
    try:
        data = validation.read_static(data_dir)
        rigid_rotor = validation.uiuc_rotor(data_dir, 0.0)
    except SitlError as exc:  # missing or malformed shared data: one line, not a traceback
        print(f"bemt_uiuc_validation: {exc}", file=sys.stderr)
        return 2
    flex_rotor = validation.uiuc_rotor(data_dir)
    validation.static_errors(flex_rotor, validation.subset(data, [0]))  # compile / load the numba cache
    t0 = time.perf_counter()
    ct_r, cp_r = validation.static_errors(rigid_rotor, data)
    t_rigid = (time.perf_counter() - t0) / data.rpm.size
    t0 = time.perf_counter()
    ct_e, cp_e = validation.static_errors(flex_rotor, data)
    t_flex = (time.perf_counter() - t0) / data.rpm.size

    print(f"APC 11x4.7 SF, static, {data.rpm.size} rpm; wash-in {validation.ELASTIC_TWIST_DEG_PER_N} deg/N")
    print(f"{'rpm':>6} {'CT rigid %':>11} {'CP rigid %':>11} {'CT elastic %':>13} {'CP elastic %':>13} "
          f"{'tip twist deg':>14}")
    for i, rpm in enumerate(data.rpm):
        tip = math.degrees(bemt_annuli(flex_rotor, float(rpm), 0.0)["elastic_twist_rad"][-1])
        print(f"{rpm:6.0f} {100 * ct_r[i]:11.1f} {100 * cp_r[i]:11.1f} {100 * ct_e[i]:13.1f} {100 * cp_e[i]:13.1f} "
              f"{tip:14.2f}")
    print(f"max |error|: rigid CT {_max_pct(ct_r):.1f} %, CP {_max_pct(cp_r):.1f} %; "
          f"elastic CT {_max_pct(ct_e):.1f} %, CP {_max_pct(cp_e):.1f} %  (limit 10 %)")
    print(f"time per point: rigid {t_rigid * 1e3:.2f} ms, elastic {t_flex * 1e3:.2f} ms (Python call)")

    index = np.arange(data.rpm.size)
    splits = (("all points", index, index), ("even points", index[::2], index[1::2]),
              ("odd points", index[1::2], index[::2]), ("rpm <= 3994 (extrapolate)", index[:9], index[9:]))
    print("wash-in fit (least squares on relative CT and CP errors):")
    for name, fit_idx, check_idx in splits:
        kappa = validation.fit_elastic_twist(data_dir, validation.subset(data, fit_idx))
        ct, cp = validation.static_errors(validation.uiuc_rotor(data_dir, kappa), validation.subset(data, check_idx))
        print(f"  fitted on {name:27s} {kappa:6.3f} deg/N -> checked points: max |CT| {_max_pct(ct):4.1f} %, "
              f"max |CP| {_max_pct(cp):4.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
