"""One vehicle over one link, with a client for each protocol (MAVSDK's System and its plugins).

::

    with udp_system("127.0.0.1:14550") as vehicle:     # sitl --udp 14550 --speedup max
        vehicle.commands.quiet()                      # no telemetry it does not need
        vehicle.params.set("MC_ROLLRATE_P", 0.12)
        record = fly(vehicle, mission, seed=3)        # tuner.link.flight_sequence

Errors: :class:`~tuner.link.link.LinkError` (no answer), ``CommandError`` (a COMMAND_ACK
other than ACCEPTED), ``ParamRefused``, ``MissionRefused`` (with the vehicle's reason) and
``FtpError`` (a transfer that could not be verified).
"""
from __future__ import annotations

from tuner.link.commands import Commands
from tuner.link.ftp import Ftp
from tuner.link.link import Link
from tuner.link.missions import Missions
from tuner.link.params import Params
from tuner.link.records import Records
from tuner.link.transport import UdpTransport

FTP_TIMEOUT_S = 0.3  # per FTP request: its answers come at once, unlike a command's


class System(Link):
    """A :class:`~tuner.link.link.Link` and its protocol clients: ``commands``, ``params``,
    ``missions``, ``ftp``, ``records``."""

    def __init__(self, transport, **kw):
        super().__init__(transport, **kw)
        self.commands = Commands(self)
        self.params = Params(self)
        self.missions = Missions(self)
        self.ftp = Ftp(self, timeout_s=FTP_TIMEOUT_S, retries=self.retries)
        self.records = Records(self, self.commands, self.ftp)


def udp_system(address: str = "127.0.0.1:14550", **kw) -> System:
    """A System sending to the vehicle at "HOST:PORT" (``sitl --udp PORT``); no HEARTBEAT awaited yet."""
    host, _, port = address.rpartition(":")
    return System(UdpTransport((host or "127.0.0.1", int(port))), **kw)
