"""The AOT dispatch's argument keys with nested tuples' keys reused (sitl.jit.tuple_key) are exactly
sitl.aot.type_key's: a rebuilt NamedTuple, or an array changed in place inside a kept one, is keyed as
numba would type it, never from a stale entry."""
from __future__ import annotations

import types
from typing import NamedTuple

import numpy as np
import pytest

from sitl import jit
from sitl.aot import argkey, type_key
from sitl.jit import tuple_key


class Gains(NamedTuple):
    p: np.ndarray
    i: np.ndarray
    limit: float


class OtherGains(NamedTuple):
    p: np.ndarray
    i: np.ndarray
    limit: float


class Params(NamedTuple):
    rate: Gains
    att: Gains
    delay_steps: int
    table: np.ndarray
    on: bool


def _params() -> Params:
    return Params(Gains(np.zeros(3), np.ones(3), 1.0), Gains(np.zeros(3), np.ones(3), 2.0), 2,
                  np.zeros((4, 5)), True)


def _same(t) -> tuple:
    k = tuple_key(t)
    assert k == type_key(t)
    return k


def test_the_same_content_rebuilt_gets_the_same_key_and_a_rebuilt_field_is_keyed_afresh():
    fp = _params()
    k = _same(fp)
    assert _same(fp) == k
    assert _same(_params()) == k  # new arrays of the same kinds
    assert _same(fp._replace(delay_steps=5)) == k  # the nested tuples' kept keys serve
    changed = [
        fp._replace(rate=fp.rate._replace(p=np.zeros(3, dtype=np.float32))),  # dtype
        fp._replace(rate=fp.rate._replace(i=np.ones((3, 1)))),  # ndim
        fp._replace(att=fp.att._replace(p=np.zeros(6)[::2])),  # layout: strided
        fp._replace(table=np.asfortranarray(np.zeros((4, 5)))),  # layout: Fortran
        fp._replace(rate=fp.rate._replace(p=np.zeros(3).view())),  # same kind: same key (control)
        fp._replace(att=OtherGains(*fp.att)),  # another NamedTuple class
        fp._replace(delay_steps=2.0),  # int -> float
    ]
    ro = np.zeros(3)
    ro.setflags(write=False)
    changed.append(fp._replace(rate=fp.rate._replace(p=ro)))  # read-only
    raw = np.zeros(3 * 8 + 1, dtype=np.uint8)[1:].view(np.float64)
    assert not raw.flags.aligned
    changed.append(fp._replace(att=fp.att._replace(i=raw)))  # unaligned
    keys = [_same(t) for t in changed]
    assert keys[4] == k
    assert all(kk != k for j, kk in enumerate(keys) if j != 4)
    assert len(set(keys)) == len(keys)


def test_an_array_changed_in_place_inside_a_kept_tuple_changes_the_key():
    fp = _params()
    k = _same(fp)
    fp.rate.p.setflags(write=False)
    k_ro = _same(fp._replace(delay_steps=3))
    assert k_ro != k
    fp.rate.p.setflags(write=True)
    assert _same(fp._replace(delay_steps=4)) == k
    fp.att.i.shape = (3, 1)  # ndim, in place
    k_nd = _same(fp._replace(delay_steps=5))
    assert k_nd != k
    fp.att.i.shape = (3,)
    fp.att.i.dtype = np.int64  # dtype, in place (same item size)
    k_dt = _same(fp._replace(delay_steps=6))
    assert k_dt != k and k_dt != k_nd
    fp.att.i.dtype = np.float64
    assert _same(fp._replace(delay_steps=7)) == k
    fp.rate.__class__ = OtherGains  # a nested tuple's class, in place
    assert _same(fp._replace(delay_steps=8)) != k


def test_a_tuple_with_an_item_that_may_change_unseen_is_keyed_afresh():
    rec = np.zeros((), dtype=[("time_s", "f8"), ("crash", "i8")])[()]
    outer = (Gains(np.zeros(3), np.ones(3), 1.0), rec)
    k = _same((outer, 1))
    assert _same((outer, 1)) == k
    assert id(outer) not in jit._NESTED
    assert _same(((Gains(np.zeros(3), np.ones(3), 1.0), np.float32(1.0)), 1)) != k


def test_kept_entries_stay_bounded(monkeypatch):
    monkeypatch.setattr(jit, "_NESTED", {})
    monkeypatch.setattr(jit, "_nested_bytes", 0)
    for i in range(3 * jit._NESTED_MAX_ENTRIES):
        _same(((np.zeros(2), float(i)), i))
    assert 0 < len(jit._NESTED) <= jit._NESTED_MAX_ENTRIES
    big = (np.zeros(jit._NESTED_ENTRY_MAX_BYTES // 8 + 1), 1.0)
    _same((big, 1))
    assert id(big) not in jit._NESTED
    view = (np.zeros(jit._NESTED_ENTRY_MAX_BYTES // 8 + 1)[:2], 1.0)  # a small view keeps its base alive
    _same((view, 1))
    assert id(view) not in jit._NESTED
    assert jit._nested_bytes <= jit._NESTED_MAX_BYTES


def test_random_rebuilds_and_in_place_changes_always_key_as_type_key():
    rng = np.random.default_rng(3)
    pool = [_params() for _ in range(3)]
    for _ in range(400):
        j = int(rng.integers(len(pool)))
        fp = pool[j]
        op = int(rng.integers(6))
        if op == 0:
            fp = fp._replace(delay_steps=int(rng.integers(5)))
        elif op == 1:
            g = fp.rate if rng.random() < 0.5 else fp.att
            g = g._replace(p=np.zeros(3, dtype=np.float32 if rng.random() < 0.5 else np.float64))
            fp = fp._replace(rate=g) if rng.random() < 0.5 else fp._replace(att=g)
        elif op == 2:
            a = (fp.rate.p, fp.att.i, fp.table)[int(rng.integers(3))]
            a.setflags(write=not a.flags.writeable)
        elif op == 3:
            fp = fp._replace(table=np.zeros((4, 5), order="F" if rng.random() < 0.5 else "C"))
        elif op == 4:
            pool[int(rng.integers(len(pool)))] = fp  # share nested tuples across the pool
        else:
            fp = fp._replace(att=fp.rate, rate=fp.att)
        pool[j] = fp
        for t in pool:
            _same(t)


@pytest.fixture
def kernel(monkeypatch):
    """An AotKernel over an empty prebuilt table (no build needed: only its keying is exercised)."""
    monkeypatch.setattr(jit, "_AOT", (types.SimpleNamespace(), {}))

    def run(state, fp, n):
        return n

    return jit.AotKernel(run, {})


def test_the_kernels_keys_of_a_real_vehicles_rebuilt_arguments_are_argkeys(kernel):
    from sitl.sim.simulation import Simulation

    sim = Simulation(vehicle="x500", seed=0, wind=True)
    state, fp = sim.state, sim.fp
    calls = [(state, fp, 1), (state, fp, 2),
             (state, fp._replace(loop_delay_steps=fp.loop_delay_steps + 1), 3),  # as tuner/verify/quick.py
             (state, fp._replace(motor=fp.motor._replace(tau_up_s=0.05)), 4),
             (state, fp._replace(imu=fp.imu._replace(gyro_noise_rad_s=2.0 * fp.imu.gyro_noise_rad_s)), 5),
             (state, fp._replace(att=fp.att._replace(p=np.zeros(3))), 6)]  # as tuner/verify/flights.py
    ro = fp._replace(rate=fp.rate._replace(p=fp.rate.p.copy()))
    ro.rate.p.setflags(write=False)
    calls.append((state, ro, 7))
    keys = [kernel._argkey(args) for args in calls]
    assert keys == [argkey(args) for args in calls]
    assert keys[-1] != keys[0]
    assert len(set(keys)) == 2
