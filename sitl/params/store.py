"""Parameter values: their stored form, validation against the table, and .params / YAML files.

The one place that says what a parameter value *is* once stored: a finite number, an
integer for INT32, inside the hard limits, and -- as a PX4 vehicle holds it --
a float32 for REAL32 (:func:`float32`). A :class:`ParamStore` holds one value per
table entry; every write is checked, and unknown names, NaN/inf, non-integers for INT32
and values outside the hard limits raise :class:`~sitl.errors.ParamError` with a
one-line message, the stored value left unchanged.

The vehicle (:class:`sitl.sim.simulation.Simulation`, hence PARAM_SET, ``--params`` and
``tuner params load``) is PX4's: it validates with ``out_of_range`` and so accepts a value
outside PX4's metadata range with a warning, as PX4 does; only the simulation's own limits
(:func:`model_limits`: the ``SIM_`` parameters and ``_MODEL_LIMITED``), NaN/inf and a vehicle that
cannot exist (sitl.params.physical) are refused. The tuner's search spaces keep PX4's ranges as
hard bounds (tuner.campaign.config).

In-process, ``sitl.simulate`` stores REAL32 values as given (float64); a vehicle -- the
MAVLink SITL and the tuner's in-process one, ``Simulation(float32_params=True)`` -- stores
them as float32 (a ``ParamStore(float32=True)``), so that both tuner backends fly the same
numbers. A value on its way to a vehicle is validated once and rounded once, in that
vehicle's :meth:`ParamStore.checked` (the one :func:`validate` call, rounding included).
"""
from __future__ import annotations

import math
from pathlib import Path
from types import MappingProxyType
from typing import Iterable, Mapping

import numpy as np

from sitl.errors import ConfigError, ParamError
from sitl.params.table import INT32, PARAM_NAMES, PARAMS, ParamDef

# MAV_PARAM_TYPE of the table's two types (MAVLink's values; also the type column of .params files).
MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9


def mav_param_type(d: ParamDef) -> int:
    return MAV_PARAM_TYPE_INT32 if d.is_int else MAV_PARAM_TYPE_REAL32


def float32(value: float) -> float:
    """The shortest decimal with the float32 of ``value`` (0.01f -> 0.01, not 0.0099999998).

    What a PX4 vehicle holds for a REAL32 parameter, written as the number the user typed:
    a value sent over MAVLink and echoed back is the same float64 on both ends.
    """
    return float(str(np.float32(value)))


# Like sitl.errors.finite_float, but the messages name the parameter and its limits (deliberately its own).
def validate(name: str, value, source: str = "", *, as_float32: bool = False,
             out_of_range: list | None = None) -> float:
    """Return ``value`` as stored for ``name`` (``as_float32``: a REAL32 as float32), or raise ParamError.

    ``out_of_range``: a value outside PX4's range is accepted, as PX4 accepts it, and noted there
    ("NAME=value [min, max] unit"); the simulation's own limits (:func:`model_limits`) still refuse.
    """
    where = f"{source}: " if source else ""
    d = PARAMS.get(name)
    if d is None:
        raise ParamError(f"{where}unknown parameter {name!r}")
    if isinstance(value, bool):
        value = int(value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParamError(f"{where}{name}: value {value!r} is not a number") from None
    if not math.isfinite(v):
        raise ParamError(f"{where}{name}: value {value!r} is not finite")
    if d.is_int and v != int(v):
        raise ParamError(f"{where}{name}: value {value!r} is not an integer (INT32 parameter)")
    if as_float32 and not d.is_int:
        v = float32(v)
    if v < d.min or v > d.max:
        if out_of_range is None or model_limits(d):
            raise ParamError(f"{where}{name}: value {v:g} outside [{d.min:g}, {d.max:g}] {d.unit}".rstrip())
        out_of_range.append(f"{name}={v:g} [{d.min:g}, {d.max:g}] {d.unit}".rstrip())
    return float(int(v)) if d.is_int else v


# Limits that are the simulation's, not PX4's metadata: the quadrotor model, the SIM_ physics and step.
_MODEL_LIMITED = frozenset({"CA_ROTOR_COUNT"})


def model_limits(d: ParamDef) -> bool:
    """True where ``d``'s limits are what the simulation can fly (refused from any source), not PX4's range."""
    return d.name.startswith("SIM_") or d.name in _MODEL_LIMITED


def vehicle_values(values: Mapping) -> dict[str, float]:
    """``values`` as a PX4 vehicle stores them (REAL32 as float32), each validated; ParamError on the first bad one."""
    return {str(k): validate(str(k), v, as_float32=True) for k, v in values.items()}


# Every table entry at its default, in table order: what a new store starts from (a copy; ~20 us to build afresh,
# and a simulation builds one per vehicle, a tuner's readiness check two).
_DEFAULTS: dict[str, float] = {d.name: float(d.default) for d in PARAMS.values()}


class ParamStore:
    """All parameter values of one vehicle, in table order.

    ``float32``: REAL32 values written to it are stored as a PX4 vehicle holds them
    (:func:`float32`, in the one :func:`validate` of each write). The values it starts from
    (``values``) are stored as given, as are values it restores (:meth:`restore`).
    """

    def __init__(self, values: Mapping[str, float] | None = None, source: str = "", *, float32: bool = False):
        self._values: dict[str, float] = dict(_DEFAULTS)
        self.float32 = False
        if values:
            self.update(values, source=source)
        self.float32 = bool(float32)

    # --- access -------------------------------------------------------------
    def __getitem__(self, name: str) -> float:
        try:
            return self._values[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._values

    def __len__(self) -> int:
        return len(self._values)

    def __iter__(self):
        return iter(self._values)

    def get(self, name: str, default=None):
        return self._values.get(name, default)

    def view(self) -> Mapping[str, float]:
        """The values as a read-only mapping, live: its look-ups skip __getitem__'s Python frame (binding the
        flight constants reads ~160 of them), and an unknown name is a KeyError there, not a ParamError."""
        return MappingProxyType(self._values)

    def checked(self, values: Mapping[str, float], source: str = "") -> dict[str, float]:
        """``values`` as this store would hold them, each validated once; ParamError on the first bad one."""
        return {str(k): validate(str(k), v, source, as_float32=self.float32) for k, v in values.items()}

    def set(self, name: str, value, source: str = "") -> float:
        v = validate(name, value, source, as_float32=self.float32)
        self._values[name] = v
        return v

    def update(self, values: Mapping[str, float], source: str = "") -> None:
        """Set several values atomically: all are validated before any is stored."""
        self._values.update(self.checked(values, source))

    def store_checked(self, checked: Mapping[str, float]) -> None:
        """Store values that :meth:`checked` returned (no second validation), in place."""
        self._values.update(checked)

    def restore(self, values: Mapping[str, float]) -> None:
        """Put back values this vehicle held before (its launch values, its airframe's): no validation,
        no rounding -- they were validated when first stored. Unknown names are ignored."""
        for name, v in values.items():
            if name in self._values:
                self._values[name] = float(v)

    def as_dict(self) -> dict[str, float]:
        return dict(self._values)

    def names(self) -> tuple[str, ...]:
        return PARAM_NAMES

    def index(self, name: str) -> int:
        return PARAM_NAMES.index(name)

    def definition(self, name: str) -> ParamDef:
        return PARAMS[name]

    def copy(self) -> "ParamStore":
        s = ParamStore.__new__(ParamStore)  # the values are this store's: no defaults to fill in first
        s._values = dict(self._values)
        s.float32 = self.float32
        return s

    def diff_from_defaults(self) -> dict[str, float]:
        return {n: v for n, v in self._values.items() if v != PARAMS[n].default}


# --- files ---------------------------------------------------------------------

def _format_value(d: ParamDef, v: float) -> str:
    return str(int(v)) if d.is_int else repr(float(v))


def write_params_file(path: str | Path, values: Mapping[str, float], names: Iterable[str] | None = None,
                      sysid: int = 1, compid: int = 1) -> None:
    """Write a QGroundControl-loadable ``.params`` file (tab separated)."""
    lines = [
        "# Onboard parameters for Vehicle 1",
        "#",
        "# Stack: PX4 Pro",
        "# Vehicle: Multi-Rotor",
        "#",
        "# Vehicle-Id Component-Id Name Value Type",
    ]
    for name in names if names is not None else values:
        d = PARAMS[name]
        lines.append(f"{sysid}\t{compid}\t{name}\t{_format_value(d, values[name])}\t{mav_param_type(d)}")
    Path(path).write_text("\n".join(lines) + "\n")


def parse_params_lines(path: str | Path) -> list[tuple[int, str, str]]:
    """(line number, NAME, VALUE text) of every parameter line of a ``.params`` file; ConfigError: one line."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: parameter file not found")
    try:
        text = p.read_text(errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot be read as a text parameter file ({type(exc).__name__})") from None
    rows = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.split("\t") if "\t" in line else line.split()
        if len(fields) < 4:
            raise ConfigError(f"{p}:{lineno}: expected 'sysid compid NAME VALUE [TYPE]', got {raw!r}")
        rows.append((lineno, fields[2].strip(), fields[3].strip()))
    return rows


def read_params_file(path: str | Path, *, as_float32: bool = False, out_of_range: list | None = None
                     ) -> dict[str, float]:
    """Read a QGroundControl ``.params`` file or a YAML mapping of name: value.

    Every value is validated (``as_float32``: REAL32 rounded as a vehicle stores them); errors
    name the file and line. ``out_of_range``: as :func:`validate` (None: refused).
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: parameter file not found")
    if p.suffix.lower() in (".yaml", ".yml"):
        return _read_yaml_params(p, as_float32, out_of_range)
    return {name: validate(name, value, source=f"{p}:{lineno}", as_float32=as_float32, out_of_range=out_of_range)
            for lineno, name, value in parse_params_lines(p)}


def _read_yaml_params(p: Path, as_float32: bool = False, out_of_range: list | None = None) -> dict[str, float]:
    from sitl.yaml_io import read_yaml

    data = read_yaml(p, "parameter file")
    if data is None:
        return {}
    if isinstance(data, dict) and "params" in data and isinstance(data["params"], dict):
        data = data["params"]
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping of PARAM_NAME: value")
    return {str(k): validate(str(k), v, source=str(p), as_float32=as_float32, out_of_range=out_of_range)
            for k, v in data.items()}


def load_params(params, *, as_float32: bool = False, out_of_range: list | None = None) -> dict[str, float]:
    """Accept None, a mapping or a path (.params or .yaml) and return values validated once
    (``as_float32``: REAL32 values rounded as a PX4 vehicle stores them, in that validation;
    ``out_of_range``: values outside PX4's range accepted and listed there, as :func:`validate`)."""
    if params is None:
        return {}
    if isinstance(params, (str, Path)):
        return read_params_file(params, as_float32=as_float32, out_of_range=out_of_range)
    if isinstance(params, Mapping):
        return {str(k): validate(str(k), v, as_float32=as_float32, out_of_range=out_of_range)
                for k, v in params.items()}
    raise ParamError(f"params must be a mapping or a file path, not {type(params).__name__}")
