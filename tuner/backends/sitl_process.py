"""SITL vehicle processes the tuner starts itself: ``sitl --udp PORT --speedup max ...`` on loopback.

Each runs in its own session (a Ctrl-C in the terminal reaches the tuner, which then
stops them in order) and dies with the tuner even when the tuner is killed outright:
it is started through this module's ``__main__``, which asks Linux for SIGKILL when
its parent goes (``PR_SET_PDEATHSIG``) before it runs the vehicle. The kernel ties that
signal to the *thread* that forked, so every process is forked from one launcher
thread that lives as long as the tuner process.

A port is taken from the kernel (bind to port 0, release); if another process grabs
it before the vehicle binds, the vehicle exits with "cannot bind" and is started
again on another port.

A vehicle boots in about half a second with the kernels prebuilt (:mod:`sitl.aot`), about
two under numba's JIT: :func:`prelaunch`
starts one before the tuner has loaded its own side, and the first :class:`SitlProcess`
with the same arguments takes it over instead of starting another (``tuner fly``).
"""
from __future__ import annotations

import atexit
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from sitl.process_env import one_blas_thread
from tuner.errors import TunerError

REPO = Path(__file__).resolve().parents[2]
_LAUNCHER: ThreadPoolExecutor | None = None
_LAUNCHER_LOCK = threading.Lock()
_PRELAUNCHED: dict[tuple, list] = {}  # sitl args -> [(process, port, log)] not taken over yet


def free_udp_port() -> int:
    """A loopback UDP port nobody holds right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _launcher() -> ThreadPoolExecutor:
    global _LAUNCHER
    with _LAUNCHER_LOCK:
        if _LAUNCHER is None:
            _LAUNCHER = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sitl-launcher")
        return _LAUNCHER


class SitlProcess:
    """One vehicle process; ``start`` launches it and returns a ready, quiet link to it."""

    def __init__(self, sitl_args: list[str], *, ready_timeout_s: float = 240.0, link_timeout_s: float = 0.5):
        self.sitl_args = list(sitl_args)
        self.ready_timeout_s = ready_timeout_s
        self.link_timeout_s = link_timeout_s
        self.proc: subprocess.Popen | None = None
        self.port: int | None = None
        self._log = None
        self.starts = 0

    @property
    def pid(self) -> int | None:
        return None if self.proc is None else self.proc.pid

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def log_tail(self, chars: int = 600) -> str:
        if self._log is None:
            return ""
        try:
            self._log.seek(0)
            text = self._log.read()
        except (OSError, ValueError):
            return ""
        return " ".join(text[-chars:].split())

    def launch(self) -> None:
        """Spawn the process on a free port (stopping any previous one); :meth:`start` then waits for it.

        Launched first, the vehicle boots (imports, compiled kernels, surrogate) while the
        tuner prepares its own side. A prelaunched vehicle with these arguments is taken over.
        """
        self.stop()
        if self._log is not None:
            self._log.close()
        with _LAUNCHER_LOCK:
            parked = _PRELAUNCHED.get(tuple(self.sitl_args))
            taken = parked.pop() if parked else None
        if taken is not None and taken[0].poll() is None:
            self.proc, self.port, self._log = taken
        else:
            if taken is not None:
                taken[2].close()
            self.port = free_udp_port()
            self.proc, self._log = _spawn(self.sitl_args, self.port)
        self.starts += 1

    def start(self):
        """A System (tuner.link) that heard the vehicle ready, quiet; launches it first unless it is running."""
        from tuner.link.connect import request_heartbeat
        from tuner.link.link import LinkError
        from tuner.link.system import udp_system

        if not self.alive():
            self.launch()
        for _ in range(5):
            link = udp_system(f"127.0.0.1:{self.port}", timeout_s=self.link_timeout_s)
            deadline = time.monotonic() + self.ready_timeout_s
            try:
                while time.monotonic() < deadline:
                    if self.proc.poll() is not None:
                        break
                    request_heartbeat(link)  # queued while the vehicle boots
                    try:
                        link.wait_heartbeat(0.5)
                    except LinkError:
                        continue
                    # The record counter stays (a lost announcement is repeated), with the HEARTBEAT, every
                    # 5 s of simulated time: at --speedup max 1 Hz would be ~200 messages a flight to read.
                    link.commands.quiet(rates={"HEARTBEAT": 0.2, "NAMED_VALUE_INT": 0.2})
                    link.commands.bulk_datagrams()
                    return link
            except BaseException:
                link.close()
                self.stop()
                raise
            link.close()
            if self.proc.poll() is None:
                self.stop()
                raise TunerError(f"the SITL vehicle on udp {self.port} was not ready within "
                                 f"{self.ready_timeout_s:g} s: {self.log_tail()}")
            if "cannot bind" not in self.log_tail():
                code = self.proc.returncode
                self.stop()
                raise TunerError(f"the SITL vehicle exited with code {code} at start-up: {self.log_tail()}")
            self.launch()  # the port was taken in between: another one
        self.stop()
        raise TunerError("no free UDP port for a SITL vehicle after 5 tries")

    def kill(self) -> None:
        """SIGKILL now (closing; tests: a vehicle dying mid-evaluation)."""
        if self.alive():
            os.kill(self.proc.pid, signal.SIGKILL)

    def stop(self, grace_s: float = 5.0) -> None:
        proc, self.proc = self.proc, None
        if proc is None:
            return
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except (ProcessLookupError, PermissionError):
                pass
            try:
                proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
                proc.wait(5)
        else:
            proc.wait()

    def close(self) -> None:
        """Stop for good: SIGKILL, not SIGTERM and a wait for its exit, as the vehicle holds nothing
        to save (its records are fetched, its parameters not persisted: no --param-store)."""
        self.kill()
        self.stop()
        if self._log is not None:
            self._log.close()
            self._log = None


def _spawn(sitl_args: list[str], port: int) -> tuple[subprocess.Popen, object]:
    """The vehicle process on ``port`` and the file its stderr goes to."""
    log = tempfile.TemporaryFile(mode="w+")  # a file, not a pipe: it never fills up and blocks
    cmd = [sys.executable, "-m", "tuner.backends.sitl_process", str(os.getpid()),
           "--udp", str(port), "--speedup", "max", *sitl_args]
    env = one_blas_thread(dict(os.environ))
    env["PYTHONPATH"] = os.pathsep.join([str(REPO)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    proc = _launcher().submit(subprocess.Popen, cmd, cwd=str(REPO), env=env, stdin=subprocess.DEVNULL,
                              stdout=subprocess.DEVNULL, stderr=log, start_new_session=True).result()
    return proc, log


def prelaunch(sitl_args: list[str]) -> None:
    """Start a vehicle with ``sitl_args`` now, for the first SitlProcess with the same arguments to take
    over (killed at exit if none does)."""
    port = free_udp_port()
    proc, log = _spawn(list(sitl_args), port)
    with _LAUNCHER_LOCK:
        if not _PRELAUNCHED:
            atexit.register(_kill_prelaunched)
        _PRELAUNCHED.setdefault(tuple(sitl_args), []).append((proc, port, log))


def _kill_prelaunched() -> None:
    with _LAUNCHER_LOCK:
        parked = [p for procs in _PRELAUNCHED.values() for p in procs]
        _PRELAUNCHED.clear()
    for proc, _port, log in parked:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        log.close()


def _child_main(argv: list[str]) -> int:
    """``python -m tuner.backends.sitl_process PARENT_PID SITL_ARGS...``: the vehicle, dying with PARENT_PID."""
    parent = int(argv[0])
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the tuner died before the request took effect
        return 0
    from sitl.cli import main

    return main(argv[1:])


def vehicle_args(seed: int, wind: bool, vehicle: str | None) -> list[str]:
    """``sitl`` arguments of a vehicle process that flies a setup with this seed, wind and airframe."""
    # The tuner turns the SWL telemetry off anyway: the vehicle need not load the acoustic model.
    args = ["--seed", str(int(seed)), "--no-acoustic-telemetry"]
    if not wind:
        args.append("--no-wind")
    if vehicle:
        args += ["--vehicle", str(vehicle)]
    return args


def prelaunch_vehicle(seed: int, wind: bool, vehicle: str | None) -> None:
    """Start the vehicle process a one-worker backend for this setup will fly, now: it boots while the
    tuner loads its own side (``tuner fly``), and the backend takes it over. Here, not in
    tuner.backends.mavlink, so that it starts before the tuner imports numpy and its backends."""
    prelaunch(vehicle_args(seed, wind, vehicle))


if __name__ == "__main__":
    sys.exit(_child_main(sys.argv[1:]))
