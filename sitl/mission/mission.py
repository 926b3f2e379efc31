"""Missions: YAML files -> a list of items in local NED, and the array the kernel flies.

A mission file (see ``configs/missions/``) gives items in local ENU metres (x east,
y north, z up: the paper's frame) or as lat/lon/alt relative to a home:

    name: composite_train
    frame: local_enu            # or: global (then every item has lat, lon, alt)
    home: {lat: 47.3977, lon: 8.5456, alt: 488.0}
    cruise_speed_m_s: 5.0       # speed of every item (PX4 DO_CHANGE_SPEED); absent: MPC_XY_CRUISE
    acceptance_radius_m: 2.0    # default acceptance radius (else NAV_ACC_RAD)
    time_limit_s: 150
    stall_timeout_s: 5          # end the flight if the vehicle has not moved for this long
    items:
      - {type: takeoff, alt: 10}
      - {type: waypoint, x: 10, y: 10, z: 70, hold_s: 0, speed_m_s: 5, acceptance_radius_m: 2}  # speed: DO_CHANGE_SPEED
      - {type: land}

``waypoints: [[x, y, z], ...]`` is accepted as shorthand for a list of waypoint items.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from sitl.errors import MissionError
from sitl.frames import enu_to_ned, latlon_to_ned

# MAV_CMD values (MAVLink common) used as item types.
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20

_TYPES = {"waypoint": MAV_CMD_NAV_WAYPOINT, "takeoff": MAV_CMD_NAV_TAKEOFF, "land": MAV_CMD_NAV_LAND,
          "return": MAV_CMD_NAV_RETURN_TO_LAUNCH}
_TYPE_NAMES = {v: k for k, v in _TYPES.items()}

# Column layout of Mission.to_array(), shared with the navigator kernel.
ITEM_CMD, ITEM_N, ITEM_E, ITEM_D, ITEM_ACC_RAD, ITEM_SPEED, ITEM_HOLD, ITEM_YAW = range(8)
ITEM_COLUMNS = 8

DEFAULT_HOME = (47.397742, 8.545594, 488.0)  # PX4 SITL's default home (Zurich)


@dataclass(frozen=True)
class MissionItem:
    """One item. position_ned_m is NaN where the item leaves it free (e.g. land in place)."""

    command: int
    position_ned_m: tuple[float, float, float]
    acceptance_radius_m: float = math.nan  # NaN: use the mission's / NAV_ACC_RAD
    speed_m_s: float = math.nan  # NaN: use the mission's cruise speed / MPC_XY_CRUISE
    hold_s: float = 0.0
    yaw_rad: float = math.nan  # NaN: keep heading

    @property
    def type_name(self) -> str:
        return _TYPE_NAMES.get(self.command, str(self.command))


@dataclass(frozen=True)
class Mission:
    items: tuple[MissionItem, ...]
    name: str = "mission"
    home: tuple[float, float, float] = DEFAULT_HOME  # lat deg, lon deg, alt m AMSL
    time_limit_s: float = 150.0
    stall_timeout_s: float = 5.0
    source: str = ""
    extra: dict = field(default_factory=dict, compare=False)

    @property
    def waypoint_count(self) -> int:
        return len(self.items)

    def to_array(self, default_acc_rad_m: float, default_speed_m_s: float) -> np.ndarray:
        """(n, ITEM_COLUMNS) float64 array for the kernel, defaults filled in."""
        a = np.full((max(len(self.items), 1), ITEM_COLUMNS), np.nan)
        if not self.items:
            a[0, ITEM_CMD] = -1.0  # empty mission
            return a
        for i, it in enumerate(self.items):
            a[i, ITEM_CMD] = it.command
            a[i, ITEM_N:ITEM_D + 1] = it.position_ned_m
            a[i, ITEM_ACC_RAD] = default_acc_rad_m if math.isnan(it.acceptance_radius_m) else it.acceptance_radius_m
            a[i, ITEM_SPEED] = default_speed_m_s if math.isnan(it.speed_m_s) else it.speed_m_s
            a[i, ITEM_HOLD] = it.hold_s
            a[i, ITEM_YAW] = it.yaw_rad
        return a

    def with_items(self, items) -> "Mission":
        return replace(self, items=tuple(items))


# Like sitl.errors.finite_float, but the message names the mission key (deliberately its own).
def _num(src: str, where: str, key: str, value, *, positive=False, nonneg=False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise MissionError(f"{src}: {where}: '{key}' must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise MissionError(f"{src}: {where}: '{key}' must be finite, got {value!r}")
    if positive and v <= 0:
        raise MissionError(f"{src}: {where}: '{key}' must be > 0, got {v:g}")
    if nonneg and v < 0:
        raise MissionError(f"{src}: {where}: '{key}' must be >= 0, got {v:g}")
    return v


def mission_from_dict(data, source: str = "<mission>") -> Mission:
    """Build a Mission from a parsed YAML mapping; every problem names its field."""
    if not isinstance(data, dict):
        raise MissionError(f"{source}: a mission must be a mapping with 'items' or 'waypoints'")
    known = {"name", "frame", "home", "cruise_speed_m_s", "acceptance_radius_m", "time_limit_s",
             "stall_timeout_s", "items", "waypoints", "description"}
    for k in data:
        if k not in known:
            raise MissionError(f"{source}: unknown field {k!r} (known: {', '.join(sorted(known))})")
    frame = data.get("frame", "local_enu")
    if frame not in ("local_enu", "global"):
        raise MissionError(f"{source}: 'frame' must be 'local_enu' or 'global', got {frame!r}")
    home = DEFAULT_HOME
    if "home" in data:
        h = data["home"]
        if not isinstance(h, dict) or not {"lat", "lon"} <= set(h):
            raise MissionError(f"{source}: 'home' must be a mapping with lat, lon [, alt]")
        home = (_num(source, "home", "lat", h["lat"]), _num(source, "home", "lon", h["lon"]),
                _num(source, "home", "alt", h.get("alt", 0.0)))
        if not (-90 <= home[0] <= 90 and -180 <= home[1] <= 180):
            raise MissionError(f"{source}: home: lat/lon out of range ({home[0]}, {home[1]})")
    cruise = _num(source, "mission", "cruise_speed_m_s", data["cruise_speed_m_s"], positive=True) \
        if "cruise_speed_m_s" in data else math.nan
    acc = _num(source, "mission", "acceptance_radius_m", data["acceptance_radius_m"], positive=True) \
        if "acceptance_radius_m" in data else math.nan
    tlim = _num(source, "mission", "time_limit_s", data.get("time_limit_s", 150.0), positive=True)
    stall = _num(source, "mission", "stall_timeout_s", data.get("stall_timeout_s", 5.0), positive=True)

    raw_items = []
    if "waypoints" in data:
        wps = data["waypoints"]
        if not isinstance(wps, list):
            raise MissionError(f"{source}: 'waypoints' must be a list of [x, y, z]")
        for i, w in enumerate(wps):
            if not isinstance(w, (list, tuple)) or len(w) != 3:
                raise MissionError(f"{source}: waypoints[{i}]: expected [x, y, z], got {w!r}")
            raw_items.append({"type": "waypoint", "x": w[0], "y": w[1], "z": w[2]})
    if "items" in data:
        if not isinstance(data["items"], list):
            raise MissionError(f"{source}: 'items' must be a list")
        raw_items.extend(data["items"])
    if not raw_items:
        raise MissionError(f"{source}: mission has no items (give 'items' or 'waypoints')")

    items = []
    for i, it in enumerate(raw_items):
        where = f"items[{i}]"
        if not isinstance(it, dict):
            raise MissionError(f"{source}: {where}: expected a mapping, got {it!r}")
        typ = it.get("type", "waypoint")
        if typ not in _TYPES:
            raise MissionError(f"{source}: {where}: unknown type {typ!r} (waypoint, takeoff, land, return)")
        allowed = {"type", "x", "y", "z", "lat", "lon", "alt", "acceptance_radius_m", "speed_m_s", "hold_s", "yaw_deg"}
        for k in it:
            if k not in allowed:
                raise MissionError(f"{source}: {where}: unknown field {k!r}")
        pos = [math.nan, math.nan, math.nan]
        if frame == "global" and ("lat" in it or "lon" in it):
            if not {"lat", "lon"} <= set(it):
                raise MissionError(f"{source}: {where}: needs both 'lat' and 'lon'")
            alt = _num(source, where, "alt", it.get("alt", home[2]))
            ned = latlon_to_ned(_num(source, where, "lat", it["lat"]), _num(source, where, "lon", it["lon"]),
                                alt, *home)
            pos = list(ned)
        else:
            if frame == "global" and typ == "waypoint":
                raise MissionError(f"{source}: {where}: a global waypoint needs 'lat' and 'lon'")
            e = _num(source, where, "x", it["x"]) if "x" in it else math.nan
            n = _num(source, where, "y", it["y"]) if "y" in it else math.nan
            up = _num(source, where, "z", it["z"]) if "z" in it else math.nan
            if typ == "takeoff" and "alt" in it:
                up = _num(source, where, "alt", it["alt"], nonneg=True)
            if typ == "waypoint" and any(math.isnan(v) for v in (e, n, up)):
                raise MissionError(f"{source}: {where}: a waypoint needs x, y and z")
            if math.isnan(e) != math.isnan(n):
                raise MissionError(f"{source}: {where}: give both x and y or neither")
            ned = enu_to_ned([e, n, up])
            pos = [float(ned[0]), float(ned[1]), float(ned[2])]
        if typ == "takeoff" and math.isnan(pos[2]):
            raise MissionError(f"{source}: {where}: a takeoff needs 'alt' (m above home)")
        items.append(MissionItem(
            command=_TYPES[typ],
            position_ned_m=(pos[0], pos[1], pos[2]),
            acceptance_radius_m=_num(source, where, "acceptance_radius_m", it["acceptance_radius_m"], positive=True)
            if "acceptance_radius_m" in it else acc,
            speed_m_s=_num(source, where, "speed_m_s", it["speed_m_s"], positive=True) if "speed_m_s" in it else cruise,
            hold_s=_num(source, where, "hold_s", it.get("hold_s", 0.0), nonneg=True),
            yaw_rad=math.radians(_num(source, where, "yaw_deg", it["yaw_deg"])) if "yaw_deg" in it else math.nan,
        ))
    return Mission(items=tuple(items), name=str(data.get("name", Path(source).stem)), home=home,
                   time_limit_s=tlim, stall_timeout_s=stall, source=source)


def load_mission(mission) -> Mission:
    """A Mission from a Mission, a mapping or a YAML path."""
    if isinstance(mission, Mission):
        return mission
    if isinstance(mission, dict):
        return mission_from_dict(mission)
    from sitl.yaml_io import read_yaml

    data = read_yaml(mission, "mission file", error=MissionError)
    return mission_from_dict(data, source=str(mission))
