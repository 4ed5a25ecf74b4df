"""The idle receive tick on SIGIO (gcs_bridge/rx_signal.py) changes no byte: the scripted ground
station of tests/perf/test_bridge_bytes.py, on a real UDP socket this time (the pinned flight's
loopback link has no socket to signal), flies the benchmark scenario against a ``udpin`` endpoint
twice, with the signal count as the idle tick and with ``epoll_wait`` every tick; every byte the
vehicle sends, in order, and what it received are the same."""
from __future__ import annotations

import hashlib
import socket

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)
import pytest
from pymavlink.dialects.v20 import common as mavlink

from fcsim.config import load_vehicle
from fcsim.scenario import load_scenario
from fcsim.sitl_app import SitlApp, SitlOptions
from gcs_bridge import rx_signal
from gcs_bridge.bridge import _SIGNALLED
from gcs_bridge.transport import UdpInTransport
from tests.perf.test_bridge_bytes import SCENARIO, _gcs_script


def _fly(signals: bool) -> tuple[str, int, dict]:
    vehicle_end = UdpInTransport("127.0.0.1", 0)
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end],
                              scenario=load_scenario(SCENARIO), spins_per_frame=5))
    bridge = app.bridge
    if not signals:
        bridge._rx_signalled = False
        bridge._rx_idle_refresh()
    assert (bridge._rx_idle_poll is _SIGNALLED) is signals
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    gcs.bind(("127.0.0.1", 0))
    gcs.setblocking(False)
    script = _gcs_script(mavlink.MAVLink(None, srcSystem=255, srcComponent=190))
    digest = hashlib.sha256()
    counts = [0, 0]                    # sim frames, bytes received

    def after_frame(_sim) -> bool:
        while True:
            try:
                chunk = gcs.recv(65535)
            except BlockingIOError:
                break
            digest.update(chunk)
            counts[1] += len(chunk)
        for d in script.get(counts[0], ()):
            gcs.sendto(d, vehicle_end.local_address)
        counts[0] += 1
        return False

    try:
        app.sim.run(6.0, until=after_frame)
        rx = dict(bridge.stats().rx)
    finally:
        gcs.close()
        app.close()
    return digest.hexdigest(), counts[1], rx


@pytest.mark.udp
@pytest.mark.skipif(not rx_signal.supported(), reason="no signal-driven I/O here")
def test_the_signalled_idle_tick_sends_the_bytes_of_the_epoll_one():
    sha, nbytes, rx = _fly(True)
    assert nbytes > 15_000 and rx.get("PARAM_REQUEST_LIST") == 1 and rx.get("PING") == 1
    assert rx.get("MANUAL_CONTROL") == 20 and rx.get("HEARTBEAT", 0) >= 5
    assert (sha, nbytes, rx) == _fly(False)
