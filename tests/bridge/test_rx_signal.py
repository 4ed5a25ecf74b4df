"""The idle receive tick on SIGIO (gcs_bridge/rx_signal.py): with only UDP endpoints, in the main
thread, an idle tick makes no system call (not even epoll_wait); a datagram is still handled on
the tick after it arrived, datagrams queued before the bridge existed or beyond one tick's reads
are read without a new arrival, a tick in another thread asks epoll, and the bridge without
signals (rx_signals=False, a foreign SIGIO handler) behaves the same. Real sockets on 127.0.0.1,
fake clock."""
import gcs_bridge  # noqa: F401  (MAVLINK20=1 before mavutil)

import signal
import socket
import threading

import pytest
from pymavlink.dialects.v20 import common as mavlink

from fake_vehicle import FakeClock, FakeVehicle
from firmware_model.scheduler import Scheduler
from gcs_bridge import rx_signal
from gcs_bridge.bridge import _SIGNALLED, MavlinkBridge
from test_rx_idle import CountingUdpIn   # a udpin endpoint that counts its epoll asks

pytestmark = [pytest.mark.udp,
              pytest.mark.skipif(not rx_signal.supported(), reason="no signal-driven I/O here")]




def _rig(transports, **kw):
    clock = FakeClock()
    bridge = MavlinkBridge(FakeVehicle(clock), transports, **kw)
    sched = Scheduler(100, bridge.tasks())
    waits = [0]
    wait = bridge._idle_wait

    def counted():
        waits[0] += 1
        return wait()
    bridge._idle_wait = counted          # the epoll wait, counted (the reading path's own)
    if bridge._rx_idle_poll is wait:
        bridge._rx_idle_poll = counted

    def tick(n=1):
        for _ in range(n):
            clock.advance(10_000)
            sched.tick()
    return bridge, tick, waits


def _ping(seq: int) -> bytes:
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    gcs.seq = seq % 256
    return gcs.ping_encode(1000 + seq, seq, 0, 0).pack(gcs)


def _received_types(sock) -> list[str]:
    """The message types in every datagram waiting on ``sock``."""
    sock.setblocking(False)
    types = []
    while True:
        try:
            data = sock.recv(65535)
        except BlockingIOError:
            return types
        types += [m.get_type() for m in mavlink.MAVLink(None).parse_buffer(data) or []]


@pytest.fixture
def client():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    yield s
    s.close()


def test_idle_ticks_make_no_system_call_and_a_datagram_is_handled_on_the_next_tick(client):
    udp = CountingUdpIn()
    bridge, tick, waits = _rig([udp])
    try:
        assert bridge._rx_signalled and bridge._rx_idle_poll is _SIGNALLED
        assert signal.getsignal(signal.SIGIO) is rx_signal._on_sigio
        tick(50)
        assert waits[0] == 1 and udp.polls == 0        # the first tick asked epoll, no other
        for k in range(3):
            client.sendto(_ping(k), udp.local_address)
            tick(1)
            assert bridge.stats().rx.get("PING") == k + 1      # handled on the next tick
            assert udp.polls == k + 1
            assert "PING" in _received_types(client)         # answered
            before = waits[0]
            tick(30)
            assert waits[0] == before + 1 and udp.polls == k + 1  # one look after the read
    finally:
        bridge.close()


def test_datagrams_queued_before_the_bridge_and_beyond_one_ticks_reads_are_all_read(
        client, monkeypatch):
    import gcs_bridge.transport as transport
    monkeypatch.setattr(transport, "_MAX_READS_PER_POLL", 4)     # a tick reads 4 datagrams
    udp = CountingUdpIn()
    for k in range(3):                              # before the bridge (and its SIGIO) exists
        client.sendto(_ping(k), udp.local_address)
    bridge, tick, _ = _rig([udp])
    try:
        tick(1)
        assert bridge.stats().rx.get("PING") == 3
        for k in range(22):                         # all signalled before the next tick
            client.sendto(_ping(k), udp.local_address)
        for n in (7, 11, 15, 19, 23, 25, 25):       # 4 a tick with no new signal, then idle
            tick(1)
            assert bridge.stats().rx.get("PING") == n
    finally:
        bridge.close()


def test_a_tick_outside_the_main_thread_asks_epoll(client):
    udp = CountingUdpIn()
    bridge, tick, waits = _rig([udp])
    try:
        tick(2)
        errors = []

        def worker():
            try:
                tick(5)
                client.sendto(_ping(9), udp.local_address)
                tick(1)
            except Exception as e:          # pragma: no cover - reported below
                errors.append(e)
        t = threading.Thread(target=worker)
        t.start()
        t.join(timeout=30)
        assert not t.is_alive() and not errors
        assert bridge.stats().rx.get("PING") == 1
        assert waits[0] >= 6                         # each tick there asked epoll
    finally:
        bridge.close()


def test_arm_refuses_off_the_main_thread_and_beside_a_foreign_handler():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    got = []
    try:
        t = threading.Thread(target=lambda: got.append(rx_signal.arm([s.fileno()])))
        t.start()
        t.join(timeout=30)
        assert got == [False]
        previous = signal.signal(signal.SIGIO, lambda *_: None)
        try:
            assert not rx_signal.arm([s.fileno()])
            udp = CountingUdpIn()
            bridge, tick, waits = _rig([udp])
            assert not bridge._rx_signalled and bridge._rx_idle_poll is not _SIGNALLED
            tick(10)
            assert waits[0] == 10                    # epoll every idle tick, as before
            bridge.close()
        finally:
            signal.signal(signal.SIGIO, previous)
    finally:
        s.close()


def test_without_signals_the_bridge_asks_epoll_every_idle_tick_and_reads_the_same():
    got = []
    for signals in (True, False):
        client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        udp = CountingUdpIn()
        bridge, tick, waits = _rig([udp], rx_signals=signals)
        try:
            assert bridge._rx_signalled is signals
            tick(20)
            client.sendto(_ping(1), udp.local_address)
            tick(1)
            reply = _received_types(client)
            tick(20)
            got.append((bridge.stats().rx, udp.polls, reply, waits[0]))
        finally:
            client.close()
            bridge.close()
    (rx_a, polls_a, reply_a, waits_a), (rx_b, polls_b, reply_b, waits_b) = got
    assert (rx_a, polls_a, reply_a) == (rx_b, polls_b, reply_b) and "PING" in reply_a
    assert waits_a == 3 and waits_b == 41 + 1      # signals: first tick, the datagram's, after
