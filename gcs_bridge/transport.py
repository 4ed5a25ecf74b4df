"""Byte transports: the only code in fcsim that touches sockets (docs/architecture.md).

Every transport is non-blocking: :meth:`Transport.poll` drains whatever has
arrived (UDP datagrams or TCP/serial chunks) and returns at once, and
:meth:`Transport.send` never waits; bytes that cannot be written now are
dropped and counted (a GCS link is lossy anyway; the lockstep must never
stall on I/O, the pymavlink #610 / dronekit #864 complaints).

A transport that is one socket needing nothing but reads (UDP) also has ``fileno()``: when
every endpoint has one, the bridge asks ``epoll_wait(2)`` (``poll(2)`` off Linux) once per tick
whether anything arrived and skips the reads of an idle tick.

Serial and pty transports live in :mod:`gcs_bridge.serial_transport`.
"""
from __future__ import annotations

import errno
import socket
from typing import Protocol, runtime_checkable

from gcs_bridge.framing import crc_ok, datagram_frames

_RECV_SIZE = 65535
#: reads per poll: a read and the bridge's check of it (header, CRC) cost a few µs; 1024 a
#: tick (~100 000 datagrams/s at 100 Hz) drain the kernel queue before it overflows, which
#: would drop the next valid datagram, and bound the tick at a few ms
_MAX_READS_PER_POLL = 1024
#: receive buffer asked of the kernel for UDP (capped by net.core.rmem_max): room for a
#: burst to wait rather than be dropped by the kernel ahead of a valid command
_UDP_RCVBUF = 1 << 20
_TCP_RETRY_POLLS = 100             # reconnect attempt every N polls (1 s at 100 Hz)
_SOFT_ERRNOS = {errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED, errno.EINTR,
                errno.ENOBUFS, errno.EHOSTUNREACH, errno.ENETUNREACH}


@runtime_checkable
class Transport(Protocol):
    """A non-blocking byte link to one or more ground stations."""

    description: str
    dropped: int
    #: True when every poll item is one datagram of whole frames (UDP), False for a stream
    message_aligned: bool

    def poll(self) -> list[bytes]:
        """Everything received since the last call (datagrams or stream chunks); never blocks."""
        ...

    def send(self, data: bytes) -> None:
        """Queue ``data`` for sending; never blocks, never raises on a soft error."""
        ...

    def close(self) -> None:
        """Release the socket(s); later sends count as dropped, polls return nothing."""
        ...


class LoopbackTransport:
    """In-memory endpoint; :meth:`pair` makes two connected ends (tests, no sockets).

    Each ``send`` is one datagram, as on UDP (``message_aligned``); ``stream=True``
    makes the receiving end treat its input as a byte stream (TCP, serial)."""

    __slots__ = ("description", "dropped", "_inbox", "_peer", "sent", "message_aligned")

    def __init__(self, description: str = "loopback", stream: bool = False) -> None:
        self.description = description
        self.message_aligned = not stream
        self.dropped = 0
        self._inbox: list[bytes] = []
        self._peer: LoopbackTransport | None = None
        self.sent = 0

    @classmethod
    def pair(cls, stream: bool = False) -> tuple["LoopbackTransport", "LoopbackTransport"]:
        """Two connected in-memory ends: what one sends, the other polls."""
        a, b = cls("loopback:a", stream), cls("loopback:b", stream)
        a._peer, b._peer = b, a
        return a, b

    def poll(self) -> list[bytes]:
        """The datagrams the peer sent since the last call."""
        out, self._inbox = self._inbox, []
        return out

    def send(self, data: bytes) -> None:
        """Deliver ``data`` to the peer as one datagram (dropped when unpaired or closed)."""
        if self._peer is None:
            self.dropped += 1
            return
        self._peer._inbox.append(bytes(data))
        self.sent += 1

    def close(self) -> None:
        """Unpair: later sends are dropped."""
        self._peer = None


def _udp_socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setblocking(False)
    try:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _UDP_RCVBUF)
    except OSError:
        pass                        # best effort: the default buffer still works
    return s


def _drain_udp(sock: socket.socket) -> list[tuple[bytes, tuple[str, int]]]:
    out: list[tuple[bytes, tuple[str, int]]] = []
    for _ in range(_MAX_READS_PER_POLL):
        try:
            data, addr = sock.recvfrom(_RECV_SIZE)
        except BlockingIOError:
            break
        except OSError as e:
            # Linux reports an earlier ICMP port-unreachable on the next recv
            if e.errno in _SOFT_ERRNOS:
                continue
            raise
        out.append((data, addr))
    return out


def _is_mavlink(data: bytes) -> bool:
    """Whole frames with good CRCs: only such a sender may become the reply address."""
    spans = datagram_frames(data) if data else None
    return spans is not None and all(crc_ok(data[a:b]) for a, b in spans)


class _UdpTransport:
    """A non-blocking datagram socket that answers whoever last sent a MAVLink frame to it."""

    __slots__ = ("description", "dropped", "_sock", "peer")
    message_aligned = True          # one datagram = whole MAVLink frames

    def __init__(self, description: str, bind: tuple[str, int],
                 peer: tuple[str, int] | None) -> None:
        self.description = description
        self.dropped = 0
        self._sock = _udp_socket()
        self._sock.bind(bind)
        self.peer = peer

    @property
    def local_address(self) -> tuple[str, int]:
        return self._sock.getsockname()

    def fileno(self) -> int:
        """The socket's descriptor: readable exactly when :meth:`poll` has a datagram to return
        (the bridge waits on it to skip idle polls)."""
        return self._sock.fileno()

    def poll(self) -> list[bytes]:
        got = _drain_udp(self._sock)
        for data, addr in got:
            # answer whoever last sent a MAVLink frame; garbage from another address
            # (a flood) must not take the replies away from the ground station
            if addr != self.peer and _is_mavlink(data):
                self.peer = addr
        return [d for d, _ in got]

    def send(self, data: bytes) -> None:
        if self.peer is None:
            self.dropped += 1
            return
        try:
            self._sock.sendto(data, self.peer)
        except OSError:
            self.dropped += 1

    def close(self) -> None:
        self._sock.close()


class UdpOutTransport(_UdpTransport):
    """Sends to ``host:port`` (a GCS listening, e.g. QGC on 14550), from an
    ephemeral local port, and switches to the address a GCS actually sends
    from once one does (PX4 SITL behaviour)."""

    __slots__ = ()

    def __init__(self, host: str = "127.0.0.1", port: int = 14550,
                 bind: tuple[str, int] = ("0.0.0.0", 0)) -> None:
        super().__init__(f"udpout:{host}:{port}", bind, (host, port))


class UdpInTransport(_UdpTransport):
    """Binds ``host:port`` and replies to the last sender (a GCS in udpout mode)."""

    __slots__ = ()

    def __init__(self, host: str = "0.0.0.0", port: int = 14550) -> None:
        super().__init__(f"udpin:{host}:{port}", (host, port), None)


def _recv_stream(sock: socket.socket) -> tuple[list[bytes], bool]:
    """Drain a non-blocking stream socket; ``(chunks, still_open)``."""
    out: list[bytes] = []
    for _ in range(_MAX_READS_PER_POLL):
        try:
            data = sock.recv(_RECV_SIZE)
        except BlockingIOError:
            return out, True
        except OSError:
            return out, False
        if not data:
            return out, False
        out.append(data)
    return out, True


def _send_stream(sock: socket.socket, data: bytes) -> bool:
    """Best-effort non-blocking send of a whole packet; ``False`` if not all of it went."""
    try:
        return sock.send(data) == len(data)
    except OSError:
        return False


class TcpClientTransport:
    """Connects to a GCS listening on TCP (``tcp:HOST:PORT``); reconnects when the
    link drops, one non-blocking attempt every ``_TCP_RETRY_POLLS`` polls."""

    __slots__ = ("description", "dropped", "_addr", "_sock", "_connected", "_polls")
    message_aligned = False         # a byte stream: the bridge resynchronises on frames

    def __init__(self, host: str, port: int) -> None:
        self.description = f"tcp:{host}:{port}"
        self.dropped = 0
        self._addr = (host, port)
        self._sock: socket.socket | None = None
        self._connected = False
        self._polls = 0
        self._start_connect()

    def _start_connect(self) -> None:
        if self._sock is not None:
            self._sock.close()
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setblocking(False)
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        s.connect_ex(self._addr)
        self._sock, self._connected = s, False

    @property
    def connected(self) -> bool:
        """True once the TCP connection to the server is established."""
        return self._connected

    def poll(self) -> list[bytes]:
        """Received stream chunks; while not connected, checks the pending connect and retries
        every ``_TCP_RETRY_POLLS`` polls (and at once after a refusal or a closed peer)."""
        self._polls += 1
        s = self._sock
        if s is None:
            return []
        if not self._connected:
            err = s.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
            if err == 0:
                try:
                    s.getpeername()
                    self._connected = True
                except OSError:
                    pass
            if not self._connected:
                if (err != 0 and err not in (errno.EINPROGRESS, errno.EALREADY)) \
                        or self._polls % _TCP_RETRY_POLLS == 0:
                    self._start_connect()
                return []
        chunks, alive = _recv_stream(s)
        if not alive:
            self._start_connect()
        return chunks

    def send(self, data: bytes) -> None:
        """Send on the connection; dropped (counted) while not connected or when the socket
        buffer is full."""
        if self._sock is None or not self._connected or not _send_stream(self._sock, data):
            self.dropped += 1

    def close(self) -> None:
        """Close the connection; no reconnect after this."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None


class ClientBytes(bytes):
    """Bytes read from one client of a multi-client stream endpoint; ``client`` names it, so the
    bridge keeps one stream parser per client (two ground stations' frames never interleave)."""

    client: int = 0


def _from_client(data: bytes, client: int) -> ClientBytes:
    b = ClientBytes(data)
    b.client = client
    return b


class TcpServerTransport:
    """Listens on ``host:port`` (``tcpin:``, ArduPilot SITL's 5760 style); any number
    of clients, each receives every outgoing packet."""

    __slots__ = ("description", "dropped", "_listener", "_clients", "_client_ids", "_next_id")
    message_aligned = False

    def __init__(self, host: str = "0.0.0.0", port: int = 5760) -> None:
        self.description = f"tcpin:{host}:{port}"
        self.dropped = 0
        ls = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        ls.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        ls.bind((host, port))
        ls.listen(4)
        ls.setblocking(False)
        self._listener = ls
        self._clients: list[socket.socket] = []
        self._client_ids: list[int] = []     # one serial per accepted connection, never reused
        self._next_id = 1

    @property
    def local_address(self) -> tuple[str, int]:
        """The (host, port) the listener is bound to (port 0 in the spec: the one the OS chose)."""
        return self._listener.getsockname()

    @property
    def client_count(self) -> int:
        """Number of ground stations connected now."""
        return len(self._clients)

    def poll(self) -> list[bytes]:
        """Accept waiting clients, then return every client's received chunks; closed clients
        are dropped from the list."""
        while True:
            try:
                c, _ = self._listener.accept()
            except (BlockingIOError, OSError):
                break
            c.setblocking(False)
            c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._clients.append(c)
            self._client_ids.append(self._next_id)
            self._next_id += 1
        out: list[bytes] = []
        alive: list[socket.socket] = []
        ids: list[int] = []
        for c, cid in zip(self._clients, self._client_ids):
            chunks, ok = _recv_stream(c)
            out.extend(_from_client(d, cid) for d in chunks)
            if ok:
                alive.append(c)
                ids.append(cid)
            else:
                c.close()
        self._clients, self._client_ids = alive, ids
        return out

    def send(self, data: bytes) -> None:
        """Send ``data`` to every connected client (counted as dropped with none connected, or per
        client whose buffer is full)."""
        if not self._clients:
            self.dropped += 1
            return
        for c in self._clients:
            if not _send_stream(c, data):
                self.dropped += 1

    def close(self) -> None:
        """Close every client connection and the listener."""
        for c in self._clients:
            c.close()
        self._clients, self._client_ids = [], []
        self._listener.close()
