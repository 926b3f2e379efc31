"""The compiled FTP burst framing and scan (sitl.mavlink.ftp_frames) against the per-packet code."""
from __future__ import annotations

import numpy as np
import pytest

from sitl.mavlink.ftp_frames import frame_burst, store_burst_data
from sitl.mavlink.ftp_service import FtpService, VirtualFiles
from sitl.mavlink.protocol import DATA_MAX
from sitl.mavlink.transport import UdpTransport
from tuner.link.ftp import fast_ftp_replies


def _content() -> bytes:
    rng = np.random.default_rng(7)
    c = rng.integers(0, 256, DATA_MAX * 300 + 17, dtype=np.uint8)
    c[DATA_MAX * 5 - 30:DATA_MAX * 5] = 0  # a chunk ending in zeros: MAVLink 2 cuts them
    c[DATA_MAX * 7:DATA_MAX * 8] = 0  # a chunk of zeros only
    c[-5:] = 0  # the short last chunk ends in zeros too
    return c.tobytes()


@pytest.fixture()
def vehicle_side():
    transport = UdpTransport(0)
    sent: list[bytes] = []
    transport._sendto = lambda datagram, peer: sent.append(bytes(datagram)) or True
    peer = transport._add_peer(("127.0.0.1", 9))
    peer.system_id, peer.component_id = 255, 190
    yield transport, peer, sent
    transport.sock.close()


@pytest.mark.parametrize("offset", [0, DATA_MAX * 128, DATA_MAX * 256, 5])
def test_burst_framed_in_one_call_is_byte_identical_to_per_packet_framing(vehicle_side, offset):
    transport, peer, sent = vehicle_side
    content = _content()
    compiled = FtpService(VirtualFiles(None, None), transport.send, 1, 1, send_many=transport.send_many,
                          framed=transport)
    per_packet = FtpService(VirtualFiles(None, None), transport.send, 1, 1, send_many=transport.send_many)
    out = []
    for service in (per_packet, compiled):
        peer.codec.seq = 250  # the MAVLink seq wraps inside the burst; the FTP seq too (65530 + k)
        sent.clear()
        service._burst(peer, 65530, 3, content, offset)
        out.append((list(sent), peer.codec.seq))
    assert out[0] == out[1]
    assert len(out[0][0]) > 1 and all(len(d) <= transport.datagram_bytes for d in out[0][0])


def test_signed_link_keeps_the_per_packet_path(vehicle_side):
    transport, peer, _sent = vehicle_side
    peer.codec.signing.sign_outgoing = True
    assert transport.frame_ids(peer) is None


def _burst_datagrams(content: bytes, offset: int, n: int, session: int = 3, system_id: int = 255):
    out, ends = np.empty(n * 266, np.uint8), np.empty(n, np.int64)
    nd = frame_burst(np.frombuffer(content, np.uint8), offset, n, 1, session, 0, 1, 1, system_id, 190, 1400, out,
                     ends)
    bounds = [0] + ends[:nd].tolist()
    return [out[a:b].tobytes() for a, b in zip(bounds, bounds[1:])]


def _scan(datagram: bytes, buf, have, session=3, system_id=255):
    info = np.zeros(3, np.int64)
    stop = store_burst_data(np.frombuffer(datagram, np.uint8), 0, system_id, session, buf, have, info)
    return stop, info.tolist()


def test_scan_stores_the_data_packets_and_stops_at_the_bursts_last():
    content = _content()
    n_chunks = -(-len(content) // DATA_MAX)
    buf, have = np.zeros(len(content), np.uint8), np.zeros(n_chunks, np.uint8)
    datagrams = _burst_datagrams(content, 0, n_chunks)
    frames = stored = 0
    for i, d in enumerate(datagrams):
        stop, (f, s, k) = _scan(d, buf, have)
        frames, stored = frames + f, stored + s
        if i < len(datagrams) - 1:
            assert stop == len(d)
    last = datagrams[-1]
    rest = fast_ftp_replies(last[stop:], 255)
    assert len(rest) == 1 and rest[0][5] == 1  # the burst_complete packet is left to the per-packet code
    assert frames == stored == n_chunks - 1 and k == n_chunks - 2
    assert buf[:DATA_MAX * (n_chunks - 1)].tobytes() == content[:DATA_MAX * (n_chunks - 1)]
    # Again: every chunk is held already, nothing is stored twice.
    _stop, (f, s, _k) = _scan(datagrams[0], buf, have)
    assert f > 0 and s == 0


@pytest.mark.parametrize("damage", ["crc", "session", "system", "misaligned"])
def test_scan_leaves_what_is_not_a_plain_data_packet(damage):
    content = _content()
    n_chunks = -(-len(content) // DATA_MAX)
    buf, have = np.zeros(len(content), np.uint8), np.zeros(n_chunks, np.uint8)
    datagram = bytearray(_burst_datagrams(content, 0, 8)[0])
    frame = 12 + datagram[1]
    if damage == "crc":
        datagram[frame + 30] ^= 0x40  # the second frame's data
        stop, (f, s, _k) = _scan(bytes(datagram), buf, have)
        assert (stop, f, s) == (frame, 1, 1)
        return
    if damage == "session":
        stop, (f, s, _k) = _scan(bytes(datagram), buf, have, session=4)
    elif damage == "system":
        stop, (f, s, _k) = _scan(bytes(datagram), buf, have, system_id=7)
    else:  # a packet whose offset is no chunk boundary is read but not stored
        misaligned = _burst_datagrams(content, 5, 2)[0]
        stop, (f, s, _k) = _scan(misaligned[:12 + misaligned[1]], buf, have)
        assert (f, s) == (1, 0) and not have.any()
        return
    assert (stop, f, s) == (0, 0, 0) and not have.any()


def test_crc_matches_mavlink_x25_at_every_length_and_start():
    from fastcrc.crc16 import mcrf4xx

    from sitl.mavlink.ftp_frames import _crc_x25

    data = np.random.default_rng(3).integers(0, 256, 300, dtype=np.uint8)
    for start in (0, 1, 3):
        for n in list(range(12)) + [263, 296]:
            assert _crc_x25(data, start, start + n, 0xFFFF) == mcrf4xx(data[start:start + n].tobytes()), (start, n)
