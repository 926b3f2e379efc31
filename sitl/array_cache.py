"""Arrays derived from shipped data, kept as .npy files beside the compiled kernels and mapped back in.

Deriving a table (the rotor surrogate's affine regions, 8 MB; the emission model's shifted
spectra), or unzipping it from an .npz, cost every process tens of milliseconds of its
start-up. A directory of .npy files maps in well under a millisecond per array, and the
processes of one machine share its pages. The caller names what it derived and keys it by
everything the arrays depend on (their inputs and the code that derives them). A directory is
written under a temporary name and renamed, so a reader finds all of it or none, and its
files are never written in place (other processes may have them mapped); one that cannot be
read or written is derived again.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

from sitl._numba_cache import cache_root


def _mapped(directory: Path) -> dict[str, np.ndarray] | None:
    try:
        names = sorted(p for p in os.listdir(directory) if p.endswith(".npy"))
        # copy-on-write pages, as plain writeable arrays: the kernels type them as they type any other array
        return {n[:-4]: np.asarray(np.load(directory / n, mmap_mode="c", allow_pickle=False)) for n in names} or None
    except (OSError, ValueError, EOFError):
        return None


def cached_arrays(kind: str, key: str, names: tuple[str, ...],
                  derive: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The arrays ``names`` that ``derive()`` returns for ``key`` (a hex digest), mapped from the cache when
    derived before. A cached directory that cannot be read or lacks one of them is replaced."""
    directory = cache_root() / "arrays" / f"{kind}-{key[:20]}"
    arrays = _mapped(directory)
    if arrays is not None and set(arrays) == set(names):
        return arrays
    # Found but unreadable or incomplete (a file edited or removed by hand): replaced below. Not found:
    # another process may be writing it now, and its rename wins over ours.
    damaged = directory.exists()
    arrays = {name: np.ascontiguousarray(a) for name, a in derive().items()}
    try:
        if damaged:
            shutil.rmtree(directory, ignore_errors=True)
        directory.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=directory.parent, prefix=f".{directory.name}."))
        for name, a in arrays.items():
            np.save(tmp / f"{name}.npy", a, allow_pickle=False)
        try:
            tmp.rename(directory)
        except OSError:  # another process wrote it first
            shutil.rmtree(tmp, ignore_errors=True)
    except OSError:
        pass  # no cache: derived each time
    return arrays
