"""Mission files: frames, defaults and malformed input."""
import math

import numpy as np
import pytest

from sitl.errors import MissionError
from sitl.frames import latlon_to_ned, ned_to_latlon
from sitl.mission.mission import MAV_CMD_NAV_LAND, MAV_CMD_NAV_TAKEOFF, load_mission, mission_from_dict

from conftest import MISSIONS


def test_paper_missions_load_in_ned():
    m = load_mission(MISSIONS / "composite_train.yaml")
    assert len(m.items) == 9 and m.time_limit_s == 150
    # ENU (x east, y north, z up) (90, 10, 70) -> NED (10, 90, -70)
    assert m.items[1].position_ned_m == (10.0, 90.0, -70.0)
    # no speed in the file: the items fly MPC_XY_CRUISE (PX4: a mission without DO_CHANGE_SPEED)
    assert m.items[0].acceptance_radius_m == 2.0 and math.isnan(m.items[0].speed_m_s)
    assert m.to_array(default_acc_rad_m=10.0, default_speed_m_s=6.5)[0, 5] == 6.5
    u = load_mission(MISSIONS / "unseen_test.yaml")
    assert u.items[-1].position_ned_m == (0.0, 0.0, -2.0)


def test_takeoff_and_land_items():
    m = mission_from_dict({"items": [{"type": "takeoff", "alt": 12}, {"type": "land"}]})
    assert m.items[0].command == MAV_CMD_NAV_TAKEOFF and m.items[0].position_ned_m[2] == -12
    assert m.items[1].command == MAV_CMD_NAV_LAND and math.isnan(m.items[1].position_ned_m[0])
    a = m.to_array(default_acc_rad_m=10.0, default_speed_m_s=5.0)
    assert a.shape == (2, 8) and a[0, 4] == 10.0


def test_global_frame_round_trip():
    home = (47.397742, 8.545594, 488.0)
    ned = latlon_to_ned(47.398742, 8.546594, 508.0, *home)
    assert ned[0] == pytest.approx(111.2, abs=0.5) and ned[2] == pytest.approx(-20.0)
    lat, lon = ned_to_latlon(ned[0], ned[1], home[0], home[1])
    assert lat == pytest.approx(47.398742, abs=1e-9) and lon == pytest.approx(8.546594, abs=1e-9)
    m = mission_from_dict({"frame": "global", "home": {"lat": home[0], "lon": home[1], "alt": home[2]},
                           "items": [{"lat": 47.398742, "lon": 8.546594, "alt": 508.0}]})
    assert np.allclose(m.items[0].position_ned_m, ned)


@pytest.mark.parametrize("data,fragment", [
    ({"waypoints": [[1, 2]]}, "waypoints[0]: expected [x, y, z]"),
    ({"items": [{"type": "waypoint", "x": 1, "y": 2}]}, "items[0]: a waypoint needs x, y and z"),
    ({"items": [{"type": "hover"}]}, "items[0]: unknown type 'hover'"),
    ({"items": [{"x": 1, "y": 1, "z": "high"}]}, "items[0]: 'z' must be a number"),
    ({"items": [{"x": 1, "y": 1, "z": 2, "speed_m_s": -1}]}, "'speed_m_s' must be > 0"),
    ({"waypoints": [[0, 0, 1]], "colour": "red"}, "unknown field 'colour'"),
    ({}, "mission has no items"),
])
def test_malformed_missions_name_the_field(data, fragment):
    with pytest.raises(MissionError) as exc:
        mission_from_dict(data, source="m.yaml")
    assert fragment in str(exc.value) and str(exc.value).startswith("m.yaml")


def test_malformed_yaml_names_the_line(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text("name: x\nwaypoints:\n  - [1, 2, 3\n")
    with pytest.raises(MissionError, match=r"broken.yaml:\d+: malformed YAML"):
        load_mission(f)
