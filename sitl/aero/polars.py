"""Run-time airfoil polars: the shipped 360-deg CL/CD tables and a numba lookup.

The tables are generated once by ``sitl.aero.polar_generation`` (NeuralFoil +
Viterna post-stall) and read here with numpy only.
"""
from __future__ import annotations

import math
import re
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
from sitl.jit import njit

from sitl.errors import ConfigError

DEFAULT_POLARS = Path(__file__).resolve().parent / "data" / "polars_neuralfoil.npz"


class PolarTable(NamedTuple):
    """CL, CD on a uniform grid of alpha (rad, [-pi, pi]) x log10(Re); arrays float64.

    ``cl[i, j, k]`` is airfoil i at ``log10_re[j]`` and ``alpha_rad[k]``.
    Outside the Re grid the nearest Reynolds number is used (clamped).
    """

    alpha_rad: np.ndarray
    log10_re: np.ndarray
    cl: np.ndarray
    cd: np.ndarray


class PolarSet(NamedTuple):
    """A polar table with the airfoil names of its first axis."""

    table: PolarTable
    names: tuple[str, ...]

    def index(self, name: str) -> int:
        """Index of an airfoil (names are matched case- and punctuation-blind: 'GOE_450' = 'goe450')."""
        key = normalise_airfoil_name(name)
        if key not in self.names:
            raise ConfigError(f"unknown airfoil {name!r}; known: {', '.join(self.names)}")
        return self.names.index(key)


def normalise_airfoil_name(name: str) -> str:
    return re.sub(r"[^a-z0-9]", "", str(name).lower())


@lru_cache(maxsize=4)
def load_polars(path: str | Path | None = None) -> PolarSet:
    """Load a polar table written by ``sitl.aero.polar_generation`` (default: the shipped one)."""
    p = Path(path) if path is not None else DEFAULT_POLARS
    try:
        with np.load(p, allow_pickle=False) as data:
            names = tuple(normalise_airfoil_name(n) for n in data["names"])
            alpha = np.radians(np.asarray(data["alpha_deg"], dtype=np.float64))
            table = PolarTable(
                alpha_rad=alpha,
                log10_re=np.ascontiguousarray(data["log10_re"], dtype=np.float64),
                cl=np.ascontiguousarray(data["cl"], dtype=np.float64),
                cd=np.ascontiguousarray(data["cd"], dtype=np.float64),
            )
    except FileNotFoundError:
        raise ConfigError(f"{p}: polar table not found") from None
    except (KeyError, ValueError, OSError) as exc:
        raise ConfigError(f"{p}: not a polar table ({exc})") from None
    return PolarSet(table=table, names=names)


@njit(cache=True)
def polar_cl_cd(table, airfoil, alpha_rad, reynolds):
    """(CL, CD) of airfoil index ``airfoil`` at ``alpha_rad`` (any value, wrapped) and Reynolds number.

    Bilinear in alpha and log10(Re) on the table's uniform grids.
    """
    a = alpha_rad - 2.0 * math.pi * math.floor((alpha_rad + math.pi) / (2.0 * math.pi))
    a_grid = table.alpha_rad
    n_a = a_grid.shape[0]
    da = (a_grid[n_a - 1] - a_grid[0]) / (n_a - 1)
    xa = (a - a_grid[0]) / da
    ka = int(xa)
    if ka < 0:
        ka = 0
    elif ka > n_a - 2:
        ka = n_a - 2
    wa = xa - ka

    r_grid = table.log10_re
    n_r = r_grid.shape[0]
    lr = math.log10(reynolds) if reynolds > 0.0 else r_grid[0]
    dr = (r_grid[n_r - 1] - r_grid[0]) / (n_r - 1)
    xr = (lr - r_grid[0]) / dr
    if xr < 0.0:
        xr = 0.0
    elif xr > n_r - 1:
        xr = n_r - 1.0
    kr = int(xr)
    if kr > n_r - 2:
        kr = n_r - 2
    wr = xr - kr

    cl_t = table.cl
    cd_t = table.cd
    c00 = cl_t[airfoil, kr, ka]
    c01 = cl_t[airfoil, kr, ka + 1]
    c10 = cl_t[airfoil, kr + 1, ka]
    c11 = cl_t[airfoil, kr + 1, ka + 1]
    cl = (1.0 - wr) * ((1.0 - wa) * c00 + wa * c01) + wr * ((1.0 - wa) * c10 + wa * c11)
    d00 = cd_t[airfoil, kr, ka]
    d01 = cd_t[airfoil, kr, ka + 1]
    d10 = cd_t[airfoil, kr + 1, ka]
    d11 = cd_t[airfoil, kr + 1, ka + 1]
    cd = (1.0 - wr) * ((1.0 - wa) * d00 + wa * d01) + wr * ((1.0 - wa) * d10 + wa * d11)
    return cl, cd
