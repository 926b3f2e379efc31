"""The AOT dispatch's argument keys (sitl.aot.type_key, sitl.jit.AotKernel._argkey) are what numba's
typeof tells apart, whatever the keying's shortcuts: a rebuilt NamedTuple is keyed afresh, the same
content rebuilt gets the same key, and a changed array dtype, ndim, layout, writeable or aligned flag,
or a changed tuple class, gets another."""
from __future__ import annotations

import types
from typing import NamedTuple

import numpy as np
import pytest

from sitl import jit
from sitl.aot import argkey, type_key

_SCALARS = {float: "f8", int: "i8", bool: "b1", type(None): "none", np.float64: "f8", np.int64: "i8", np.bool_: "b1"}


def _reference_key(x):
    """type_key as first written: the plain definition the fast one must equal."""
    t = type(x)
    if t in _SCALARS:
        return _SCALARS[t]
    if t is np.ndarray:
        f = x.flags
        layout = "C" if f.c_contiguous else "F" if f.f_contiguous else "A"
        return ("a", x.dtype, x.ndim, layout, (0x400 if f.writeable else 0) | (0x100 if f.aligned else 0))
    if isinstance(x, tuple):
        return (t.__module__, t.__qualname__, tuple(_reference_key(e) for e in x))
    return ("?", t.__module__, t.__qualname__, getattr(x, "dtype", None))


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


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _unaligned(n: int) -> np.ndarray:
    a = np.zeros(n * 8 + 1, dtype=np.uint8)[1:].view(np.float64)
    assert not a.flags.aligned
    return a


_ITEMS = [1.0, 2, True, None, np.float64(1.0), np.int64(2), np.bool_(False), np.float32(1.0), np.int32(1),
          np.zeros(3), np.zeros((2, 3)), np.zeros((2, 3), order="F"), np.zeros((4, 6))[::2, ::3], np.zeros((1, 1)),
          np.zeros(0), np.zeros((), dtype=[("t", "f8")]), np.zeros((), dtype=[("t", "f8")])[()],
          np.zeros(3, dtype=np.int64), np.zeros(3, dtype=np.float32), _read_only(np.zeros(3)), _unaligned(3),
          (), (1.0,), ((1.0, np.zeros(2)), 3), _params(), "text"]


def test_type_key_is_the_plain_definition_on_every_kind_of_item():
    from sitl.sim.simulation import Simulation

    sim = Simulation(vehicle="x500", seed=0, wind=True)
    args = sim._kernel_args(10)
    for x in list(_ITEMS) + list(args):
        assert type_key(x) == _reference_key(x), x
    assert argkey(tuple(_ITEMS)) == tuple(_reference_key(x) for x in _ITEMS)


@pytest.fixture
def kernel(monkeypatch):
    """An AotKernel over an empty prebuilt table (no build needed: only its keying is exercised)."""
    monkeypatch.setattr(jit, "_AOT", (types.SimpleNamespace(), {}))

    def run(fp, n):
        return n

    return jit.AotKernel(run, {})


def test_a_rebuilt_namedtuple_is_keyed_afresh_and_the_same_content_alike(kernel):
    fp = _params()
    k = kernel._argkey((fp, 1))
    assert k == argkey((fp, 1))
    assert kernel._argkey((fp, 2)) == k  # the held tuple again
    assert kernel._argkey((_params(), 3)) == k  # new arrays of the same kinds
    assert kernel._argkey((fp._replace(delay_steps=5), 4)) == k
    assert kernel._argkey((fp._replace(rate=fp.rate._replace(p=np.zeros(3).view())), 5)) == k  # a view: alike
    changed = [
        fp._replace(rate=fp.rate._replace(p=np.zeros(3, dtype=np.float32))),  # dtype
        fp._replace(rate=fp.rate._replace(i=np.ones((3, 1)))),  # ndim
        fp._replace(att=fp.att._replace(p=np.zeros(6)[::2])),  # layout: strided
        fp._replace(table=np.asfortranarray(np.zeros((4, 5)))),  # layout: Fortran
        fp._replace(rate=fp.rate._replace(p=_read_only(np.zeros(3)))),  # writeable
        fp._replace(att=fp.att._replace(i=_unaligned(3))),  # aligned
        fp._replace(att=OtherGains(*fp.att)),  # another NamedTuple class
        fp._replace(delay_steps=2.0),  # int -> float
    ]
    keys = []
    for t in changed:
        keys.append(kernel._argkey((t, 1)))
        assert keys[-1] == argkey((t, 1)) != k
        assert kernel._argkey((fp, 1)) == k  # and back
    assert len(set(keys)) == len(keys)


def test_a_rebuilt_tuple_sees_an_array_changed_in_place(kernel):
    fp = _params()
    k = kernel._argkey((fp, 1))
    fp.rate.p.setflags(write=False)
    ro = fp._replace(delay_steps=3)
    assert kernel._argkey((ro, 1)) == argkey((ro, 1)) != k
    fp.rate.p.setflags(write=True)
    fp.att.i.shape = (3, 1)
    nd = fp._replace(delay_steps=4)
    assert kernel._argkey((nd, 1)) == argkey((nd, 1)) != k


def test_the_kernels_keys_of_a_real_vehicles_rebuilt_arguments_are_argkeys(monkeypatch):
    from sitl.sim.simulation import Simulation

    monkeypatch.setattr(jit, "_AOT", (types.SimpleNamespace(), {}))

    def run(state, fp, bp, n):
        return n

    kernel = jit.AotKernel(run, {})
    sim = Simulation(vehicle="x500", seed=0, wind=True)
    state, fp, bp = sim.state, sim.fp, sim.bp
    calls = [(state, fp, bp, 1), (state, fp, bp, 2),
             (state._replace(excitation=np.zeros((5, 6))), fp, bp, 3),  # as Simulation.set_excitation
             (state, fp._replace(loop_delay_steps=fp.loop_delay_steps + 1), bp, 4),  # as tuner/verify/quick.py
             (state, fp._replace(motor=fp.motor._replace(tau_up_s=0.05)), bp, 5),
             (state, fp._replace(imu=fp.imu._replace(gyro_noise_rad_s=2.0 * fp.imu.gyro_noise_rad_s)), bp, 6),
             (state, fp._replace(att=fp.att._replace(p=np.zeros(3))),  # as tuner/verify/flights.py
              bp._replace(inertia_kg_m2=bp.inertia_kg_m2 * 2), 7)]
    ro = fp._replace(rate=fp.rate._replace(p=_read_only(fp.rate.p.copy())))
    calls.append((state, ro, bp, 8))
    keys = [kernel._argkey(args) for args in calls]
    assert keys == [argkey(args) for args in calls]
    assert len(set(keys[:-1])) == 1 and keys[-1] != keys[0]


class _Box:
    """An item type_key knows nothing of: keyed by its class and its .dtype, which may be None."""

    def __init__(self, dtype):
        self.dtype = dtype


def test_a_lookup_gives_the_tables_answer_for_every_key_whatever_came_before(monkeypatch):
    def run(fp, box, n):
        return n

    fp = _params()
    box = _Box(np.dtype(np.float64))
    ro = fp._replace(rate=fp.rate._replace(p=_read_only(np.zeros(3))))
    a, b = object(), object()
    table = {jit.kernel_id(run): [(argkey((fp, box, 1)), "a"), (argkey((ro, box, 1)), "b")]}
    monkeypatch.setattr(jit, "_AOT", (types.SimpleNamespace(a=a, b=b), table))
    kernel = jit.AotKernel(run, {})
    none = _Box(None)  # its key equals the float64 one's (numpy: dtype("f8") == None), its hash does not
    assert argkey((fp, none, 1)) == argkey((fp, box, 1)) and hash(argkey((fp, none, 1))) != hash(argkey((fp, box, 1)))
    calls = [(fp, box, 1), (fp, box, 2), (fp._replace(delay_steps=3), box, 3), (_params(), _Box(np.dtype("f8")), 4),
             (ro, box, 5), (ro, box, 6), (fp, box, 7), (fp, none, 8), (fp, box, 9),
             (fp._replace(table=np.zeros((4, 5), dtype=np.float32)), box, 10), (fp, box, 11), (fp, box, 1.0)]
    got = [kernel._lookup(args) for args in calls]
    assert got == [kernel._table.get(argkey(args)) for args in calls]
    assert got == [a, a, a, a, b, b, a, None, a, None, a, None]


def test_a_key_found_as_the_last_one_does_not_search_the_table_again(monkeypatch):
    class CountingTable(dict):
        gets = 0

        def get(self, key, default=None):
            CountingTable.gets += 1
            return super().get(key, default)

    def run(fp, n):
        return n

    fp = _params()
    monkeypatch.setattr(jit, "_AOT", (types.SimpleNamespace(a=run), {jit.kernel_id(run): [(argkey((fp, 1)), "a")]}))
    kernel = jit.AotKernel(run, {})
    kernel._table = CountingTable(kernel._table)
    for n in range(5):
        assert kernel._lookup((fp, n)) is run
    assert kernel._lookup((fp._replace(delay_steps=7), 5)) is run  # rebuilt, the same key
    assert CountingTable.gets == 1
    assert kernel._lookup((fp, 1.5)) is None
    assert CountingTable.gets == 2


def test_constants_switched_back_and_forth_are_keyed_once_each_and_a_large_tuple_is_held_alone(kernel, monkeypatch):
    """A readiness check switches a vehicle's constants between its nominal and perturbed ones and back: each
    tuple is keyed once (then found again by identity), keys always argkey's; a tuple of more than HELD_BYTES
    (a record's buffers) is held alone, so old records are not kept alive by the dispatch."""
    from sitl import aot as A

    calls = []
    type_key, key_like = A.type_key, jit._key_like
    nominal, perturbed = _params(), _params()._replace(delay_steps=2)

    def counted(x):
        if x is nominal or x is perturbed:
            calls.append(1)
        return type_key(x)

    def counted_like(x, like_key):  # a new tuple keyed against the last one of its class
        if x is nominal or x is perturbed:
            calls.append(1)
        return key_like(x, like_key)

    monkeypatch.setattr(jit, "type_key", counted)
    monkeypatch.setattr(jit, "_key_like", counted_like)
    for t in (nominal, perturbed):
        kernel._argkey((t, 1))
    n = len(calls)
    for _ in range(3):
        for t in (nominal, perturbed):
            assert kernel._argkey((t, 1)) == argkey((t, 1))
    assert len(calls) == n == 2  # both found again: keyed once each
    big = (np.zeros(jit.HELD_BYTES // 8 + 1),)
    kernel._argkey((big, 1))
    assert list(kernel._held[0].values())[0][0] is big and len(kernel._held[0]) == 1
    big2 = (np.zeros(jit.HELD_BYTES // 8 + 1),)
    kernel._argkey((big2, 1))
    assert len(kernel._held[0]) == 1 and list(kernel._held[0].values())[0][0] is big2
