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

import os
import sys
import threading

import numpy as np

from sitl import aot
from sitl.aot import _LAYOUT, _SCALARS, _WRITEABLE_ALIGNED, argkey, complete_args, kernel_by_id, kernel_id, type_key

__all__ = ["njit", "intrinsic", "aot_active", "fall_back_to_jit"]

_KERNELS: list = []  # every AotKernel and AotIntrinsic made in this process
_LOCK = threading.Lock()
_FALLEN_BACK = False
HELD_TUPLES = 8  # tuples whose keys a kernel remembers per argument position (one, of over HELD_BYTES)
HELD_BYTES = 1 << 20
ANSWERS = 4  # keys looked up that a kernel remembers the answers of


def _large(x: tuple) -> bool:
    """Whether the tuple's own arrays (not those of tuples inside it) hold more than HELD_BYTES: a record's
    buffers are one such tuple; the state and constants hold nested tuples of small arrays."""
    total = 0
    for v in x:
        if isinstance(v, np.ndarray):  # not getattr(v, "nbytes", 0): its AttributeError on each scalar, ~6 us a FlightParams
            total += v.nbytes
            if total > HELD_BYTES:
                return True
    return False


# What of an array its key reads (sitl.aot.type_key): the layout bits and the writeable and aligned flags.
_ARRAY_FLAGS = 3 | _WRITEABLE_ALIGNED
_ARRAY = object()  # heads an array's probe: no tuple argument holds it


def _key_like(x: tuple, like_key: tuple, _ndarray=np.ndarray, _scalars=_SCALARS, _layout=_LAYOUT,
              _wa=_WRITEABLE_ALIGNED) -> tuple:
    """type_key(x) for a tuple of the class ``like_key`` (another tuple's key) was taken from: ``like_key`` itself
    where every item of ``x`` keys as its part says (a scalar of that class, an array of that dtype, ndim, layout
    and flags, read now: an array's may have changed in place since, a nested tuple keyed alike), else a key with
    ``like_key``'s parts where they hold. As costly as type_key; what it buys is the parts' identity, which
    AotKernel._lookup compares first."""
    parts = like_key[2]
    if len(parts) != len(x):
        return type_key(x)
    out = None  # like_key's parts, made only once one differs
    for i, (v, k) in enumerate(zip(x, parts)):
        t = type(v)
        if t is _ndarray:
            n, d = v.flags.num, v.dtype
            if (type(k) is tuple and len(k) == 5 and (k[1] is d or (k[1] == d and hash(k[1]) == hash(d)))
                    and k[2] == v.ndim and k[3] == _layout[n & 3] and k[4] == n & _wa):
                continue
            kv = type_key(v)
        elif t in _scalars:
            kv = _scalars[t]
            if kv == k:
                continue
        elif isinstance(v, tuple):
            if type(k) is tuple and len(k) == 3 and k[0] == t.__module__ and k[1] == t.__qualname__:
                kv = _key_like(v, k)
                if kv is k:
                    continue
            else:
                kv = type_key(v)
        else:
            kv = type_key(v)
        if out is None:
            out = list(parts)
        out[i] = kv
    return like_key if out is None else (like_key[0], like_key[1], tuple(out))


def _probes(args: tuple):
    """What :func:`_same_types` compares a later call's arguments with, or None where an argument is of a kind
    it does not tell apart (those go by their keys): a tuple itself (its key is fixed while it lives, as
    AotKernel._argkey reads it), an array's dtype, ndim and flag bits, a scalar's class."""
    out = []
    for a in args:
        t = type(a)
        if t is np.ndarray:
            out.append((_ARRAY, a.dtype, a.ndim, a.flags.num & _ARRAY_FLAGS))
        elif isinstance(a, tuple):
            out.append(a)
        elif t in _SCALARS:
            out.append(t)
        else:
            return None
    return tuple(out)


def _same_types(args: tuple, probes: tuple, _ndarray=np.ndarray, _flags=_ARRAY_FLAGS) -> bool:
    """Whether ``args`` key as those ``probes`` were taken from do (a sufficient test, not a necessary one):
    the same tuples, arrays alike in what their keys read, scalars of the same classes. A dtype equal to the
    probe's but another object must hash alike too, as a dict would tell it apart."""
    if len(args) != len(probes):
        return False
    for a, p in zip(args, probes):
        if a is p:
            continue
        t = type(a)
        if t is _ndarray:
            if type(p) is not tuple or len(p) != 4 or p[0] is not _ARRAY:
                return False
            d, q = a.dtype, p[1]
            if (d is not q and (d != q or hash(d) != hash(q))) or a.ndim != p[2] or a.flags.num & _flags != p[3]:
                return False
        elif t is not p:  # a scalar of another class, or a tuple not the probe's
            return False
    return True


def _load_aot():
    if os.environ.get("SITL_JIT", "") not in ("", "0"):
        return None
    return aot.load()


_AOT = _load_aot()  # (extension module, {kernel id: [(argkey, symbol), ...]}) or None


def aot_active() -> bool:
    """Whether kernels run from the prebuilt extension (numba not needed so far)."""
    return _AOT is not None and not _FALLEN_BACK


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
        # per position: {id: (tuple, its key)} of the last HELD_TUPLES tuples passed there (a readiness check
        # switches a vehicle's constants between its nominal and perturbed ones and back, every experiment)
        self._held: list = [None] * max(self._nargs, 1)
        self._newest: list = [None] * len(self._held)  # per position: (the last new tuple's class, its key)
        self._answers: list = []  # (key, what the table gave for it) of the last ANSWERS keys looked up, newest first
        # (_probes of the last arguments the table had a function for, that function): a call with the same
        # tuples and alike arrays and scalars (most calls: a vehicle steps on with the same state and constants)
        # takes it without building its key (~6 us for run_steps's 12 arguments)
        self._fast = None

    def _argkey(self, args: tuple) -> tuple:
        """argkey(args), the key of a tuple argument reused while the same tuple comes back.

        The kernel's state and parameters travel as NamedTuples of ~150 arrays in all (130 us to
        key, per call); a tuple's items never change, and an array's dtype, ndim and layout only
        by assigning its .shape, .dtype or .strides, its writeable and aligned flags only by
        setflags, which nothing here does to an array once it is in a kernel's argument. A new tuple
        is keyed against the last one of its class passed there (:func:`_key_like`): its key is then
        that one's very object where they key alike, so that keys compare by identity (``_lookup``).
        """
        held = self._held
        if len(args) > len(held):
            return argkey(args)
        parts = []
        for i, a in enumerate(args):
            if isinstance(a, tuple):
                h = held[i]
                if h is None:
                    h = held[i] = {}
                got = h.get(id(a))
                if got is not None and got[0] is a:
                    parts.append(got[1])
                    continue
                like = self._newest[i]
                k = _key_like(a, like[1]) if like is not None and like[0] is type(a) else type_key(a)
                if h and _large(a):
                    h.clear()  # a large one (a flight record's buffers) is held alone, as the last
                elif len(h) >= HELD_TUPLES:
                    try:  # the oldest out (another thread may have taken it)
                        h.pop(next(iter(h)), None)
                    except (StopIteration, RuntimeError):
                        pass
                h[id(a)] = (a, k)  # the tuple itself is held, so its id names no other while it is here
                self._newest[i] = (type(a), k)
                parts.append(k)
            else:
                parts.append(type_key(a))
        return tuple(parts)

    def _lookup(self, args: tuple):
        """The prebuilt function for ``args``, or None: the table's, for a key found among the last answered.

        The table's keys hold unpickled dtypes, other objects than the arrays' own, so a lookup
        hashes and compares every array's dtype by value: ~20 us for run_steps's ~150 arrays, more
        than keying a call. A key whose parts are those of one of the last ANSWERS keys (its held tuples'
        keys, the same objects, :meth:`_argkey`) or equal to them with equal hashes, as a dict tells keys
        apart, takes that one's answer: a readiness check flies ~5 new constant tuples, each keyed alike.
        """
        fast = self._fast
        if fast is not None and _same_types(args, fast[0]):
            return fast[1]
        key = self._argkey(args)
        answers = self._answers
        for known in answers:
            if len(key) == len(known[0]):
                for p, q in zip(key, known[0]):
                    if p is not q and (p != q or hash(p) != hash(q)):
                        break
                else:
                    fn = known[1]
                    break
        else:
            fn = self._table.get(key)
            # this key's parts are the ones its held tuples' keys are; the oldest answer out
            self._answers = [(key, fn)] + answers[:ANSWERS - 1]
        self._remember(args, fn)
        return fn

    def _remember(self, args: tuple, fn) -> None:
        probes = _probes(args) if fn is not None else None
        self._fast = None if probes is None else (probes, fn)

    def __call__(self, *args, **kwargs):
        if not kwargs:
            if len(args) != self._nargs:
                args = complete_args(self.py_func, args)
            fn = self._lookup(args)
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
