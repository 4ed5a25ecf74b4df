"""Endpoint strings → transports, and SITL-style instance numbering.

Grammar (MAVProxy/pymavlink spelling)::

    udpout:HOST:PORT      send to a listening GCS (default 127.0.0.1:14550)
    udpin:HOST:PORT       bind and answer the last sender
    tcp:HOST:PORT         connect to a GCS listening on TCP
    tcpin:HOST:PORT       listen for GCS connections (ArduPilot SITL 5760)
    serial:DEVICE:BAUD    a real serial port, e.g. serial:/dev/ttyUSB0:57600
    pty:BAUD              a pseudo-terminal pair; its slave path is in ``description``

Instance ``-I N`` (ArduPilot ``sim_vehicle.py``: "adds 10*instance to all port
numbers"; PX4 ``MAV_SYS_ID = instance + 1``) → :func:`instance_ports`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from gcs_bridge.serial_transport import PtyTransport, SerialTransport
from gcs_bridge.transport import (
    TcpClientTransport, TcpServerTransport, Transport, UdpInTransport, UdpOutTransport,
)

DEFAULT_GCS_PORT = 14550
DEFAULT_API_PORT = 14540
DEFAULT_TCP_PORT = 5760
PORT_STEP_PER_INSTANCE = 10
_GRAMMAR = "udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT, " \
           "serial:DEVICE:BAUD or pty:BAUD"


@dataclass(frozen=True, slots=True)
class EndpointSpec:
    """A parsed endpoint string (not yet opened)."""

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def open(self) -> Transport:
        """Create the transport (sockets are bound/connected here, non-blocking)."""
        return _OPENERS[self.kind](self)


@dataclass(frozen=True, slots=True)
class InstancePorts:
    """Ports and system id of SITL instance ``N``."""

    instance: int
    sysid: int
    gcs_port: int        # udpout target, QGC/MAVProxy (14550 + 10 N)
    api_port: int        # udpout target, MAVSDK/offboard (14540 + 10 N)
    tcp_port: int        # tcpin listener (5760 + 10 N)


def instance_ports(instance: int) -> InstancePorts:
    """Ports offset by 10·N and sysid N + 1 for instance ``N`` (0..24)."""
    if isinstance(instance, bool) or not isinstance(instance, int) or not 0 <= instance <= 24:
        raise ValueError(f"instance -I {instance!r}: must be an integer in 0..24 "
                         f"(sysid N+1 and ports +10·N must stay valid)")
    off = PORT_STEP_PER_INSTANCE * instance
    return InstancePorts(instance, instance + 1, DEFAULT_GCS_PORT + off,
                         DEFAULT_API_PORT + off, DEFAULT_TCP_PORT + off)


def _port(text: str, spec: str) -> int:
    try:
        p = int(text)
    except ValueError:
        p = -1
    if not 0 < p < 65536:
        raise ValueError(f"endpoint {spec!r}: port {text!r} is not an integer in 1..65535")
    return p


def _baud(text: str, spec: str) -> int:
    try:
        b = int(text)
    except ValueError:
        b = -1
    if b <= 0:
        raise ValueError(f"endpoint {spec!r}: baud {text!r} is not a positive integer")
    return b


def parse_endpoint(spec: str) -> EndpointSpec:
    """Parse one endpoint string; one-line ``ValueError`` naming the string if bad."""
    if not isinstance(spec, str) or ":" not in spec:
        raise ValueError(f"endpoint {spec!r}: expected one of {_GRAMMAR}")
    kind, rest = spec.split(":", 1)
    if kind in ("udpout", "udpin", "tcp", "tcpin"):
        host, sep, port = rest.rpartition(":")
        if not sep or not host:
            raise ValueError(f"endpoint {spec!r}: expected {kind}:HOST:PORT")
        return EndpointSpec(kind, host=host, port=_port(port, spec))
    if kind == "serial":
        device, sep, baud = rest.rpartition(":")
        if not sep or not device:
            raise ValueError(f"endpoint {spec!r}: expected serial:DEVICE:BAUD")
        return EndpointSpec(kind, device=device, baud=_baud(baud, spec))
    if kind == "pty":
        return EndpointSpec(kind, baud=_baud(rest, spec))
    raise ValueError(f"endpoint {spec!r}: unknown kind {kind!r}, expected one of {_GRAMMAR}")


def open_endpoint(spec: str) -> Transport:
    """``parse_endpoint(spec).open()``."""
    return parse_endpoint(spec).open()


_OPENERS: dict[str, Callable[[EndpointSpec], Transport]] = {
    "udpout": lambda s: UdpOutTransport(s.host, s.port),
    "udpin": lambda s: UdpInTransport(s.host, s.port),
    "tcp": lambda s: TcpClientTransport(s.host, s.port),
    "tcpin": lambda s: TcpServerTransport(s.host, s.port),
    "serial": lambda s: SerialTransport(s.device, s.baud),
    "pty": lambda s: PtyTransport(s.baud),
}
