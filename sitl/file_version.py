"""Keys of input files for in-process caches of what was parsed from them: (real path, mtime).

A tuner builds a vehicle per evaluation, and each looks up its airframe and rotor surrogate
by file version; ``Path.resolve()`` is an lstat per path component (~0.1 ms each time), so
the real path of a name is remembered (per working directory, for a relative one). The
mtime is read every time, so an edited file is parsed again.
"""
from __future__ import annotations

import os

_REAL: dict[tuple[str, str], str] = {}


def file_version(path) -> tuple[str, int] | None:
    """(real path, st_mtime_ns) of ``path``, or None where it cannot be stat'ed."""
    name = os.fspath(path)
    try:
        where = ("", name) if os.path.isabs(name) else (os.getcwd(), name)
        real = _REAL.get(where)
        if real is None:
            real = _REAL.setdefault(where, os.path.realpath(name))
        return real, os.stat(real).st_mtime_ns
    except OSError:
        return None
