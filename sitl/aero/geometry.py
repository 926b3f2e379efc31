"""Rotor blade geometry: CSV reading, validation and discretisation into BEMT annuli.

A geometry CSV has one row per blade station, with columns

- ``r_over_R``   radial position / tip radius, increasing, in (0, 1];
- ``c_over_R``   chord / tip radius, > 0;
- ``twist_deg``  blade pitch angle of the chord line from the rotor plane, deg
  (``beta_deg`` and ``pitch_deg`` are accepted as the same column);
- ``airfoil``    optional section name in the polar table (e.g. ``GOE_450``).

The blade between the hub radius and the tip is cut into ``n_sections``
annuli of equal width; chord and pitch are interpolated linearly at each
annulus mid-radius (held constant beyond the first/last station) and the
section is the airfoil of the nearest station.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np

from sitl.aero.polars import PolarSet, PolarTable, load_polars
from sitl.errors import ConfigError, finite_float

DATA_DIR = Path(__file__).resolve().parent / "data"

# The paper's vehicle rotor (appendix Table "Simulation parameters"): 2 blades,
# D = 0.6 m, hub radius 0.02 m, 8 BEMT sections; blade shape of the T-Motor 28"
# propeller scaled to D = 0.6 m (sitl.aero.default_rotor derives the CSV).
PAPER_ROTOR_CSV = DATA_DIR / "rotor_paper_d600.csv"
PAPER_DIAMETER_M = 0.6
PAPER_BLADES = 2
PAPER_HUB_RADIUS_M = 0.02
PAPER_SECTIONS = 8

# Section used when a CSV has no airfoil column and none is given: APC states that
# the dominant section of its propellers is Clark-Y-like.
DEFAULT_AIRFOIL = "clarky"

_TWIST_COLUMNS = ("twist_deg", "beta_deg", "pitch_deg")


class Rotor(NamedTuple):
    """A discretised rotor, numba-passable. Lengths in m, angles in rad.

    Arrays have one entry per annulus (shape (n_sections,)): mid-radius ``r_m``,
    width ``dr_m``, chord ``chord_m``, pitch ``twist_rad`` and ``airfoil`` (int64
    index into ``polars``).
    """

    radius_m: float
    hub_radius_m: float
    blades: int
    r_m: np.ndarray
    dr_m: np.ndarray
    chord_m: np.ndarray
    twist_rad: np.ndarray
    airfoil: np.ndarray
    polars: PolarTable
    # Elastic wash-in (blade pitch gained per newton of blade thrust, at the tip; zero at
    # the hub, linear in between): 0 for a stiff blade. See sitl/aero/README.md.
    elastic_twist_rad_per_N: float = 0.0

    @property
    def diameter_m(self) -> float:
        return 2.0 * self.radius_m


class BladeStations(NamedTuple):
    """Stations read from a geometry CSV (dimensionless radius and chord, pitch in deg)."""

    r_over_R: np.ndarray
    c_over_R: np.ndarray
    twist_deg: np.ndarray
    airfoil: tuple[str, ...] | None


def _number(text: str, path: Path, column: str, row: int) -> float:
    return finite_float(text, f"{path}: line {row}, column {column}")


def read_stations(path: str | Path) -> BladeStations:
    """Read and validate a blade geometry CSV (see module docstring)."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            # Lines starting with '#' are comments; keep file line numbers for messages.
            lines = [(n, ln) for n, ln in enumerate(fh, start=1) if ln.strip() and not ln.lstrip().startswith("#")]
        parsed = list(csv.reader([ln for _, ln in lines]))
    except FileNotFoundError:
        raise ConfigError(f"{path}: geometry file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a geometry CSV") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ConfigError(f"{path}: cannot read geometry CSV ({exc})") from None
    if not parsed:
        raise ConfigError(f"{path}: empty geometry file")
    header = [h.strip() for h in parsed[0]]
    rows = []
    for (line_no, _), fields in zip(lines[1:], parsed[1:]):
        if len(fields) != len(header):
            raise ConfigError(f"{path}: line {line_no}: {len(fields)} fields, header has {len(header)}")
        rows.append((line_no, dict(zip(header, (f.strip() for f in fields)))))
    for col in ("r_over_R", "c_over_R"):
        if col not in header:
            raise ConfigError(f"{path}: missing column {col!r} (columns: {', '.join(header) or 'none'})")
    twist_col = next((c for c in _TWIST_COLUMNS if c in header), None)
    if twist_col is None:
        raise ConfigError(f"{path}: missing column 'twist_deg' (columns: {', '.join(header)})")
    if len(rows) < 2:
        raise ConfigError(f"{path}: needs at least 2 stations, found {len(rows)}")
    r, c, t, af = [], [], [], []
    for i, row in rows:
        r.append(_number(row.get("r_over_R"), path, "r_over_R", i))
        c.append(_number(row.get("c_over_R"), path, "c_over_R", i))
        t.append(_number(row.get(twist_col), path, twist_col, i))
        if "airfoil" in header:
            name = (row.get("airfoil") or "").strip()
            if not name:
                raise ConfigError(f"{path}: line {i}, column airfoil: empty")
            af.append(name)
        if not 0.0 < r[-1] <= 1.0:
            raise ConfigError(f"{path}: line {i}, column r_over_R: {r[-1]} outside (0, 1]")
        if c[-1] <= 0.0:
            raise ConfigError(f"{path}: line {i}, column c_over_R: {c[-1]} must be > 0")
        if abs(t[-1]) >= 90.0:
            raise ConfigError(f"{path}: line {i}, column {twist_col}: {t[-1]} outside (-90, 90) deg")
        if len(r) > 1 and r[-1] <= r[-2]:
            raise ConfigError(f"{path}: line {i}, column r_over_R: {r[-1]} not increasing")
    return BladeStations(np.array(r), np.array(c), np.array(t), tuple(af) if af else None)


def _positive(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: not a number: {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ConfigError(f"{name}: must be a finite number > 0, got {value!r}")
    return v


def discretise(
    stations: BladeStations,
    *,
    diameter_m: float,
    blades: int,
    hub_radius_m: float,
    n_sections: int,
    airfoils: str | Sequence[str] | None = None,
    polars: PolarSet | None = None,
    source: str = "geometry",
    elastic_twist_deg_per_N: float = 0.0,
) -> Rotor:
    """Cut the blade into ``n_sections`` equal annuli from hub to tip (module docstring)."""
    diameter_m = _positive(diameter_m, "diameter")
    radius = 0.5 * diameter_m
    try:
        hub = float(hub_radius_m)
    except (TypeError, ValueError):
        raise ConfigError(f"hub radius: not a number: {hub_radius_m!r}") from None
    if not math.isfinite(hub) or hub < 0.0 or hub >= radius:
        raise ConfigError(f"hub radius: must be in [0, {radius}) m, got {hub_radius_m!r}")
    if isinstance(blades, bool) or int(blades) != blades or int(blades) < 1:
        raise ConfigError(f"blades: must be a whole number >= 1, got {blades!r}")
    if isinstance(n_sections, bool) or int(n_sections) != n_sections or not 1 <= int(n_sections) <= 1000:
        raise ConfigError(f"n_sections: must be a whole number in [1, 1000], got {n_sections!r}")
    n = int(n_sections)
    try:
        kappa_deg = float(elastic_twist_deg_per_N)
    except (TypeError, ValueError):
        raise ConfigError(f"elastic twist: not a number: {elastic_twist_deg_per_N!r}") from None
    if not math.isfinite(kappa_deg) or abs(kappa_deg) > 10.0:
        raise ConfigError(f"elastic twist: must be finite, within +-10 deg/N, got {elastic_twist_deg_per_N!r}")
    polars = polars or load_polars()

    if airfoils is None:
        names = stations.airfoil or (DEFAULT_AIRFOIL,) * stations.r_over_R.size
    elif isinstance(airfoils, str):
        names = (airfoils,) * stations.r_over_R.size
    else:
        names = tuple(airfoils)
        if len(names) != stations.r_over_R.size:
            raise ConfigError(f"{source}: {len(names)} airfoil names for {stations.r_over_R.size} stations")
    station_index = np.array([polars.index(nm) for nm in names], dtype=np.int64)

    width = (radius - hub) / n
    r_mid = hub + (np.arange(n) + 0.5) * width
    x = r_mid / radius
    chord = np.interp(x, stations.r_over_R, stations.c_over_R) * radius
    twist = np.radians(np.interp(x, stations.r_over_R, stations.twist_deg))
    nearest = np.argmin(np.abs(x[:, None] - stations.r_over_R[None, :]), axis=1)
    return Rotor(
        radius_m=radius,
        hub_radius_m=hub,
        blades=int(blades),
        r_m=r_mid,
        dr_m=np.full(n, width),
        chord_m=chord,
        twist_rad=twist,
        airfoil=station_index[nearest],
        polars=polars.table,
        elastic_twist_rad_per_N=math.radians(kappa_deg),
    )


def load_rotor(
    geometry_csv: str | Path | None = None,
    diameter_m: float | None = None,
    blades: int | None = None,
    hub_radius_m: float | None = None,
    n_sections: int | None = None,
    *,
    airfoils: str | Sequence[str] | None = None,
    elastic_twist_deg_per_N: float = 0.0,
) -> Rotor:
    """Load a rotor for the BEMT.

    Without ``geometry_csv``: the paper's vehicle rotor (2 blades, D 0.6 m, hub
    0.02 m, 8 sections); any argument given overrides that default. With a CSV:
    ``diameter_m`` is required, ``blades`` defaults to 2, ``hub_radius_m`` to the
    first station's radius and ``n_sections`` to the number of stations.
    ``airfoils`` (one name, or one per station) fills or overrides the CSV's
    airfoil column; without either, every section is Clark-Y.
    ``elastic_twist_deg_per_N``: tip pitch gained per newton of blade thrust
    (a flexible blade's wash-in; 0, the default, is a rigid blade).
    """
    if geometry_csv is None:
        stations = read_stations(PAPER_ROTOR_CSV)
        diameter_m = PAPER_DIAMETER_M if diameter_m is None else diameter_m
        blades = PAPER_BLADES if blades is None else blades
        hub_radius_m = PAPER_HUB_RADIUS_M if hub_radius_m is None else hub_radius_m
        n_sections = PAPER_SECTIONS if n_sections is None else n_sections
        source = str(PAPER_ROTOR_CSV)
    else:
        stations = read_stations(geometry_csv)
        source = str(geometry_csv)
        if diameter_m is None:
            raise ConfigError(f"{geometry_csv}: a rotor diameter is required with a geometry file")
        diameter_m = _positive(diameter_m, "diameter")
        blades = 2 if blades is None else blades
        hub_radius_m = stations.r_over_R[0] * 0.5 * diameter_m if hub_radius_m is None else hub_radius_m
        n_sections = stations.r_over_R.size if n_sections is None else n_sections
    return discretise(
        stations,
        diameter_m=diameter_m,
        blades=blades,
        hub_radius_m=hub_radius_m,
        n_sections=n_sections,
        airfoils=airfoils,
        source=source,
        elastic_twist_deg_per_N=elastic_twist_deg_per_N,
    )
