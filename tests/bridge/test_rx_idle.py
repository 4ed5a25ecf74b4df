"""The idle receive tick (issue 16): with only UDP endpoints the bridge asks epoll_wait(2) once whether a
datagram arrived and reads no socket when none did; a datagram is still handled on the tick after
it arrived, a shut link gate still counts what it swallows, and a transport without ``fileno``
(loopback, TCP) is read every tick as before. Real sockets on 127.0.0.1, fake clock."""
import gcs_bridge  # noqa: F401  (MAVLINK20=1 before mavutil)

import socket

import pytest
from pymavlink.dialects.v20 import common as mavlink

from fake_vehicle import FakeClock, FakeVehicle
from fcsim.faults import GatedTransport, LinkGate
from firmware_model.scheduler import Scheduler
from gcs_bridge.bridge import MavlinkBridge
from gcs_bridge.transport import LoopbackTransport, UdpInTransport


class CountingUdpIn(UdpInTransport):
    __slots__ = ("polls",)

    def __init__(self) -> None:
        super().__init__("127.0.0.1", 0)
        self.polls = 0

    def poll(self):
        self.polls += 1
        return super().poll()


class CountingLoopback(LoopbackTransport):
    __slots__ = ("polls",)

    def __init__(self) -> None:
        super().__init__()
        self.polls = 0

    def poll(self):
        self.polls += 1
        return super().poll()


class _Faults:
    """The one question a LinkGate asks of the fault state."""

    up = True

    def link_open(self) -> bool:
        return self.up


def _rig(transports):
    clock = FakeClock()
    bridge = MavlinkBridge(FakeVehicle(clock), transports)
    sched = Scheduler(100, bridge.tasks())

    def tick(n=1):
        for _ in range(n):
            clock.advance(10_000)
            sched.tick()
    return bridge, tick


def _gcs_ping(seq: int) -> bytes:
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    gcs.seq = seq
    return gcs.ping_encode(1000 + seq, seq, 0, 0).pack(gcs)


@pytest.mark.udp
def test_idle_udp_ticks_read_no_socket_and_a_datagram_is_handled_on_the_next_tick():
    a, b = CountingUdpIn(), CountingUdpIn()
    bridge, tick = _rig([a, b])
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    client.setblocking(False)
    try:
        tick(50)
        assert a.polls == 0 and b.polls == 0
        client.sendto(_gcs_ping(1), b.local_address)
        tick(1)
        assert bridge.stats().rx.get("PING") == 1       # handled on the next tick
        assert a.polls == 1 and b.polls == 1            # every endpoint read on a busy tick
        assert b.peer == client.getsockname()
        reply = client.recv(512)                        # answered on the sender's address
        assert mavlink.MAVLink(None).decode(bytearray(reply)).get_type() == "PING"
        tick(20)
        assert a.polls == 1 and b.polls == 1
        client.sendto(b"\xfd\x05 not a frame", a.local_address)
        tick(1)
        assert bridge.stats().rx_dropped_datagrams == 1 and a.polls == 2
    finally:
        client.close()
        bridge.close()


@pytest.mark.udp
def test_a_shut_gate_still_counts_the_datagrams_it_swallows():
    faults = _Faults()
    gate = LinkGate(faults)
    inner = CountingUdpIn()
    bridge, tick = _rig([GatedTransport(inner, gate)])
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        faults.up = False
        client.sendto(_gcs_ping(2), inner.local_address)
        tick(3)
        assert gate.dropped_in == 1 and inner.polls == 1
        assert "PING" not in bridge.stats().rx
    finally:
        client.close()
        bridge.close()


def test_a_transport_without_fileno_is_read_every_tick():
    udp, loop = CountingUdpIn(), CountingLoopback()
    bridge, tick = _rig([udp, loop])
    try:
        tick(10)
        assert loop.polls == 10 and udp.polls == 10     # one endpoint must be read: all are
    finally:
        bridge.close()


@pytest.mark.udp
@pytest.mark.parametrize("key", [None, bytes(range(32))])
def test_the_signing_timestamp_is_the_readable_paths_whenever_it_is_read(key):
    """An unsigned link's idle tick leaves the signing timestamp behind (nothing reads it); the
    tick that reads a datagram brings it to sim time first, so SETUP_SIGNING (and every signed
    frame after it) sees the value the readable path (a tick of the timestamp each tick) has."""
    from gcs_bridge.signing import MavSigning
    got = []
    for reference in (False, True):
        udp = CountingUdpIn()
        clock = FakeClock()
        bridge = MavlinkBridge(FakeVehicle(clock), [udp],
                               signing=MavSigning(key, epoch_us=1_700_000_000_000_000))
        bridge.reference = reference
        sched = Scheduler(100, bridge.tasks())
        client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            for _ in range(300):
                clock.advance(10_000)
                sched.tick()
            stamps = [bridge.signing.state.timestamp]
            gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
            setup = gcs.setup_signing_encode(1, 1, bytes(range(1, 33)), 0).pack(gcs)
            client.sendto(setup, udp.local_address)
            for _ in range(3):
                clock.advance(10_000)
                sched.tick()
            stamps.append(bridge.signing.state.timestamp)
            got.append((stamps, bridge.stats().rx.get("SETUP_SIGNING"), udp.polls))
        finally:
            client.close()
            bridge.close()
    (fast, n_fast, polls_fast), (ref, n_ref, polls_ref) = got
    assert n_fast == n_ref and polls_fast == polls_ref >= 1   # both read the datagram
    assert n_ref == (1 if key is None else None)          # (refused unsigned on a signed link)
    assert fast[1] == ref[1]                              # read after the datagram: the same
    assert ref[0] > 1_700_000_000_000_000 // 10 - 1_420_070_400_000_000 // 10
    if key is None:
        assert fast[0] < ref[0]                           # behind while nothing reads it
    else:
        assert fast[0] == ref[0]                          # a signed link ticks every tick


@pytest.mark.udp
@pytest.mark.parametrize("kind", ["epoll", "poll"])
def test_the_idle_wait_is_truthy_exactly_while_a_datagram_waits(kind):
    """``_idle_wait`` (epoll asked for one event; poll) on two sockets: empty while nothing
    arrived, truthy while either has a datagram, empty again once it is read."""
    import select

    from gcs_bridge.bridge import _idle_wait
    if not hasattr(select, kind):
        pytest.skip(f"no select.{kind} here")
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2)]
    poller = getattr(select, kind)()
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
            poller.register(s.fileno(), select.EPOLLIN if kind == "epoll" else select.POLLIN)
        wait = _idle_wait(poller)
        assert not wait()
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for s in (socks[1], socks[0]):
            out.sendto(b"x", s.getsockname())
            for _ in range(200):               # loopback delivery is synchronous; be generous
                if wait():
                    break
            assert wait()
            s.recv(16)
            assert not wait()
        out.close()
    finally:
        if kind == "epoll":
            poller.close()
        for s in socks:
            s.close()
    assert _idle_wait(None) is None
