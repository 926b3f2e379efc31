"""numba's cache follows the source hash whether or not numba was imported before sitl."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_PROBE = ("import os{first}; import sitl; from sitl.aero.bemt import bemt_loads; "
          "print(os.environ['NUMBA_CACHE_DIR']); print(bemt_loads._cache._cache_path)")


def _cache_paths(first: str, tmp_path) -> tuple[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", _PROBE.format(first=first)], cwd=REPO, env=env,
                         capture_output=True, text=True, timeout=120, check=True).stdout.split()
    return out[0], out[1]


def test_cache_dir_is_the_source_hashed_one_even_when_numba_came_first(tmp_path):
    for first in ("", "; import numba"):
        cache_dir, function_cache = _cache_paths(first, tmp_path)
        assert cache_dir.startswith(str(tmp_path / "sitl-numba"))
        assert function_cache.startswith(cache_dir), (first, function_cache)  # not sitl/**/__pycache__
