"""Keep numba's on-disk cache in step with the source.

numba's ``cache=True`` keys a compiled function by its own file only: when a
function it calls (in another module) changes, the stale machine code is still
loaded. The kernel spans many modules, so the cache directory is keyed by a
hash of every simulation source file instead. Called from ``sitl/__init__``,
before any jitted sitl module is imported; a user-set NUMBA_CACHE_DIR is left alone.
If numba was imported first (a script or test that imports it before sitl), its
config has already read the environment, so the setting is applied there too:
otherwise numba would use the per-file ``__pycache__`` cache and could load stale
cross-module machine code.
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path


def configure() -> None:
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    root = Path(__file__).resolve().parent
    h = hashlib.sha1()
    for p in sorted(root.rglob("*.py")):
        rel = p.relative_to(root)
        if rel.parts[0] == "mavlink" or rel.name == "cli.py" or rel.as_posix() in ("jit.py", "aot.py"):
            continue  # no cross-module jitted code there (mavlink/fast_frames.py is self-contained: numba's
            # own per-file stamp covers it; jit.py and aot.py only choose and build): editing them must
            # not force a kernel recompile
        try:
            h.update(rel.as_posix().encode())
            h.update(p.read_bytes())
        except OSError:
            continue
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "sitl-numba"
    cache_dir = str(base / h.hexdigest()[:16])
    os.environ["NUMBA_CACHE_DIR"] = cache_dir
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CACHE_DIR = cache_dir
