"""BEMT validation against the UIUC static measurements of the APC 11x4.7 SF propeller.

The measurements (``uiuc_apcsf_11x4.7_static.csv``: RPM, CT, CP) and the blade
(``uiuc_apcsf_11x4.7_geom.csv``) are read from the shared data folder, never
copied. APC's thin slow-flyer blade is modelled with the low-Re Eppler E63
inboard (r/R <= 0.5) and a thin, strongly cambered NACA 6406 outboard, and with
elastic wash-in: the blade is thin nylon/glass and gains pitch under load. Its
one structural constant, ``ELASTIC_TWIST_DEG_PER_N``, is identified from these
measurements by ``fit_elastic_twist`` (least squares on the relative CT and CP
errors); fitting on half the points and checking the other half is how the
tests show it predicts rather than merely interpolates (sitl/aero/README.md).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sitl.aero.bemt import bemt_solve
from sitl.aero.geometry import Rotor, load_rotor, read_stations
from sitl.errors import ConfigError

UIUC_DIAMETER_M = 11 * 0.0254
UIUC_BLADES = 2
INBOARD_AIRFOIL, OUTBOARD_AIRFOIL, AIRFOIL_SPLIT_R_OVER_R = "e63", "naca6406", 0.5
# Identified by fit_elastic_twist on all 16 static points (benchmarks/bemt_uiuc_validation.py
# prints the fit); the tip gains 2.6 deg at 6021 rpm (blade thrust 4.9 N).
ELASTIC_TWIST_DEG_PER_N = 0.558
GEOMETRY_FILE = "uiuc_apcsf_11x4.7_geom.csv"
STATIC_FILE = "uiuc_apcsf_11x4.7_static.csv"


class StaticData(NamedTuple):
    """UIUC static test: rpm and the measured CT, CP at each."""

    rpm: np.ndarray
    ct: np.ndarray
    cp: np.ndarray


def read_static(data_dir: str | Path) -> StaticData:
    """The static measurements; ConfigError naming the file if missing or malformed."""
    path = Path(data_dir) / STATIC_FILE
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except FileNotFoundError:
        raise ConfigError(f"{path}: UIUC static measurements not found") from None
    except ValueError as exc:
        raise ConfigError(f"{path}: not an RPM,CT,CP table ({exc})") from None
    if table.shape[1] != 3 or not np.all(np.isfinite(table)):
        raise ConfigError(f"{path}: expected three finite columns RPM,CT,CP")
    return StaticData(table[:, 0], table[:, 1], table[:, 2])


def uiuc_rotor(data_dir: str | Path, elastic_twist_deg_per_N: float = ELASTIC_TWIST_DEG_PER_N) -> Rotor:
    """The APC 11x4.7 SF rotor (one annulus per measured station)."""
    geom = Path(data_dir) / GEOMETRY_FILE
    r_over_r = read_stations(geom).r_over_R  # ConfigError naming the file if missing or malformed
    airfoils = [INBOARD_AIRFOIL if x <= AIRFOIL_SPLIT_R_OVER_R else OUTBOARD_AIRFOIL for x in r_over_r]
    return load_rotor(geom, diameter_m=UIUC_DIAMETER_M, blades=UIUC_BLADES, airfoils=airfoils,
                      elastic_twist_deg_per_N=elastic_twist_deg_per_N)


def static_errors(rotor: Rotor, data: StaticData) -> tuple[np.ndarray, np.ndarray]:
    """Relative errors (predicted / measured - 1) of CT and CP at each measured rpm, V = 0."""
    res = [bemt_solve(rotor, float(r), 0.0) for r in data.rpm]
    return np.array([x.CT for x in res]) / data.ct - 1.0, np.array([x.CP for x in res]) / data.cp - 1.0


def fit_elastic_twist(data_dir: str | Path, data: StaticData, bound_deg_per_N: float = 2.0) -> float:
    """Wash-in (deg/N) minimising the summed squared relative CT and CP errors over ``data``."""
    from scipy.optimize import minimize_scalar

    base = uiuc_rotor(data_dir, 0.0)

    def loss(kappa_deg: float) -> float:
        ct, cp = static_errors(base._replace(elastic_twist_rad_per_N=math.radians(kappa_deg)), data)
        return float(np.sum(ct**2) + np.sum(cp**2))

    res = minimize_scalar(loss, bounds=(0.0, bound_deg_per_N), method="bounded", options={"xatol": 1e-4})
    return float(res.x)


def subset(data: StaticData, index) -> StaticData:
    return StaticData(data.rpm[index], data.ct[index], data.cp[index])
