"""Kernels compiled ahead of time: one extension module, loaded without numba.

``python -m sitl.aot build`` (``make`` runs it) records which kernels Python calls, with
which argument types, while real commands run under numba's JIT (a ``tuner fly`` over
MAVLink, which runs the vehicle and the tuner, a local one, flights with ground maps, a
``tuner verify``), then compiles exactly those entry points, each calling the same numba
function with the same options, into one extension module with ``numba.pycc``. :mod:`sitl.jit`
loads it at import when it was built from the current sources.

Why: importing numba and loading its registries and cached machine code costs ~1.3 s of
CPU in every process; the prebuilt module loads in under a millisecond. That is most
of a vehicle's start-up and of ``tuner fly``'s (issue 10: 1 s including start-up).

The module is keyed by the kernel sources, the Python/NumPy/numba versions and this
CPU's features (it is built for the host CPU, like numba's JIT): any change, and the
kernels run under the JIT again until the next build. It lives beside numba's cache
(``$XDG_CACHE_HOME/sitl-numba/aot-<key>/``), never in the repository.

Usage: python -m sitl.aot build [--force] [--optional] | status
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import pickle
import sys
import sysconfig
from pathlib import Path

import numpy as np

from sitl._numba_cache import cache_root, sources

ROOT = Path(__file__).resolve().parent
REPO = ROOT.parent
MODULE_NAME = "sitl_kernels"
RECORD_ENV = "SITL_AOT_RECORD"


def kernel_id(py_func) -> str:
    return f"{py_func.__module__}:{py_func.__qualname__}"


def complete_args(py_func, args: tuple) -> tuple:
    """``args`` with ``py_func``'s trailing defaults filled in for the ones left out."""
    defaults = py_func.__defaults__ or ()
    missing = py_func.__code__.co_argcount - len(args)
    return args + defaults[len(defaults) - missing:] if 0 < missing <= len(defaults) else args


def kernel_by_id(kid: str):
    """The module attribute ``kernel_id`` named (what that module's ``njit`` made of the function)."""
    module, qualname = kid.split(":")
    obj = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


# -- argument keys: what numba's typeof would tell apart, computed without numba ------------------------
# numba types NumPy's float64/int64/bool_ scalars as it types Python's float/int/bool
_SCALARS = {float: "f8", int: "i8", bool: "b1", type(None): "none",
            np.float64: "f8", np.int64: "i8", np.bool_: "b1"}


_LAYOUT = ("A", "C", "F", "C")  # by the C_CONTIGUOUS (1) and F_CONTIGUOUS (2) bits, as numba names layouts
_WRITEABLE_ALIGNED = 0x400 | 0x100  # NPY_ARRAY_WRITEABLE | NPY_ARRAY_ALIGNED


def type_key(x, _ndarray=np.ndarray, _scalar=_SCALARS.get, _tuple=tuple, _layout=_LAYOUT, _wa=_WRITEABLE_ALIGNED):
    """What numba's typeof(x) tells apart (dtype, ndim, layout, writeable, aligned; tuple classes by name).

    Called for each of the ~150 arrays and scalars of a rebuilt state or parameter tuple (sitl.jit keys
    every kernel call): names bound as defaults, arrays tested first and tuples mapped, ~25 % less time.
    """
    t = type(x)
    if t is _ndarray:
        n = x.flags.num  # one read of NumPy's flag bits instead of a flags object and four lookups
        return ("a", x.dtype, x.ndim, _layout[n & 3], n & _wa)
    s = _scalar(t)
    if s is not None:
        return s
    if isinstance(x, _tuple):
        return (t.__module__, t.__qualname__, _tuple(map(type_key, x)))
    return ("?", t.__module__, t.__qualname__, getattr(x, "dtype", None))


def argkey(args: tuple) -> tuple:
    """A hashable key that differs wherever numba would type ``args`` differently."""
    return tuple(map(type_key, args))


def _sources() -> list[tuple[str, bytes]]:
    """Every file whose text can end up in a kernel's machine code (kernels and the constants they read),
    as (path relative to the repository, bytes)."""
    return [(f"sitl/{rel}", text) for rel, text in sources() if rel.rpartition("/")[2] != "cli.py"]


def _cpu_features() -> bytes:
    try:
        with open("/proc/cpuinfo", "rb") as f:
            for line in f:
                if line.startswith((b"flags", b"Features")):
                    return line
    except OSError:
        pass
    import platform

    return platform.processor().encode()


def numba_stamp() -> bytes:
    """numba's version file, read without importing numba (that costs ~0.5 s)."""
    spec = importlib.util.find_spec("numba")
    version = Path(spec.origin).with_name("_version.py") if spec and spec.origin else None
    return version.read_bytes() if version and version.is_file() else b"no numba"


def build_key() -> str:
    """What the extension module was compiled from: kernel sources, versions, the CPU's features."""
    h = hashlib.sha1()
    for rel, text in _sources():
        h.update(rel.encode())
        h.update(text)
    h.update(numba_stamp())
    h.update(f"{sys.version}|{np.__version__}|{sysconfig.get_config_var('EXT_SUFFIX')}".encode())
    h.update(_cpu_features())
    return h.hexdigest()[:16]


def artifact_dir(key: str | None = None) -> Path:
    return cache_root() / f"aot-{key or build_key()}"


def _paths(d: Path) -> tuple[Path, Path]:
    return d / f"{MODULE_NAME}{sysconfig.get_config_var('EXT_SUFFIX')}", d / "kernels.pkl"


def load():
    """(extension module, {kernel id: [(argkey, symbol)]}) built for these sources, or None."""
    so, manifest = _paths(artifact_dir())
    try:
        with open(manifest, "rb") as f:
            table = pickle.load(f)["table"]
        spec = importlib.util.spec_from_file_location(MODULE_NAME, so)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except (OSError, ImportError, pickle.UnpicklingError, KeyError, EOFError, AttributeError):
        return None
    return module, table


# -- recording (build time, under the JIT) ------------------------------------------------------------
def start_recording(directory: str) -> None:
    """Note every kernel signature Python calls in this process, into DIRECTORY/<pid>.pkl.

    numba's dispatcher enters ``_compile_for_args`` exactly when Python calls it with
    argument types it has not run in this process (calls between kernels never come
    back to Python), so hooking there sees each Python-level signature once.
    """
    from numba.core.dispatcher import Dispatcher

    inner = Dispatcher._compile_for_args
    out = Path(directory) / f"{os.getpid()}.pkl"

    def recording(self, *args, **kws):
        result = inner(self, *args, **kws)
        if not kws:
            try:
                py = self.py_func
                full = complete_args(py, args)
                types = tuple(self.typeof_pyval(a) for a in full)
                self.compile(types)
                sig = self.overloads[types].signature
                with open(out, "ab") as f:
                    pickle.dump((kernel_id(py), argkey(full), sig, bool(self.targetoptions.get("nogil"))), f)
            except Exception as exc:  # noqa: BLE001 - a signature we cannot export runs under the JIT
                print(f"sitl.aot: not recorded: {kernel_id(self.py_func)}: {exc}", file=sys.stderr)
        return result

    Dispatcher._compile_for_args = recording


def _read_records(directory: Path) -> dict:
    entries = {}
    for p in sorted(directory.glob("*.pkl")):
        with open(p, "rb") as f:
            while True:
                try:
                    kid, key, sig, nogil = pickle.load(f)
                except EOFError:
                    break
                entries.setdefault((kid, key), (sig, nogil))
    return entries


# -- the workload whose Python-level kernel calls are compiled ------------------------------------------
_SIMULATE = """
import sitl
from sitl.config_dir import CONFIGS
from sitl.sim.api import simulate
for mission, acoustics, wind in (("composite_train", "maps", True), ("unseen_test", "source", False),
                                 ("composite_train", None, True)):
    simulate(str(CONFIGS / "missions" / f"{mission}.yaml"), acoustics=acoustics, wind=wind)
"""


# A vehicle's boot with its acoustic telemetry (the tuner's own vehicles run without it).
_VEHICLE = """
import sitl
from sitl.mavlink import server
from sitl.mavlink.boot import ServerConfig
from sitl.protocol import fast_frames
sim = server._load_simulation(ServerConfig(speedup=None))
server._load_acoustics(sim)
fast_frames.load()
"""


# `tuner verify`: identification, step and hover flights on the nominal and perturbed vehicles (the
# excitation table and SIM_LOOP_DELAY ride in the state and parameters: the same kernel signatures,
# recorded here so a change to them is caught by the build rather than by a JIT fallback at run time).
_VERIFY = """
from sitl.config_dir import CONFIGS
from sitl.params.store import read_params_file
from tuner.verify import verify_params
verify_params(read_params_file(CONFIGS / "baselines" / "zn_paper_quad.params"))
"""


def workload() -> list[list[str]]:
    """The commands whose Python-level kernel calls the build compiles."""
    from sitl.config_dir import CONFIGS

    py = sys.executable
    train = str(CONFIGS / "missions" / "composite_train.yaml")
    return [
        [py, "-c", _SIMULATE],
        [py, "-c", _VEHICLE],
        [py, "-c", _VERIFY],
        [py, "-m", "tuner", "fly", "--backend", "mavlink", "--mission", train, "--receivers"],
        [py, "-m", "tuner", "fly", "--backend", "local", "--mission", train, "--receivers"],
        [py, "-m", "tuner", "run", "--config", str(CONFIGS / "campaigns" / "demo.yaml"), "--backend", "local",
         "--workers", "1", "--budget", "4", "--quiet", "--no-rrd", "--out", "{tmp}/campaign"],
    ]


def _record(tmp: Path, verbose: bool) -> dict:
    import subprocess

    rec = tmp / "records"
    rec.mkdir()
    env = dict(os.environ, SITL_JIT="1", **{RECORD_ENV: str(rec)})
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    for cmd in workload():
        cmd = [c.replace("{tmp}", str(tmp)) for c in cmd]
        name = "python -c <script>" if cmd[1] == "-c" else " ".join(cmd[2:5])
        if verbose:
            print(f"sitl.aot: recording {name}", file=sys.stderr)
        r = subprocess.run(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            tail = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
            raise RuntimeError(f"workload {name} failed: {tail}")
    return _read_records(rec)


def _compile(entries: dict, out_dir: Path) -> dict:
    import warnings

    from numba.core.errors import NumbaPendingDeprecationWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)
        import numba.pycc.compiler as pycc_compiler
        from numba.pycc import CC

    cc = CC(MODULE_NAME)
    cc.output_dir = str(out_dir)
    cc.target_cpu = "host"  # as numba's JIT compiles: same code, same bits
    table: dict = {}
    nogil = {}
    for n, ((kid, key), (sig, releases_gil)) in enumerate(sorted(entries.items(), key=lambda e: repr(e[0]))):
        obj = kernel_by_id(kid)  # numba's dispatcher: this process runs under the JIT
        symbol = f"k{n}"
        names = ", ".join(f"a{i}" for i in range(len(sig.args)))
        ns = {"_kernel": obj}
        exec(f"def {symbol}({names}):\n    return _kernel({names})\n", ns)  # noqa: S102 - our own entry shim
        cc.export(symbol, sig)(ns[symbol])
        nogil[ns[symbol]] = releases_gil
        table.setdefault(kid, []).append((key, symbol))

    inner = pycc_compiler.compile_extra

    def compile_extra(typingctx, targetctx, func, args, return_type, flags, locals, **kws):
        flags.release_gil = nogil.get(func, False)  # the kernel's own nogil, which pycc has no option for
        return inner(typingctx, targetctx, func, args, return_type, flags, locals, **kws)

    pycc_compiler.compile_extra = compile_extra
    try:
        cc.compile()
    finally:
        pycc_compiler.compile_extra = inner
    return table


def build(force: bool = False, verbose: bool = True) -> Path:
    import shutil
    import tempfile
    import time

    key = build_key()
    dest = artifact_dir(key)
    so, manifest = _paths(dest)
    if so.is_file() and manifest.is_file() and not force:
        if verbose:
            print(f"sitl.aot: kernels up to date ({dest})", file=sys.stderr)
        return dest
    t0 = time.perf_counter()
    cache_root().mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="sitl-aot-", dir=cache_root()) as tmp:
        tmp = Path(tmp)
        entries = _record(tmp, verbose)
        if verbose:
            print(f"sitl.aot: compiling {len(entries)} entry points", file=sys.stderr)
        staged = tmp / "out"
        staged.mkdir()
        table = _compile(entries, staged)
        with open(staged / "kernels.pkl", "wb") as f:
            pickle.dump({"key": key, "table": table}, f)
        if build_key() != key:
            raise RuntimeError("the sources changed during the build; run it again")
        shutil.rmtree(dest, ignore_errors=True)
        os.replace(staged, dest)
    prune_builds(dest)
    if verbose:
        print(f"sitl.aot: built {len(entries)} entry points in {time.perf_counter() - t0:.0f} s ({dest})",
              file=sys.stderr)
    return dest


KEEP_BUILDS = 4  # the new one and the three built before it


def _mtime(p: Path) -> float:
    try:
        return p.stat().st_mtime
    except OSError:
        return 0.0


def prune_builds(dest: Path) -> None:
    """Remove older builds but the newest few: two checkouts (worktrees, branches) on one machine each keep
    theirs instead of rebuilding in turn. A build is ~1.5 MB."""
    import shutil

    builds = sorted((p for p in cache_root().glob("aot-*") if p != dest), key=_mtime, reverse=True)
    for old in builds[KEEP_BUILDS - 1:]:
        shutil.rmtree(old, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m sitl.aot", description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=("build", "status"))
    ap.add_argument("--force", action="store_true", help="rebuild even if up to date")
    ap.add_argument("--optional", action="store_true",
                    help="a failed build is a warning (the kernels then run under numba's JIT), exit 0")
    args = ap.parse_args(argv)
    if args.command == "status":
        d = artifact_dir()
        print(f"{'built' if all(p.is_file() for p in _paths(d)) else 'not built'}: {d}")
        return 0
    os.environ["SITL_JIT"] = "1"  # this process compiles: its kernels must be numba's
    try:
        build(force=args.force)
    except Exception as exc:  # noqa: BLE001 - one line, whatever failed (a compiler missing, a workload)
        print(f"sitl.aot: build failed: {type(exc).__name__}: {exc}" + ("; kernels run under numba's JIT" if args.optional else ""),
              file=sys.stderr)
        return 0 if args.optional else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
