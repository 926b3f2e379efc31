"""Shared by the test_mavlink_* modules: start and stop `sitl --udp` on a free loopback port."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
READY_TIMEOUT_S = 240.0  # a cold numba cache compiles the kernel first


def free_udp_port(span: int = 1) -> int:
    """A loopback UDP port (and the ``span - 1`` after it) that nobody holds right now."""
    for _ in range(50):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        if port + span > 65535:
            continue
        try:
            held = []
            for k in range(1, span):
                t = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                held.append(t)
                t.bind(("127.0.0.1", port + k))
        except OSError:
            continue
        finally:
            for t in locals().get("held", []):
                t.close()
        return port
    raise RuntimeError("no free UDP port")


def require_simulation() -> None:
    """Skip when the simulation core cannot run here (e.g. the rotor surrogate is not built yet)."""
    try:
        from sitl.aero.surrogate import load_surrogate
        from sitl.vehicle.airframe import load_airframe

        load_surrogate(load_airframe(None).rotor.surrogate_path)
    except Exception as exc:  # noqa: BLE001 - any reason the vehicle cannot start
        pytest.skip(f"simulation core unavailable: {exc}")


class SitlProcess:
    """`python -m sitl --udp PORT ...` as a child process; always stopped by ``stop()``."""

    def __init__(self, *args: str, port: int | None = None, launch: bool = True):
        self.port = port or free_udp_port()
        self.args = ["--udp", str(self.port), *args]
        self.proc = None
        self.started_at = None
        if launch:
            self.start()

    @property
    def address(self) -> str:
        return f"127.0.0.1:{self.port}"

    def start(self) -> None:
        self.started_at = time.monotonic()
        self._log = tempfile.TemporaryFile(mode="w+")  # a file, not a pipe: it can never fill and block
        self.proc = subprocess.Popen([sys.executable, "-m", "sitl", *self.args], cwd=REPO, env=dict(os.environ),
                                     stdout=subprocess.DEVNULL, stderr=self._log, text=True)

    def client(self, **kw):
        from tuner.link.system import udp_system

        link = udp_system(self.address, **kw)
        try:
            link.wait_heartbeat(READY_TIMEOUT_S)
        except Exception:
            link.close()
            self.fail_if_dead()
            raise
        return link

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def log(self) -> str:
        self._log.seek(0)
        return self._log.read()

    def fail_if_dead(self) -> None:
        if self.proc is not None and self.proc.poll() is not None:
            raise AssertionError(f"sitl exited with {self.proc.returncode}: {self.log()[-2000:]}")

    def stop(self) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        code = self.proc.returncode
        self.proc = None
        return code

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
