import os

import pytest

from gcs_bridge.endpoints import EndpointSpec, instance_ports, parse_endpoint
from gcs_bridge.serial_transport import PtyTransport


@pytest.mark.parametrize("text, spec", [
    ("udpout:127.0.0.1:14550", EndpointSpec("udpout", host="127.0.0.1", port=14550)),
    ("udpin:0.0.0.0:14551", EndpointSpec("udpin", host="0.0.0.0", port=14551)),
    ("tcp:localhost:5760", EndpointSpec("tcp", host="localhost", port=5760)),
    ("tcpin:0.0.0.0:5760", EndpointSpec("tcpin", host="0.0.0.0", port=5760)),
    ("serial:/dev/ttyUSB0:57600", EndpointSpec("serial", device="/dev/ttyUSB0", baud=57600)),
    ("pty:57600", EndpointSpec("pty", baud=57600)),
])
def test_endpoints_parse_valid(text, spec):
    assert parse_endpoint(text) == spec


@pytest.mark.parametrize("text", ["", "udp", "udpout:127.0.0.1", "udpout:127.0.0.1:99999",
                                  "tcp::80", "serial:/dev/ttyS0:fast", "pty:", "carrier:pigeon:1",
                                  "udpin:host:port"])
def test_endpoints_parse_garbage_one_line_error(text):
    with pytest.raises(ValueError) as e:
        parse_endpoint(text)
    msg = str(e.value)
    assert "\n" not in msg and repr(text) in msg


def test_endpoints_instance_ports():
    p = instance_ports(2)
    assert (p.sysid, p.gcs_port, p.api_port, p.tcp_port) == (3, 14570, 14560, 5780)
    assert instance_ports(0).sysid == 1
    with pytest.raises(ValueError, match="instance"):
        instance_ports(-1)


def test_endpoints_pty_round_trip_non_blocking():
    t = PtyTransport(57600)
    try:
        assert t.poll() == []                     # nothing there: returns at once
        fd = os.open(t.slave_path, os.O_RDWR | os.O_NOCTTY)
        try:
            t.send(b"\xfd\x01\x02")
            assert os.read(fd, 16) == b"\xfd\x01\x02"
            os.write(fd, b"\xfe\x09")
            assert b"".join(t.poll()) == b"\xfe\x09"
        finally:
            os.close(fd)
    finally:
        t.close()
