"""UDP datagrams between the ground side and one vehicle.

``UdpTransport`` sends to a vehicle listening at a known address (``udpout``, e.g.
``sitl --udp 14550``); ``UdpListenTransport`` listens on a fixed port and talks to
whichever vehicle sends there first (``udpin``, e.g. ``sitl --gcs HOST:PORT``). Both
drop datagrams from anyone else, and a send that fails is lost as UDP loses packets:
the transactions above retry.
"""
from __future__ import annotations

import select
import socket

_RCVBUF = 4 * 1024 * 1024  # a flight record arrives in bursts of 128 packets, five to a datagram


def _udp_socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _RCVBUF)
    except OSError:
        pass
    return sock


class UdpTransport:
    """Datagrams to and from the vehicle at ``peer`` = (host, port)."""

    def __init__(self, peer: tuple[str, int]):
        self.peer: tuple[str, int] | None = peer
        self.sock = _udp_socket()
        self.sock.bind(("127.0.0.1" if peer[0].startswith("127.") else "0.0.0.0", 0))
        self.sock.setblocking(False)

    def describe(self) -> str:
        return f"{self.peer[0]}:{self.peer[1]}"

    def send(self, data: bytes) -> None:
        if self.peer is None:
            return  # nobody has sent yet: nobody to answer
        try:
            self.sock.sendto(data, self.peer)
        except OSError:
            pass

    def receive(self, out, limit: int) -> None:
        """Append the datagrams waiting from the vehicle to ``out`` (up to ``limit`` in it)."""
        while len(out) < limit:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                continue  # ICMP "port unreachable" from before the vehicle was up
            if self.peer is None:
                self.peer = addr
            if addr == self.peer:
                out.append(data)

    def wait(self, timeout_s: float) -> None:
        """Block until a datagram may be waiting, at most ``timeout_s``."""
        select.select([self.sock], [], [], max(0.0, timeout_s))

    def close(self) -> None:
        self.sock.close()


class UdpListenTransport(UdpTransport):
    """Bound to ``host:port``; the vehicle's address is learnt from its first datagram."""

    def __init__(self, host: str, port: int):
        self.peer = None
        self.listen = (host, port)
        self.sock = _udp_socket()
        try:
            self.sock.bind((host, port))
        except OSError:
            self.sock.close()
            raise
        self.sock.setblocking(False)

    def describe(self) -> str:
        return f"{self.listen[0]}:{self.listen[1]}" if self.peer is None else super().describe()
