"""One real-socket test: pymavlink's own client (mavutil, MAVLink 2) against the
bridge over UDP on 127.0.0.1 with ephemeral ports, the QGC/MAVProxy topology
(vehicle udpout → client udpin).  Time is still the fake clock; loopback UDP
delivers synchronously on Linux, and every wait is bounded by a tick count."""
import gcs_bridge  # noqa: F401  (MAVLINK20=1 before mavutil)

import pytest
from pymavlink import mavutil

from fake_vehicle import FakeClock, FakeVehicle
from firmware_model.scheduler import Scheduler
from gcs_bridge.bridge import MavlinkBridge
from gcs_bridge.transport import UdpOutTransport

MAX_TICKS = 500


@pytest.mark.udp
def test_udp_smoke_pymavlink_client_connects_lists_params_and_arms():
    client = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255,
                                        source_component=190)
    port = client.port.getsockname()[1]
    clock = FakeClock()
    vehicle = FakeVehicle(clock)
    transport = UdpOutTransport("127.0.0.1", port, bind=("127.0.0.1", 0))
    bridge = MavlinkBridge(vehicle, [transport])
    sched = Scheduler(100, bridge.tasks())

    def pump(want, ticks=MAX_TICKS):
        for _ in range(ticks):
            clock.advance(10_000)
            sched.tick()
            while (m := client.recv_match(blocking=False)) is not None:
                if want(m):
                    return m
        raise AssertionError("not received within the tick budget")

    try:
        hb = pump(lambda m: m.get_type() == "HEARTBEAT")
        assert client.mavlink20() and hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
        client.target_system, client.target_component = 1, 1
        client.mav.param_request_list_send(1, 1)
        names = set()
        pump(lambda m: m.get_type() == "PARAM_VALUE" and (names.add(m.param_id) or
                                                          len(names) == m.param_count))
        assert names == {d.name for d in vehicle.params.defs()}
        client.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)   # answers our port
        ack = pump(lambda m: m.get_type() == "COMMAND_ACK")
        assert ack.command == 400 and ack.result == 0
        pump(lambda m: m.get_type() == "HEARTBEAT" and m.base_mode & 128)
        assert transport.peer[1] == port
        assert bridge.stats().bad_packets == 0
    finally:
        bridge.close()
        client.close()
