"""Kernels compiled ahead of time (sitl.aot) give numba's JIT results bit for bit, load without numba,
and hand over to numba whenever a call is one the build did not see."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sitl import aot
from sitl.aot import argkey

REPO = Path(__file__).resolve().parents[1]

needs_build = pytest.mark.skipif(aot.load() is None, reason="the AOT kernels are not built for these sources "
                                 "(make runs python -m sitl.aot build)")

_FLIGHT = """
import hashlib, json, sys
import numpy as np
from sitl.sim.api import simulate
import sitl.jit
rec = simulate("configs/missions/composite_train.yaml", seed=5, acoustics="source")
h = hashlib.sha256()
for k in sorted(rec.arrays):
    h.update(k.encode()); h.update(np.ascontiguousarray(rec.arrays[k]).tobytes())
{extra}
print(json.dumps({{"hash": h.hexdigest(), "rows": len(rec), "aot": sitl.jit.aot_active(),
                  "numba": "numba" in sys.modules, "scipy": "scipy" in sys.modules{fields}}}))
"""


def _run(script: str, jit: bool) -> dict:
    env = dict(os.environ)
    env.pop("SITL_JIT", None)
    if jit:
        env["SITL_JIT"] = "1"
    out = subprocess.run([sys.executable, "-c", script], cwd=REPO, env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@needs_build
def test_aot_flight_is_bit_identical_to_numbas_and_never_imports_numba():
    aot_run = _run(_FLIGHT.format(extra="", fields=""), jit=False)
    jit_run = _run(_FLIGHT.format(extra="", fields=""), jit=True)
    assert aot_run["aot"] and not aot_run["numba"] and not aot_run["scipy"]
    assert not jit_run["aot"] and jit_run["numba"]
    assert aot_run["rows"] == jit_run["rows"] > 10_000
    assert aot_run["hash"] == jit_run["hash"]


@needs_build
def test_a_call_the_build_never_saw_falls_back_to_numba_with_the_same_results():
    # A float32 scalar: numba types it float32, which no recorded call had.
    extra = ("from sitl.units import rpm_to_rad_s\n"
             "r32 = float(rpm_to_rad_s(np.float32(1000.0)))\n"
             "after = sitl.jit.aot_active()\n"
             "rec2 = simulate('configs/missions/composite_train.yaml', seed=5, acoustics='source')\n"
             "h2 = hashlib.sha256()\n"
             "for k in sorted(rec2.arrays):\n"
             "    h2.update(k.encode()); h2.update(np.ascontiguousarray(rec2.arrays[k]).tobytes())\n")
    fields = ', "r32": r32, "after": after, "hash2": h2.hexdigest()'
    run = _run(_FLIGHT.format(extra=extra, fields=fields), jit=False)
    jit_run = _run(_FLIGHT.format(extra=extra, fields=fields), jit=True)
    assert run["numba"] and not run["after"]  # numba took over ...
    assert run["r32"] == jit_run["r32"] == pytest.approx(1000.0 * 2 * np.pi / 60, rel=1e-6)
    assert run["hash"] == run["hash2"] == jit_run["hash2"]  # ... and flights still match, bit for bit


@needs_build
def test_vehicle_boots_and_flies_without_numba_or_scipy():
    script = """
import json, sys
from sitl.mavlink import server
from sitl.mavlink.boot import ServerConfig
from sitl.protocol import fast_frames
sim = server._load_simulation(ServerConfig(speedup=None))
fast_frames.load()
sim.step(2000)
print(json.dumps({"numba": "numba" in sys.modules, "scipy": "scipy" in sys.modules, "t": sim.time_s}))
"""
    run = _run(script, jit=False)
    assert not run["numba"] and not run["scipy"] and run["t"] > 1.0


@needs_build
def test_a_vehicle_switched_to_loiter_keeps_its_prebuilt_kernels():
    """GIVEN a vehicle on the prebuilt kernels WHEN the commander switches it to LOITER (a tuner evaluation that ends
    airborne: hold_if_airborne) THEN it holds where it is and numba is never imported: the hold was a kernel
    called from Python with argument types no prebuilt entry point has, and the process fell back to the JIT
    (10-20 s of compiling while its MAVLink peers waited: a demo evaluation's record fetch stalled and failed)."""
    script = """
import json, sys
import numpy as np
from sitl.control import commander, nav_state
from sitl.sim.simulation import Simulation
sim = Simulation()
sim.step(10)
commander.write_mode(sim.state.nav, np.array([1.0, 2.0, -3.0]), nav_state.MODE_LOITER)
sim.step(10)
n = sim.state.nav
print(json.dumps({"numba": "numba" in sys.modules, "hold": [float(n.hold_n), float(n.hold_e), float(n.hold_d)]}))
"""
    run = _run(script, jit=False)
    assert not run["numba"] and run["hold"] == [1.0, 2.0, -3.0]


def test_argument_keys_tell_apart_what_numba_types_apart():
    a = np.zeros((3, 4))
    assert argkey((a,)) == argkey((np.ones((3, 4)),))
    assert argkey((1.0, 2, True)) == argkey((np.float64(1.0), np.int64(2), np.bool_(True)))
    ro = a.copy()
    ro.flags.writeable = False
    different = [a.astype(np.float32), a.T, a[:, ::2], ro, a.ravel(), np.float32(1.0), (a, a)]
    keys = {argkey((x,)) for x in different} | {argkey((a,))}
    assert len(keys) == len(different) + 1


def test_the_build_key_follows_the_sources(tmp_path, monkeypatch):
    src = tmp_path / "kernel.py"
    src.write_text("x = 1\n")
    monkeypatch.setattr(aot, "_sources", lambda: [("kernel.py", src.read_bytes())])
    k1 = aot.build_key()
    src.write_text("x = 2\n")
    assert aot.build_key() != k1


def test_no_build_for_these_sources_means_numbas_jit(tmp_path):
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path))
    env.pop("SITL_JIT", None)
    out = subprocess.run([sys.executable, "-c", "import sitl.jit; print(sitl.jit.aot_active())"], cwd=REPO,
                         env=env, capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "False"


@needs_build
def test_a_tuple_passed_again_reuses_its_key_and_a_new_one_is_keyed_afresh():
    from sitl.jit import AotKernel

    def kernel(state, n):
        return n

    k = AotKernel(kernel, {})
    t64 = (np.zeros(3), np.zeros((2, 2)), 1.0)
    t32 = (np.zeros(3, dtype=np.float32), np.zeros((2, 2)), 1.0)
    for _ in range(2):
        assert k._argkey((t64, 2)) == argkey((t64, 2))
    assert k._argkey((t32, 2)) == argkey((t32, 2)) != argkey((t64, 2))
    assert k._argkey((t64, 2.0)) == argkey((t64, 2.0)) != argkey((t64, 2))


@needs_build
def test_a_new_tuple_alike_the_last_one_there_takes_its_key_object():
    from typing import NamedTuple

    from sitl.jit import AotKernel

    class Inner(NamedTuple):
        a: np.ndarray
        s: float

    class Outer(NamedTuple):
        x: np.ndarray
        inner: Inner
        n: int

    def kernel(state, n):
        return n

    k = AotKernel(kernel, {})
    t = Outer(np.zeros(3), Inner(np.zeros((2, 2)), 1.0), 1)
    first = k._argkey((t, 2))[0]
    alike = [Outer(np.ones(3), Inner(np.ones((2, 2)), 2.5), 7), t._replace(inner=t.inner._replace(s=3.0))]
    for other in alike:
        assert k._argkey((other, 2))[0] is first
    ro = np.zeros((2, 2))
    ro.flags.writeable = False
    different = [t._replace(x=np.zeros(3, dtype=np.float32)), t._replace(inner=Inner(ro, 1.0)),
                 t._replace(n=1.0), t._replace(inner=Inner(np.zeros((2, 2)), 1))]
    for other in different:
        key = k._argkey((other, 2))
        assert key == argkey((other, 2)) and key[0] != first
    assert k._argkey((alike[0], 2))[0] == first


def test_a_build_keeps_the_three_newest_other_builds(tmp_path, monkeypatch):
    import os

    from sitl import aot

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    root = tmp_path / "sitl-numba"
    for i in range(6):
        d = root / f"aot-old{i}"
        d.mkdir(parents=True)
        os.utime(d, (1000.0 + i, 1000.0 + i))
    new = root / "aot-new"
    new.mkdir()
    aot.prune_builds(new)
    assert sorted(p.name for p in root.iterdir()) == ["aot-new", "aot-old3", "aot-old4", "aot-old5"]
