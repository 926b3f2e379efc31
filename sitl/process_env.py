"""One BLAS thread per process, for every process sitl and the tuner start.

NumPy's OpenBLAS starts a thread per core when it loads, and each thread spins for
about 0.1 s of CPU before it sleeps (again after any call large enough to split).
Nothing here multiplies matrices big enough to gain from it, and the parallelism is
across processes (campaign workers, vehicles), so on a 2-core machine each spinner
took a core from the other process: `tuner fly` spent 0.4 s of its 2.1 s of CPU in
them. The variable only acts before NumPy is imported, so the command lines set it
first thing and the launchers put it in their children's environment; a value the
user set is kept.
"""
from __future__ import annotations

import os
from typing import MutableMapping

BLAS_THREADS_VARIABLE = "OPENBLAS_NUM_THREADS"


def one_blas_thread(env: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """Ask for one BLAS thread in ``env`` (default: this process's environment, inherited by the processes it
    starts from now on) unless the user chose a number; returns ``env``."""
    env = os.environ if env is None else env
    env.setdefault(BLAS_THREADS_VARIABLE, "1")
    return env
