"""The bridge's receive and telemetry rows as closures (``MavlinkBridge.tasks()``: their idle
tick with the bridge's parts bound once) change no byte on a real UDP link: the scripted ground
station of tests/perf/test_bridge_bytes.py on a ``udpin`` endpoint, answering the vehicle's
mission item requests, with REQUEST_DATA_STREAM, a mission upload, a calibration's texts, a
second ground station taking the link over (a new address) and signing switched on mid-flight,
flown with the rows the closures and with the rows the methods (``tasks(shortcuts=False)``):
every datagram each ground station receives, frame by frame, and what the vehicle received,
are the same."""
from __future__ import annotations

import socket

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)
import pytest
from pymavlink.dialects.v20 import common as mavlink

from fcsim.config import load_vehicle
from fcsim.scenario import load_scenario
from fcsim.sitl_app import SitlApp, SitlOptions
from gcs_bridge import rx_signal
from gcs_bridge.bridge import _SIGNALLED, MavlinkBridge
from gcs_bridge.transport import UdpInTransport
from tests.perf.test_bridge_bytes import SCENARIO, _gcs_script

SECONDS = 7.0


def _sock() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    return s


def _fly(shortcuts: bool, monkeypatch) -> tuple[list, dict, dict]:
    tasks = MavlinkBridge.tasks
    monkeypatch.setattr(MavlinkBridge, "tasks",
                        lambda self, priorities=None: tasks(self, priorities, shortcuts=shortcuts))
    vehicle_end = UdpInTransport("127.0.0.1", 0)
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end],
                              scenario=load_scenario(SCENARIO), spins_per_frame=5))
    monkeypatch.setattr(MavlinkBridge, "tasks", tasks)
    bridge = app.bridge
    assert bridge._rx_idle_poll is _SIGNALLED
    gcs, other = _sock(), _sock()
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    script = _gcs_script(mav)
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True

    def pack(m) -> bytes:
        b = m.pack(mav)
        mav.seq = (mav.seq + 1) % 256
        return b

    extra = {
        250: [mavlink.MAVLink_request_data_stream_message(1, 1, 6, 10, 1)],
        280: [mavlink.MAVLink_mission_count_message(1, 1, 2, 0)],
        330: [mavlink.MAVLink_command_long_message(
            1, 1, mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 1, 0, 0, 0, 0, 0, 0)],
        520: [mavlink.MAVLink_setup_signing_message(1, 1, bytes(range(32)), 1_000)],
    }
    received: list[tuple[int, int, bytes]] = []
    frame = [0]

    def after_frame(_sim) -> bool:
        k = frame[0]
        for which, s in ((0, gcs), (1, other)):
            while True:
                try:
                    chunk = s.recv(65535)
                except BlockingIOError:
                    break
                received.append((k, which, chunk))
                for m in parser.parse_buffer(chunk) or ():
                    if m.get_type() == "MISSION_REQUEST_INT":     # the upload's next item
                        s.sendto(pack(mavlink.MAVLink_mission_item_int_message(
                            1, 1, m.seq, 3, 16, 0, 1, 0, 0, 0, 0, 473_977_000 + m.seq,
                            85_455_000, 10.0, 0)), vehicle_end.local_address)
        for d in script.get(k, ()):
            gcs.sendto(d, vehicle_end.local_address)
        for m in extra.get(k, ()):
            gcs.sendto(pack(m), vehicle_end.local_address)
        if k in (400, 500, 600):                 # a second ground station takes the link
            other.sendto(pack(mav.heartbeat_encode(mavlink.MAV_TYPE_GCS,
                                                   mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4)),
                         vehicle_end.local_address)
        frame[0] += 1
        return False

    try:
        app.sim.run(SECONDS, until=after_frame)
        rx = dict(bridge.stats().rx)
        tx = dict(bridge.stats().tx)
    finally:
        gcs.close()
        other.close()
        app.close()
    return received, rx, tx


@pytest.mark.udp
@pytest.mark.skipif(not rx_signal.supported(), reason="no signal-driven I/O here")
def test_the_row_closures_send_the_bytes_of_the_method_rows_on_udp(monkeypatch):
    got, rx, tx = _fly(True, monkeypatch)
    assert rx.get("MISSION_ITEM_INT") == 2 and rx.get("REQUEST_DATA_STREAM") == 1
    assert rx.get("SETUP_SIGNING") == 1 and rx.get("PARAM_REQUEST_LIST") == 1
    assert tx.get("MISSION_ACK") == 1 and tx.get("STATUSTEXT", 0) >= 2
    assert {w for _, w, _ in got} == {0, 1}                  # both ground stations were served
    assert any(c[2] & 1 for k, _, c in got if k > 530)      # signed frames after the key
    ref = _fly(False, monkeypatch)
    assert len(got) == len(ref[0])
    for a, b in zip(got, ref[0]):
        assert a == b, (a[:2], b[:2])
    assert (rx, tx) == ref[1:]
