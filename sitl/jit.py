"""Compiled kernels, loaded without numba when they were compiled ahead of time.

Every kernel in sitl (and the tuner's) is declared with :func:`njit` from here, with
numba's own options. Two ways to run them, one source:

- JIT (numba): ``njit`` *is* ``numba.njit``; machine code comes from numba's on-disk
  cache (:mod:`sitl._numba_cache`). Importing numba and loading its registries costs
  about 1.3 s of CPU per process, before the first kernel runs.
- AOT: when :mod:`sitl.aot` has built the kernels for exactly these sources, this
  library and this CPU (``python -m sitl.aot build``, run by ``make``), ``njit`` returns
  an :class:`AotKernel` that calls the prebuilt extension module: numba is not imported
  at all. A call with argument types the build never saw (or with keywords) falls back
  to JIT: numba is imported then, and from that moment every kernel in the process is a
  numba dispatcher again, so callers and callees compile as they would in JIT mode.

``SITL_JIT=1`` forces JIT. Both ways give bit-identical results (``tests/test_aot.py``).
"""
from __future__ import annotations

import operator
import os
import sys
import threading

import numpy as np

from sitl import aot
from sitl.aot import _SCALARS, argkey, complete_args, kernel_by_id, kernel_id, type_key

__all__ = ["njit", "intrinsic", "aot_active", "fall_back_to_jit"]

_KERNELS: list = []  # every AotKernel and AotIntrinsic made in this process
_LOCK = threading.Lock()
_FALLEN_BACK = False


def _load_aot():
    if os.environ.get("SITL_JIT", "") not in ("", "0"):
        return None
    return aot.load()


_AOT = _load_aot()  # (extension module, {kernel id: [(argkey, symbol), ...]}) or None


def aot_active() -> bool:
    """Whether kernels run from the prebuilt extension (numba not needed so far)."""
    return _AOT is not None and not _FALLEN_BACK


# -- keys of nested tuples, reused -------------------------------------------------------------------
# A kernel argument rebuilt with one field changed (``fp._replace(...)``, as the readiness check does
# ~15 times per candidate) holds the same nested NamedTuples as before. Their keys are kept by identity
# with a reference to the tuple, so its id cannot be reused while the entry lives. A kept key is used only
# after re-reading what it depends on that can change in place: every array's dtype, ndim and flag bits
# (``setflags(write=False)``, or a new .shape) and every tuple's class (NamedTuples allow ``__class__``
# assignment). A tuple with any other kind of item (a NumPy record, ...) is keyed afresh each time.
_NESTED: dict = {}  # id(tuple) -> (tuple, key, its arrays, their (dtype, ndim, flags), its tuples, their classes)
_NESTED_MAX_ENTRIES = 512
_NESTED_MAX_BYTES = 32 << 20  # memory the entries' arrays may keep alive, all together
_NESTED_ENTRY_MAX_BYTES = 1 << 20  # a tuple holding more (a scratch work area) is keyed afresh each time
_nested_bytes = 0
_ARRAY_STATE = operator.attrgetter("dtype", "ndim", "flags.num")  # all of type_key's inputs for an array


def tuple_key(t: tuple) -> tuple:
    """``type_key(t)`` (same value), the keys of tuples nested in ``t`` reused while they are unchanged."""
    return _tuple_entry(t, False)[1]


def _tuple_entry(t: tuple, keep: bool) -> tuple:
    """(t, key, arrays, their states, tuples, their classes) of ``t`` and everything nested in it; the
    arrays are None where ``t`` holds an item whose key may change unseen (not kept then). ``keep``:
    remember it (nested tuples only: a top-level argument is held by the kernel's own ``_held``)."""
    global _nested_bytes
    e = _NESTED.get(id(t))
    if (e is not None and e[0] is t and list(map(type, e[4])) == e[5]
            and list(map(_ARRAY_STATE, e[2])) == e[3]):
        return e
    parts = []
    arrays: list | None = []
    tuples = [t]
    for x in t:
        tx = type(x)
        s = _SCALARS.get(tx)
        if s is not None:  # float, int, bool, None and their NumPy kinds: immutable
            parts.append(s)
        elif tx is np.ndarray:
            parts.append(type_key(x))
            if arrays is not None:
                arrays.append(x)
        elif isinstance(x, tuple):
            sub = _tuple_entry(x, True)
            parts.append(sub[1])
            if arrays is not None and sub[2] is not None:
                arrays.extend(sub[2])
                tuples.extend(sub[4])
            else:
                arrays = None
        else:
            parts.append(type_key(x))
            arrays = None
    tt = type(t)
    key = (tt.__module__, tt.__qualname__, tuple(parts))
    if arrays is None:
        return t, key, None, None, None, None
    e = (t, key, arrays, list(map(_ARRAY_STATE, arrays)), tuples, list(map(type, tuples)))
    if keep:
        size = sum(a.nbytes if not isinstance(a.base, np.ndarray) else a.base.nbytes for a in arrays)
        if size <= _NESTED_ENTRY_MAX_BYTES:
            if len(_NESTED) >= _NESTED_MAX_ENTRIES or _nested_bytes + size > _NESTED_MAX_BYTES:
                _NESTED.clear()
                _nested_bytes = 0
            _NESTED[id(t)] = e
            _nested_bytes += size
    return e


# -- AOT stand-ins -----------------------------------------------------------------------------------
class AotKernel:
    """A kernel called from the prebuilt extension; numba's dispatcher only if that cannot serve."""

    def __init__(self, py_func, options: dict):
        self.py_func = py_func
        self.options = options
        self.__name__ = py_func.__name__
        self.__qualname__ = py_func.__qualname__
        self.__module__ = py_func.__module__
        self.__doc__ = py_func.__doc__
        self.__wrapped__ = py_func
        self.dispatcher = None
        module, table = _AOT
        self._nargs = py_func.__code__.co_argcount
        self._table = {key: getattr(module, symbol) for key, symbol in table.get(kernel_id(py_func), ())}
        self._held: list = [None] * max(self._nargs, 1)  # per position: (the last tuple passed, its key)

    def _argkey(self, args: tuple) -> tuple:
        """argkey(args), the key of a tuple argument reused while the same tuple comes back.

        The kernel's state and parameters travel as NamedTuples of ~150 arrays in all (130 us to
        key, per call); a tuple's items never change, and an array's dtype, ndim and layout only
        by assigning its .shape, .dtype or .strides, which nothing here does. A tuple that is new
        (a NamedTuple rebuilt by ``_replace``) is keyed by :func:`tuple_key`, its nested tuples'
        keys reused.
        """
        held = self._held
        if len(args) > len(held):
            return argkey(args)
        parts = []
        for i, a in enumerate(args):
            if isinstance(a, tuple):
                h = held[i]
                if h is not None and h[0] is a:
                    parts.append(h[1])
                    continue
                k = tuple_key(a)
                held[i] = (a, k)
                parts.append(k)
            else:
                parts.append(type_key(a))
        return tuple(parts)

    def __call__(self, *args, **kwargs):
        if not kwargs:
            if len(args) != self._nargs:
                args = complete_args(self.py_func, args)
            fn = self._table.get(self._argkey(args))
            if fn is not None:
                return fn(*args)
        if self.dispatcher is None:
            fall_back_to_jit(f"{kernel_id(self.py_func)} called with {argkey(args)!r}")
        return self.dispatcher(*(_unwrap(a) for a in args), **kwargs)

    def __getattr__(self, name):  # numba's dispatcher API (signatures, inspect_types, ...) on demand
        if name.startswith("__") or name in ("dispatcher", "py_func", "options"):
            raise AttributeError(name)
        if self.dispatcher is None:
            fall_back_to_jit(f"{kernel_id(self.py_func)}.{name} asked for")
        return getattr(self.dispatcher, name)

    def __repr__(self) -> str:
        return f"<AotKernel {kernel_id(self.py_func)} ({len(self._table)} prebuilt)>"

    def __reduce__(self):  # by name, as a function pickles (the extension's functions do not pickle)
        return kernel_by_id, (kernel_id(self.py_func),)

    def _materialize(self, numba) -> None:
        self.dispatcher = numba.njit(**self.options)(self.py_func)


class AotIntrinsic:
    """A numba intrinsic; only ever used inside kernels, so only made once numba is loaded."""

    def __init__(self, func):
        self.py_func = func
        self.__name__ = func.__name__
        self.__module__ = func.__module__
        self.__qualname__ = func.__qualname__
        self.dispatcher = None

    def _materialize(self, numba) -> None:
        from numba.extending import intrinsic as numba_intrinsic

        self.dispatcher = numba_intrinsic(self.py_func)

    def __call__(self, *args, **kwargs):
        raise TypeError(f"{kernel_id(self.py_func)}: a numba intrinsic, callable only from a kernel")


def _unwrap(x):
    return x.dispatcher if isinstance(x, (AotKernel, AotIntrinsic)) and x.dispatcher is not None else x


def fall_back_to_jit(reason: str) -> None:
    """Make every kernel of this process a numba dispatcher (idempotent).

    Module globals that hold a stand-in are rebound to its dispatcher, so a kernel that
    numba compiles now finds its callees as numba objects, exactly as in JIT mode.
    """
    global _FALLEN_BACK
    with _LOCK:
        if _FALLEN_BACK:
            return
        import numba

        if os.environ.get("SITL_JIT_VERBOSE"):
            print(f"sitl.jit: falling back to numba ({reason})", file=sys.stderr)
        for k in _KERNELS:
            k._materialize(numba)
        stand_ins = {id(k): k.dispatcher for k in _KERNELS}
        for module in list(sys.modules.values()):
            d = getattr(module, "__dict__", None)
            if not isinstance(d, dict):
                continue
            for name, value in list(d.items()):
                if type(value) in (AotKernel, AotIntrinsic):
                    d[name] = stand_ins[id(value)]
        _FALLEN_BACK = True


def _options(args, kwargs):
    if args and callable(args[0]) and not kwargs and len(args) == 1:
        return args[0], {}
    if args:
        raise TypeError("sitl.jit.njit: options by keyword only")
    return None, kwargs


_RECORDING = False


def _numba():
    """numba, imported (and, for ``python -m sitl.aot build``, recording the Python-level calls)."""
    global _RECORDING
    import numba

    if not _RECORDING and os.environ.get(aot.RECORD_ENV):
        aot.start_recording(os.environ[aot.RECORD_ENV])
        _RECORDING = True
    return numba


def njit(*args, **options):
    """``numba.njit`` (same options); in AOT mode, the prebuilt kernel behind the same call."""
    func, options = _options(args, options)
    if _AOT is None or _FALLEN_BACK:
        numba = _numba()
        return numba.njit(func, **options) if func is not None else numba.njit(**options)

    def decorate(f):
        k = AotKernel(f, options)
        with _LOCK:
            if _FALLEN_BACK:
                import numba

                return numba.njit(**options)(f)
            _KERNELS.append(k)
        return k

    return decorate(func) if func is not None else decorate


def intrinsic(func):
    """``numba.extending.intrinsic``; in AOT mode a stand-in that becomes one if numba is ever loaded."""
    if _AOT is None or _FALLEN_BACK:
        from numba.extending import intrinsic as numba_intrinsic

        return numba_intrinsic(func)
    k = AotIntrinsic(func)
    with _LOCK:
        _KERNELS.append(k)
    return k
