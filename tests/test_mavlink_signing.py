"""MAVLink 2 signing: with a key the vehicle talks only to clients that sign with it."""
from __future__ import annotations

import pytest

from mavlink_helpers import SitlProcess, require_simulation
from sitl.mavlink.wire import signing_key
from tuner.link.link import LinkError
from tuner.link.system import udp_system

KEY_HEX = "5e" * 32


@pytest.fixture(scope="module")
def signed_sitl():
    require_simulation()
    proc = SitlProcess("--speedup", "max", "--signing-key", KEY_HEX)
    yield proc
    proc.stop()


def test_signed_client_works(signed_sitl):
    link = signed_sitl.client(signing_key=signing_key(KEY_HEX))
    try:
        hb = link.recv_match("HEARTBEAT", 2.0)
        assert hb is not None and hb._signed  # the vehicle signs what it sends
        assert link.params.set("MPC_XY_P", 0.9) == pytest.approx(0.9)
        assert "records" in link.records.index()  # FTP over the signed (slow-path) link
    finally:
        link.close()


@pytest.mark.parametrize("key", [None, signing_key("not the key")], ids=["unsigned", "wrong-key"])
def test_unsigned_or_wrongly_signed_traffic_is_refused(signed_sitl, key):
    signed_sitl.client(signing_key=signing_key(KEY_HEX)).close()  # the vehicle is up
    link = udp_system(signed_sitl.address, signing_key=key, timeout_s=0.3, retries=1)
    try:
        with pytest.raises(LinkError):
            link.wait_heartbeat(1.5)
        with pytest.raises(LinkError):
            link.params.get("MPC_XY_P")
    finally:
        link.close()
    assert signed_sitl.alive()


def test_without_a_key_unsigned_traffic_is_accepted():
    require_simulation()
    with SitlProcess("--speedup", "max") as proc:
        link = proc.client()
        try:
            hb = link.recv_match("HEARTBEAT", 2.0)
            assert hb is not None and not hb._signed
            assert link.params.get("CA_ROTOR_COUNT") == 4
        finally:
            link.close()
