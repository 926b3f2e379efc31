"""`sitl bemt` through the real entry point (subprocess): JSON output and one-line errors."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import one_line_error

REPO = Path(__file__).resolve().parents[1]


def _sitl(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "sitl", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout)


def test_bemt_json_one_object_per_point():
    # GIVEN two speeds and two axial velocities WHEN asked for JSON
    proc = _sitl("bemt", "--rpm", "1500,3000", "--v", "0,4", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    # THEN one object per (rpm, v) pair, with every output, in rpm-major order
    assert [(r["rpm"], r["v"]) for r in rows] == [(1500, 0), (1500, 4), (3000, 0), (3000, 4)]
    keys = {"rpm", "v", "thrust_N", "torque_Nm", "power_W", "CT", "CQ", "CP"}
    assert all(set(r) == keys for r in rows)
    hover = rows[2]
    assert hover["thrust_N"] > rows[3]["thrust_N"] > 0
    n, d = 50.0, 0.6
    assert hover["CT"] == pytest.approx(hover["thrust_N"] / (1.225 * n**2 * d**4))
    assert hover["CQ"] == pytest.approx(hover["torque_Nm"] / (1.225 * n**2 * d**5))
    assert hover["CP"] == pytest.approx(hover["power_W"] / (1.225 * n**3 * d**5))


def test_surrogate_and_custom_geometry(tmp_path):
    geom = tmp_path / "blade.csv"
    geom.write_text("r_over_R,c_over_R,twist_deg,airfoil\n0.2,0.15,18,e63\n0.6,0.15,10,e63\n1.0,0.05,6,e63\n")
    bemt = _sitl("bemt", "--rpm", "2500", "--json")
    sur = _sitl("bemt", "--rpm", "2500", "--surrogate", "--json")
    custom = _sitl("bemt", "--geometry", str(geom), "--diameter", "0.3", "--blades", "3", "--hub", "0.02",
                   "--rpm", "5000", "--json")
    for proc in (bemt, sur, custom):
        assert proc.returncode == 0, proc.stderr
    t_bemt, t_sur = json.loads(bemt.stdout)[0]["thrust_N"], json.loads(sur.stdout)[0]["thrust_N"]
    assert t_sur == pytest.approx(t_bemt, rel=0.03)
    assert json.loads(custom.stdout)[0]["thrust_N"] > 0


def test_elastic_twist_option_raises_thrust_of_the_same_blade():
    rigid = _sitl("bemt", "--rpm", "3000", "--json")
    flex = _sitl("bemt", "--rpm", "3000", "--elastic-twist", "0.1", "--json")
    assert rigid.returncode == 0 and flex.returncode == 0, flex.stderr
    assert json.loads(flex.stdout)[0]["thrust_N"] > 1.05 * json.loads(rigid.stdout)[0]["thrust_N"]


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--rpm", "1000,abc"], "--rpm: not a number: 'abc'"),
        (["--rpm", "1000", "--v", "nan"], "--v: value must be finite"),
        (["--rpm", "1000", "--diameter", "-0.5"], "--diameter: must be > 0"),
        (["--rpm", "-5"], "--rpm: value must be >= 0"),
        (["--rpm", "1000", "--geometry", "/nonexistent/blade.csv", "--diameter", "0.3"],
         "/nonexistent/blade.csv: geometry file not found"),
        (["--rpm", "1000", "--elastic-twist", "nan"], "--elastic-twist: value must be finite"),
        (["--rpm", "1000", "--elastic-twist", "50"], "elastic twist: must be finite, within +-10 deg/N"),
        (["--rpm", "1000", "--surrogate", "--elastic-twist", "0.5"], "drop --elastic-twist"),
    ],
)
def test_bad_input_is_one_error_line_and_exit_2(args, fragment):
    proc = _sitl("bemt", *args, "--json")
    one_line_error(proc, fragment, program="sitl")
    assert proc.stdout == ""


def test_missing_column_names_the_file_and_column(tmp_path):
    geom = tmp_path / "nochord.csv"
    geom.write_text("r_over_R,twist_deg\n0.2,10\n0.9,5\n")
    proc = _sitl("bemt", "--geometry", str(geom), "--diameter", "0.3", "--rpm", "1000")
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"sitl: error: {geom}: missing column 'c_over_R' (columns: r_over_R, twist_deg)"
