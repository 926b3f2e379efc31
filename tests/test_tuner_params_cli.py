"""`tuner params --connect URL`: list by group with the vehicle's metadata, get, set, export and diff."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import CONFIGS, REPO, one_line_error
from mavlink_helpers import SitlProcess, require_simulation

TUNER = [sys.executable, "-m", "tuner"]


@pytest.fixture(scope="module")
def vehicle():
    require_simulation()
    proc = SitlProcess("--speedup", "max")
    proc.client().close()  # ready
    yield f"udpout:127.0.0.1:{proc.port}"
    proc.stop()


def params(url, *args):
    return subprocess.run(TUNER + ["params", "--connect", url, *args], cwd=REPO, capture_output=True, text=True,
                          timeout=60, env=dict(os.environ, PYTHONPATH=str(REPO)))


def test_list_groups_every_parameter_with_the_vehicles_metadata(vehicle):
    from sitl.params.table import PARAMS

    r = params(vehicle)  # list is the default action
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    groups = {d.group for d in PARAMS.values()}
    headings = [ln for ln in lines if ln and not ln.startswith(" ")][:-1]  # the last line is the count
    assert set(headings) == groups
    # each parameter under its group heading, with value, unit, range and description
    group_of = {}
    current = None
    for ln in lines:
        if ln and not ln.startswith(" "):
            current = ln
        elif ln.strip():
            group_of[ln[3:].split()[0]] = current
    assert set(group_of) == set(PARAMS)
    assert all(group_of[n] == d.group for n, d in PARAMS.items())
    row = next(ln for ln in lines if ln[3:].startswith("MC_ROLLRATE_P "))
    d = PARAMS["MC_ROLLRATE_P"]
    assert d.unit in row and d.description in row and f"[{d.min!r} .. {d.max!r}]" in row
    assert lines[-1].startswith(f"{len(PARAMS)} parameters in {len(groups)} groups")


def test_get_set_export_and_diff(vehicle, tmp_path):
    from sitl.params.store import read_params_file

    r = params(vehicle, "get", "MPC_XY_P")
    assert r.returncode == 0 and r.stdout.startswith("MPC_XY_P = ") and "Multicopter Position Control" in r.stdout
    old = float(r.stdout.split()[2])
    # set: echoed by the vehicle; a float32 value comes back as typed
    r = params(vehicle, "set", "MPC_XY_P=1.37")
    assert r.returncode == 0 and r.stdout.strip() == f"MPC_XY_P: {old!r} -> 1.37 1/s", r.stdout
    assert params(vehicle, "get", "MPC_XY_P").stdout.startswith("MPC_XY_P = 1.37 ")
    # refusals are one-line errors that name the parameter and the reason
    one_line_error(params(vehicle, "set", "MPC_XY_P=9"), "MPC_XY_P", "range")
    one_line_error(params(vehicle, "set", "MPC_NOPE=1"), "MPC_NOPE")
    one_line_error(params(vehicle, "set", "SIM_SEED=0.5"), "SIM_SEED", "integer")
    one_line_error(params(vehicle, "get", "MPC_NOPE"), "MPC_NOPE")
    # export: a QGroundControl file with every value the vehicle holds
    out = tmp_path / "vehicle.params"
    r = params(vehicle, "export", str(out))
    assert r.returncode == 0, r.stderr
    exported = read_params_file(out)
    assert exported["MPC_XY_P"] == 1.37 and len(exported) > 50
    # diff: nothing against its own export (exit 0); the ZN baseline's gains differ (exit 1)
    r = params(vehicle, "diff", str(out))
    assert r.returncode == 0 and "holds every value" in r.stdout
    zn = CONFIGS / "baselines" / "zn_paper_quad.params"
    r = params(vehicle, "diff", str(zn))
    assert r.returncode == 1
    zn_values = read_params_file(zn)
    listed = {ln.split()[0] for ln in r.stdout.splitlines()[1:]}
    assert listed == {k for k, v in zn_values.items() if float(str(np.float32(v))) != exported[k]}  # as float32
    assert "MPC_XY_P" in listed and "vehicle 1.37" in next(ln for ln in r.stdout.splitlines() if "MPC_XY_P" in ln)
    one_line_error(params(vehicle, "diff", str(tmp_path / "missing.params")), "not found")
