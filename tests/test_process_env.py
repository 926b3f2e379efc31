"""Every process sitl and the tuner start runs one BLAS thread (sitl.process_env): OpenBLAS's spinning
threads took a core from the other process on a 2-core machine."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sitl.process_env import BLAS_THREADS_VARIABLE, one_blas_thread

REPO = Path(__file__).resolve().parents[1]


def test_one_thread_is_asked_for_and_a_users_choice_is_kept():
    assert one_blas_thread({}) == {BLAS_THREADS_VARIABLE: "1"}
    assert one_blas_thread({BLAS_THREADS_VARIABLE: "4"}) == {BLAS_THREADS_VARIABLE: "4"}


@pytest.mark.parametrize("command", [["sitl", "--help"], ["tuner", "--help"]])
def test_the_command_lines_set_it_before_numpy_loads(command, tmp_path):
    # a handler run after main() sees the variable, and NumPy is not loaded before main() sets it
    probe = (f"import sys, os, {command[0]}.cli as c\n"
             "assert 'numpy' not in sys.modules\n"
             "try:\n    c.main(['--help'])\nexcept SystemExit:\n    pass\n"
             f"print(os.environ.get({BLAS_THREADS_VARIABLE!r}))\n")
    env = {k: v for k, v in os.environ.items() if k != BLAS_THREADS_VARIABLE}
    out = subprocess.run([sys.executable, "-c", probe], cwd=REPO, env=env, capture_output=True, text=True,
                         check=True).stdout
    assert out.splitlines()[-1] == "1"


def test_a_vehicle_and_study_workers_started_by_the_tuner_inherit_it(monkeypatch):
    from tuner.backends import sitl_process as sp
    from tuner.study.schedule import make_pool, stop_pool

    # The environment handed to Popen, not /proc/PID/environ: some CI sandboxes show an empty environ.
    launched = {}
    monkeypatch.delenv(BLAS_THREADS_VARIABLE, raising=False)
    with monkeypatch.context() as m:
        m.setattr(sp.subprocess, "Popen", lambda cmd, **kwargs: launched.update(cmd=cmd, env=kwargs["env"]))
        _, log = sp._spawn(["--seed", "3"], sp.free_udp_port())
    log.close()
    assert "tuner.backends.sitl_process" in launched["cmd"]
    assert launched["env"][BLAS_THREADS_VARIABLE] == "1"
    pool = make_pool(1)
    try:
        assert pool.submit(os.getenv, BLAS_THREADS_VARIABLE).result(timeout=60) == "1"
    finally:
        stop_pool(pool)
