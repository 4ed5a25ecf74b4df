"""MavlinkBridge: the vehicle's MAVLink 2 face, run *inside* the lockstep as
firmware tasks (docs/architecture.md; ArduPilot ``GCS::update_receive /
update_send``).

* One packing ``MAVLink`` object (sysid/compid, one sequence counter): every
  outgoing message is packed once (gcs_bridge/wire_pack.py: pymavlink's bytes) and
  the bytes go to every endpoint and the tlog; the frames one task sends in a tick
  leave together at its end, one datagram (or stream write) per endpoint.  Each endpoint has its own receiver (gcs_bridge/framing.py): UDP is
  parsed per datagram (a datagram that is not whole valid frames is dropped
  whole, counted, without a byte scan), streams resynchronise on the next good
  frame; any receiver exception resets that receiver, counted.
* An idle receive tick (UDP endpoints only) is one ``epoll_wait`` over their sockets, or, with
  ``SIGIO`` asked for on them (gcs_bridge/rx_signal.py, in the main thread), one compare of the
  signal count: ``epoll_wait`` runs only when a signal came or the last tick read.
* The receive work per tick is bounded: a datagram is checked (header, CRC) as
  it is read, at most ``_MAX_READS_PER_POLL`` a tick, and garbage is dropped there;
  the frames that pass wait in order in a bounded backlog (the oldest dropped when
  it overflows) and are decoded and dispatched within ``rx_budget_us`` of wall
  time (when the composition root hands in a wall clock), the endpoints taking
  turns.  Drops are reported once per burst in a STATUSTEXT and kept in
  :class:`BridgeStats`.
* Incoming messages are dispatched through one dict ``type → handler``.  A
  handler that raises is counted and never stops the loop
  (mavlink.io/en/guide/serialization.html).  Unknown types are counted, not logged.
* Tasks (``TASKS``, a data table): rx at the loop rate before control,
  telemetry at the loop rate after control, heartbeat at 1 Hz on its own row
  (never starved by telemetry), parameter stream at 50 Hz.
"""
from __future__ import annotations

import select
from collections import deque
from dataclasses import dataclass
from functools import partial
from typing import Callable, Mapping, Sequence

from pymavlink.dialects.v20 import common as mavlink

from firmware_model.scheduler import Task
from firmware_model.vehicle_api import VehicleApi
from gcs_bridge import identity, rx_signal, wire_pack
from gcs_bridge.codec import ParamEncoding, encode_text
from gcs_bridge.command_protocol import CommandProtocol
from gcs_bridge.framing import DatagramReceiver, RxCounters, StreamReceiver
from gcs_bridge.heartbeat import heartbeat_of_state
from gcs_bridge.link_protocol import LinkProtocol
from gcs_bridge.log_protocol import LogProtocol
from gcs_bridge.mission_protocol import MissionProtocol
from gcs_bridge.param_protocol import ParamProtocol
from gcs_bridge.setpoint_protocol import SetpointProtocol
from gcs_bridge.signing import MavSigning
from gcs_bridge.streams import STREAMS, StreamScheduler
from gcs_bridge.telemetry import TelemetryContext
from gcs_bridge.tlog import TlogWriter
from gcs_bridge.transport import Transport
from gcs_bridge.wire_pack import Frame, pack as _pack_frame

STATUSTEXT_LEN = 50
STATUSTEXT_REPEAT_US = 1_000_000
#: wall µs of receive work per tick (of a 10 ms frame at 100 Hz) when a wall clock is given
RX_BUDGET_US = 2_000
#: datagrams (or stream chunks) decoded per tick per link without a wall clock (lockstep runs)
RX_MAX_PER_TICK = 100_000
#: checked datagrams (or stream chunks) waiting per link; beyond, the oldest are dropped, counted
RX_BACKLOG_MAX = 20_000
#: a burst of drops is reported once, after this much sim time without drops ...
DROP_BURST_QUIET_US = 1_000_000
#: ... or every this often while it lasts
DROP_BURST_REPORT_US = 10_000_000
#: the largest datagram the frames of one tick are gathered into (an Ethernet MTU's UDP payload
#: with room to spare: no IP fragmentation on a LAN)
MAX_DATAGRAM_BYTES = 1400
LOOP = 0  # rate placeholder in TASKS: the bridge's loop_rate_hz

# name, method, rate_hz (LOOP = loop rate), budget_us, priority.  Priorities put rx
# before every firmware task (which use small non-negative numbers) and the senders
# after them; the composition root may override them with ``tasks(priorities=...)``.
#: telemetry ticks between checks for a heartbeat-worthy status change (5 = 50 ms at 100 Hz)
STATUS_CHECK_EVERY = 5
_NOT_SEEN = object()        # no home object looked at yet (None is a home state: no home)
#: messages after which the next telemetry tick checks the status at once
_STATE_CHANGING = frozenset(("COMMAND_LONG", "COMMAND_INT", "SET_MODE"))

TASKS: tuple[tuple[str, str, int, int, int], ...] = (
    ("gcs_rx",        "rx_task",           LOOP, 500, -100),
    ("gcs_telemetry", "telemetry_task",    LOOP, 500, 1000),
    ("gcs_heartbeat", "heartbeat_task",       1, 100, 1001),
    ("gcs_params",    "param_stream_task",   50, 300, 1002),
)


@dataclass(frozen=True, slots=True)
class BridgeStats:
    """Counters since construction (copies; safe to keep)."""

    rx: Mapping[str, int]            # messages in per type (valid packets)
    tx: Mapping[str, int]            # messages out per type
    bad_packets: int                 # BAD_DATA from the parsers + parser exceptions
    unknown: Mapping[str, int]       # received types without a handler
    handler_errors: int              # handler/builder exceptions caught
    dropped: int                     # packets a transport could not send, poll errors
    refused_unsigned: int = 0        # commands refused for a missing/bad signature (signing on)
    rx_dropped_datagrams: int = 0    # datagrams dropped whole (not valid frames; backlog overflow)
    rx_dropped_bytes: int = 0        # their bytes, and stream bytes skipped while resynchronising
    rx_backlog_dropped: int = 0      # plausible datagrams dropped because the backlog overflowed
    rx_drop_reports: int = 0         # STATUSTEXTs sent about drops (one per burst)


#: stream parsers kept per client of a multi-client endpoint (the oldest goes first)
MAX_CLIENT_PARSERS = 64


class _Link:
    __slots__ = ("transport", "parser", "counters", "rx", "backlog", "overflow", "client_rx")

    def __init__(self, transport: Transport, parser: mavlink.MAVLink) -> None:
        self.transport = transport
        self.counters = RxCounters()
        self.backlog: deque[bytes] = deque()
        self.overflow = 0
        self.reset(parser)

    def reset(self, parser: mavlink.MAVLink) -> None:
        """A new parser (after an exception); the counters are kept."""
        self.parser = parser
        aligned = getattr(self.transport, "message_aligned", False)
        cls = DatagramReceiver if aligned else StreamReceiver
        self.rx = cls(parser.decode, self.counters)
        self.client_rx: dict[int, StreamReceiver] = {}

    def rx_for(self, chunk: bytes):
        """The receiver for ``chunk``: the link's own, or (bytes of one client of a ``tcpin``
        endpoint) that client's stream parser, so clients' partial frames never interleave."""
        client = getattr(chunk, "client", None)
        if client is None:
            return self.rx
        rx = self.client_rx.get(client)
        if rx is None:
            if len(self.client_rx) >= MAX_CLIENT_PARSERS:
                del self.client_rx[next(iter(self.client_rx))]
            rx = self.client_rx[client] = StreamReceiver(self.parser.decode, self.counters)
        return rx


def _idle_poller(links: Sequence[_Link]):
    """A readiness set over the links' sockets (``epoll`` on Linux, else ``poll``; its
    ``poll(0)`` is empty when nothing arrived) when every link is a socket that only needs
    reading (``fileno()``: UDP), so that an idle tick costs one system call; None when any
    transport must be polled every tick (TCP accepts and reconnects, serial, loopback)."""
    filenos = [getattr(link.transport, "fileno", None) for link in links]
    if not links or None in filenos:
        return None
    if hasattr(select, "epoll"):
        p, flag = select.epoll(), select.EPOLLIN
    elif hasattr(select, "poll"):
        p, flag = select.poll(), select.POLLIN
    else:
        return None
    try:
        for fileno in filenos:
            p.register(fileno(), flag)
    except (OSError, ValueError):
        if hasattr(p, "close"):
            p.close()
        return None
    return p


#: ``_rx_idle_poll`` while the idle receive tick is the signal count's compare (gcs_bridge/rx_signal.py)
_SIGNALLED = object()
_thread_ident = rx_signal.threading.get_ident


def _idle_wait(poller):
    """``poller``'s wait without blocking, as a call without arguments that is truthy when a
    socket has a datagram: ``epoll.poll(0, 1)`` (one event is enough to know; without
    ``maxevents`` CPython allocates room for 1023 events per call), ``poll.poll(0)``."""
    if poller is None:
        return None
    if hasattr(select, "epoll") and isinstance(poller, select.epoll):
        return partial(poller.poll, 0, 1)
    return partial(poller.poll, 0)


class MavlinkBridge:
    """See the module docstring.

    Parameters
    ----------
    api : VehicleApi
        The flight software (all times come from ``api.now_us()``).
    endpoints : list of Transport
    sysid, compid : int
        1/1 (MAV_COMP_ID_AUTOPILOT1) by default; sysid N+1 for instance N.
    tlog : TlogWriter, optional
        Receives every packet in and out.
    persist : callable
        Called after every accepted PARAM_SET and on PREFLIGHT_STORAGE write.
    loop_rate_hz : int
        The scheduler's base rate (rx/telemetry tasks run at it).
    param_encoding : ParamEncoding
        C_CAST (default; mavlink.io/en/services/parameter.html "Parameter Encoding") or BYTEWISE; advertised in AUTOPILOT_VERSION.
    reload : callable, optional
        PREFLIGHT_STORAGE read (p1 = 0); UNSUPPORTED without it.
    epoch_us : int
        Unix µs at boot for SYSTEM_TIME (0 = unknown, the common.xml convention).
    signing : MavSigning, optional
        MAVLink 2 signing (gcs_bridge/signing.py); off unless it holds a key or a
        SETUP_SIGNING arrives.
    inject_failure : callable(unit, type, instance) -> bool, optional
        MAV_CMD_INJECT_FAILURE (420); UNSUPPORTED without it or when it returns False.
    log_dir : path, optional
        Directory of the ``*.tlog`` files offered for log download (LOG_REQUEST_LIST);
        without it the vehicle answers that it has no logs.
    wall_us : callable() -> int, optional
        A wall-clock µs reader (``fcsim.pacing.Stopwatch``) for the receive budget; without
        it (lockstep runs) each tick decodes up to ``RX_MAX_PER_TICK`` datagrams per link.
    rx_budget_us : int
        Wall µs of receive work per tick when ``wall_us`` is given.
    rx_signals : bool
        With only UDP endpoints, ask the kernel for ``SIGIO`` on their sockets
        (gcs_bridge/rx_signal.py) so that an idle receive tick in the main thread is one
        compare; False, or where that cannot be done, every idle tick asks ``epoll``.
    """

    def __init__(self, api: VehicleApi, endpoints: Sequence[Transport], *, sysid: int = 1,
                 compid: int = mavlink.MAV_COMP_ID_AUTOPILOT1, tlog: TlogWriter | None = None,
                 persist: Callable[[], object] = lambda: None, loop_rate_hz: int = 100,
                 param_encoding: ParamEncoding = ParamEncoding.C_CAST,
                 reload: Callable[[], object] | None = None, epoch_us: int = 0,
                 signing: MavSigning | None = None,
                 inject_failure: Callable[[int, int, int], bool] | None = None,
                 log_dir=None,
                 wall_us: Callable[[], int] | None = None,
                 rx_budget_us: int = RX_BUDGET_US, rx_signals: bool = True) -> None:
        if not 1 <= sysid <= 255 or not 1 <= compid <= 255:
            raise ValueError(f"MavlinkBridge: sysid {sysid} / compid {compid} must be in 1..255")
        if isinstance(loop_rate_hz, bool) or not isinstance(loop_rate_hz, int) or loop_rate_hz <= 0:
            raise ValueError(f"MavlinkBridge: loop_rate_hz must be a positive int, got "
                             f"{loop_rate_hz!r}")
        self._api = api
        self.sysid, self.compid = sysid, compid
        self.loop_rate_hz = loop_rate_hz
        self._mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.signing = signing if signing is not None else MavSigning(epoch_us=epoch_us)
        self.signing.attach(self._mav)
        self._sign_state = self.signing.state      # pymavlink's MAVLinkSigning (shared)
        self._links = [_Link(t, self._new_parser()) for t in endpoints]
        self._idle_poller = _idle_poller(self._links)
        self._idle_wait = _idle_wait(self._idle_poller)
        # SIGIO on the sockets (gcs_bridge/rx_signal.py): the signal count the last real idle
        # wait saw (None: ask epoll on the next tick: the first, and after any tick that read)
        self._rx_signalled = (rx_signals and self._idle_poller is not None
                              and rx_signal.arm(l.transport.fileno() for l in self._links))
        self._rx_seen: int | None = None
        self._waiting = False                 # a backlog holds datagrams for the next tick
        self._wall_us = wall_us
        self.rx_budget_us = rx_budget_us
        self._burst: tuple[int, int, int, int] | None = None   # (t0, datagrams0, bytes0, last drop)
        self._burst_seen = (0, 0)
        self._burst_reported_us = 0
        self._drop_reports = 0
        self._tlog = tlog
        self._out: list[bytes] | None = None     # frames of the running task's tick
        self._out_buf: list[bytes] = []
        self._out_len = 0
        self._rx: dict[str, int] = {}
        self._tx: dict[str, int] = {}
        self._unknown: dict[str, int] = {}
        self._bad = 0
        self._errors = 0
        self._dropped = 0
        self._text_id = 0
        self._recent_text: dict[str, int] = {}
        self._hb_key: tuple | None = None
        self._hb_state: tuple | None = None    # a heartbeat_state() whose key is _hb_key
        self._status_tick = -1
        self._home_key: tuple | None = None
        self._home_seen: object = _NOT_SEEN    # the home object the key was taken from
        # builders, commands and the mission protocol encode Frames (gcs_bridge/wire_pack.py):
        # no pymavlink message object per outgoing message, the same bytes
        self.ctx = TelemetryContext(api, wire_pack.FrameEncoder(self._mav), sysid=sysid,
                                    compid=compid,
                                    capabilities=identity.capabilities(param_encoding),
                                    epoch_us=epoch_us)
        # the telemetry tick's builders encode payload bytes into this context (_send_due)
        self._payload_ctx = TelemetryContext(api, wire_pack.PayloadEncoder(self._mav),
                                             sysid=sysid, compid=compid,
                                             capabilities=self.ctx.capabilities,
                                             state_reader=getattr(api, "sys_status_state",
                                                                  None),
                                             epoch_us=epoch_us)
        self._wire: tuple[tuple, ...] | None = None    # _wire_rows(), on the first fast busy tick
        self._api_outbox = getattr(api, "outbox", None)    # see telemetry_task
        self._api_quiet = (getattr(api, "outbox_quiet", None) if self._api_outbox is not None
                           else None)
        self.reference = False
        self.streams = StreamScheduler(STREAMS, api.now_us())
        send, say = self.send, self.statustext
        self.commands = CommandProtocol(api, self.ctx, self.streams, send, say,
                                        persist=persist, reload=reload,
                                        inject_failure=inject_failure)
        self.params = ParamProtocol(api.params, self._mav, send, say, sysid=sysid,
                                    compid=compid, persist=persist, encoding=param_encoding)
        self._param_queue = self.params.queue
        self.mission = MissionProtocol(api, self.ctx, send, say)
        self.setpoints = SetpointProtocol(api, sysid=sysid, compid=compid)
        self.link = LinkProtocol(api, self._mav, self.streams, send, sysid=sysid, compid=compid)
        self.logs = LogProtocol(log_dir, self._mav, send, sysid=sysid, compid=compid,
                                loop_rate_hz=loop_rate_hz,
                                before_read=tlog.flush if tlog is not None else lambda: None,
                                writing=tlog.path if tlog is not None and isinstance(tlog.path, str) and tlog.path
                                else None, say=say)
        # the per-tick jobs after the streams, bound once (no tuple of bound methods per tick):
        # mission progress, then log download
        self._jobs = (self.mission.report, self.logs.stream)
        self._handlers: dict[str, Callable[[object], None]] = {
            "HEARTBEAT": self.link.handle_heartbeat,
            "TIMESYNC": self.link.handle_timesync,
            "PING": self.link.handle_ping,
            "REQUEST_DATA_STREAM": self.link.handle_request_data_stream,
            "FILE_TRANSFER_PROTOCOL": self.link.handle_ftp,
            "COMMAND_LONG": self.commands.handle_command_long,
            "COMMAND_INT": self.commands.handle_command_int,
            "SET_MODE": self.commands.handle_set_mode,
            **self.logs.handlers,
            "PARAM_REQUEST_LIST": self.params.handle_request_list,
            "PARAM_REQUEST_READ": self.params.handle_request_read,
            "PARAM_SET": self.params.handle_set,
            "SET_ATTITUDE_TARGET": self.setpoints.handle_set_attitude_target,
            "MANUAL_CONTROL": self.setpoints.handle_manual_control,
            "RC_CHANNELS_OVERRIDE": self.setpoints.handle_rc_override,
            "SETUP_SIGNING": lambda m: self.signing.handle_setup_signing(m, sysid, compid),
            **self.mission.handlers,
        }

    def _new_parser(self) -> mavlink.MAVLink:
        p = mavlink.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        p.robust_parsing = True
        self.signing.attach(p)       # one shared signing state: keys, replay timestamps
        return p

    @property
    def reference(self) -> bool:
        """True: the readable paths (every message a Frame through :meth:`send`, every check
        of the telemetry tick made each tick); False (the default): the fast ones, which send
        the same bytes (tests/bridge/test_tick_paths.py, tests/perf/test_bridge_paths.py)."""
        return self._reference

    @reference.setter
    def reference(self, on: bool) -> None:
        self._reference = bool(on)
        self._outbox = None if on else self._api_outbox
        self._rx_idle_refresh()
        self._quiet = None if on else self._api_quiet

    # -- output -------------------------------------------------------------------------
    def send(self, msg) -> None:
        """Pack ``msg`` once; the bytes go to every endpoint and the tlog.

        Inside a bridge task the frames of the tick are gathered and leave together at its
        end, whole frames in one datagram of at most ``MAX_DATAGRAM_BYTES`` (what ArduPilot's
        UDP links and PX4's mavlink module send too; every MAVLink parser reads a datagram as
        a byte stream), so that a tick costs one ``sendto`` per endpoint rather than one per
        message. Outside a task the bytes leave at once."""
        mav = self._mav
        buf = _pack_frame(msg, mav)
        mav.seq = (mav.seq + 1) % 256
        out = self._out
        if out is None:
            self._transmit(buf)
        else:
            if out and self._out_len + len(buf) > MAX_DATAGRAM_BYTES:
                self._flush()
            out.append(buf)
            self._out_len += len(buf)
        if self._tlog is not None:
            self._tlog.write(self._api.now_us(), buf)
        t = msg.cls.msgname if type(msg) is Frame else msg.get_type()   # Frame: no call
        self._tx[t] = self._tx.get(t, 0) + 1

    def _transmit(self, data: bytes) -> None:
        for link in self._links:
            try:
                link.transport.send(data)
            except Exception:
                self._dropped += 1

    def _flush(self) -> None:
        """Send the frames gathered in this tick (one datagram per endpoint)."""
        out = self._out
        if out:
            data = out[0] if len(out) == 1 else b"".join(out)
            out.clear()
            self._out_len = 0
            self._transmit(data)

    def _in_tick(self, body: Callable[[], None]) -> None:
        """Run a task's body with its sends gathered, and send them at its end."""
        out = self._out = self._out_buf
        try:
            body()
        finally:
            if out:
                self._flush()
            self._out = None

    def statustext(self, severity: int, text: str) -> None:
        """STATUSTEXT, split into 50-char chunks with an id when longer (common.xml).

        The same text within ``STATUSTEXT_REPEAT_US`` is sent once: a refusal is
        reported both by the command handler (with the outcome's reason) and by the
        commander's own operator message, and a GCS retrying a refused request
        would otherwise flood the operator's message list.
        """
        now = self._api.now_us()
        last = self._recent_text.get(text)
        if last is not None and now - last < STATUSTEXT_REPEAT_US:
            return
        if len(self._recent_text) > 64:
            self._recent_text = {t: u for t, u in self._recent_text.items()
                                 if now - u < STATUSTEXT_REPEAT_US}
        self._recent_text[text] = now
        raw = encode_text(text)
        if len(raw) <= STATUSTEXT_LEN:
            self.send(self._mav.statustext_encode(severity, raw))
            return
        self._text_id = self._text_id % 65535 + 1
        chunks = [raw[i:i + STATUSTEXT_LEN] for i in range(0, len(raw), STATUSTEXT_LEN)]
        if len(chunks[-1]) == STATUSTEXT_LEN:
            chunks.append(b"")       # the last chunk must carry the terminator
        for seq, c in enumerate(chunks):
            self.send(self._mav.statustext_encode(severity, c, self._text_id, seq))

    # -- tasks --------------------------------------------------------------------------
    def tasks(self, priorities: Mapping[str, int] | None = None, *,
              shortcuts: bool = True) -> tuple[Task, ...]:
        """Task rows for the firmware scheduler (rates divide ``loop_rate_hz``).

        With ``shortcuts`` (the default) the receive and telemetry rows are the closures of
        :meth:`_rx_row` and :meth:`_telemetry_row`: their idle tick (most frames) made with the
        bridge's parts bound once, anything else handed to :meth:`rx_task` /
        :meth:`telemetry_task`; False: those methods themselves (the same bytes,
        tests/perf/test_link11_rows.py)."""
        fast = {"rx_task": self._rx_row, "telemetry_task": self._telemetry_row} if shortcuts else {}
        rows = []
        for name, method, rate, budget, prio in TASKS:
            r = self.loop_rate_hz if rate == LOOP else rate
            if self.loop_rate_hz % r:
                r = self.loop_rate_hz  # e.g. a 40 Hz loop: stream params every tick
            if priorities and name in priorities:
                prio = priorities[name]
            fn = fast[method]() if method in fast else getattr(self, method)
            rows.append(Task(name, fn, r, budget, prio))
        return tuple(rows)

    def _telemetry_row(self) -> Callable[[], None]:
        """The telemetry row: :meth:`telemetry_task`'s quiet tick, and the heartbeat check's
        quiet tick (every ``STATUS_CHECK_EVERY``-th: the state compared with the last one looked
        at), with the streams table, the mission and log protocols, the vehicle and the tlog
        bound once (none is ever replaced), the rest of the tick through
        :meth:`telemetry_task` (the tick after a state-changing message, a log download, the
        readable paths, a vehicle without ``outbox_quiet``) or, when the vehicle said it is not
        quiet, through the rest of it (:meth:`_telemetry_outbox`): ``outbox_quiet`` and the
        heartbeat state are asked once a tick, as the method asks them."""
        bridge, streams, mission, logs, tlog = self, self.streams, self.mission, self.logs, \
            self._tlog
        tick_task, after_quiet = self.telemetry_task, self._telemetry_outbox
        check_every = STATUS_CHECK_EVERY
        api = self._api

        def gcs_telemetry() -> None:
            quiet = bridge._quiet
            if quiet is not None:
                tick = bridge._status_tick + 1
                if tick and logs.transfer is None:
                    try:
                        q = quiet(streams.next_due_us, bridge._home_seen, mission.reported_current)
                        if q and tick == check_every:
                            # the heartbeat check's tick (every 5th): quiet too when the state
                            # is the last one looked at, as telemetry_task asks it
                            q = api.heartbeat_state() == bridge._hb_state
                            tick = 0
                    except Exception:
                        q = False                # the outbox path meets (and counts) it
                    if q:
                        bridge._status_tick = tick      # the quiet tick
                        if tlog is not None and tlog.pending:
                            tlog.flush()         # what rx logged this frame, as every tick
                        return
                    after_quiet()                # asked once: the rest of telemetry_task
                    return
            tick_task()

        return gcs_telemetry

    def _rx_row(self) -> Callable[[], None]:
        """The receive row: :meth:`rx_task`'s signalled idle tick (no ``SIGIO`` since the last
        real wait, in the main thread, an unsigned link) with the signing state and the mission
        protocol bound once, anything else through :meth:`rx_task` (which looks again: the same
        compares, then its own path)."""
        bridge, sign_state, mission = self, self._sign_state, self.mission
        rx_task, signalled, mission_poll = self.rx_task, _SIGNALLED, self._mission_poll

        def gcs_rx() -> None:
            if (bridge._rx_idle_poll is signalled and sign_state.secret_key is None
                    and rx_signal.count == bridge._rx_seen
                    and _thread_ident() == rx_signal.MAIN_THREAD):
                if mission.upload is not None:
                    mission_poll()
                return
            rx_task()

        return gcs_rx

    def rx_task(self) -> None:
        """Drain every endpoint, decode within the budget and dispatch; then drop reports
        and the mission retry timer (the replies leave at the end of the tick)."""
        poll = self._rx_idle_poll
        if poll is not None and self._sign_state.secret_key is None:
            # the idle tick of an unsigned link: nothing read, nothing sent, so the signing
            # timestamp nothing reads need not move (the next tick that reads or signs
            # brings it to sim time first: the same value, it only ever takes the maximum);
            # the mission upload's retry timer runs only while an upload does
            if poll is _SIGNALLED:
                # no SIGIO since the last real wait found nothing (Python has run the handler
                # of any signal before this line, in the main thread): nothing arrived
                n = rx_signal.count
                if n == self._rx_seen and _thread_ident() == rx_signal.MAIN_THREAD:
                    if self.mission.upload is not None:
                        self._mission_poll()
                    return
                self._rx_seen = n                # the epoll wait below looks
            elif not poll():
                if self.mission.upload is not None:
                    self._mission_poll()
                return
        now = self._api.now_us()
        self.signing.tick(now)
        idle = self._idle_poller
        if (idle is not None and not self._waiting and self._burst is None
                and not self._idle_wait()):
            # the idle tick: no socket has a datagram, nothing waits, no drop burst to
            # report (one epoll_wait(2) call instead of a failed recvfrom per endpoint)
            try:
                self.mission.poll()
            except Exception:
                self._errors += 1
            return
        out = self._out = self._out_buf
        self._rx_seen = None                     # a socket may hold more: ask epoll next tick
        try:
            self._rx_tick(now)
        finally:
            if out:
                self._flush()
            self._out = None
            self._rx_idle_refresh()

    def _rx_idle_refresh(self) -> None:
        """``_rx_idle_poll``: the idle poller's wait (:func:`_idle_wait`) while the next receive
        tick may be the epoll wait alone (a poller over every link, nothing waiting in a backlog, no drop burst
        to report, the fast paths), else None; set again wherever one of these changes (the
        end of a tick that read, ``reference``, ``close``)."""
        idle = self._idle_poller
        self._rx_idle_poll = ((_SIGNALLED if self._rx_signalled else self._idle_wait)
                              if idle is not None and not self._waiting
                              and self._burst is None and not self._reference else None)

    def _rx_tick(self, now: int) -> None:
        wall = self._wall_us
        deadline = wall() + self.rx_budget_us if wall is not None else None
        pending = False
        for link in self._links:
            try:
                chunks = link.transport.poll()
            except Exception:
                self._dropped += 1
                continue
            rx, backlog = link.rx, link.backlog
            if not chunks and not backlog:
                continue                        # the idle tick: nothing read, nothing waiting
            pending = True
            for chunk in chunks:
                try:
                    ok = rx.plausible(chunk)     # garbage goes at once: a header read and a CRC
                except Exception:
                    self._bad += 1
                    continue
                if ok:
                    backlog.append(chunk)
            while len(backlog) > RX_BACKLOG_MAX:
                link.overflow += 1
                rx.drop(backlog.popleft())
        busy = [l for l in self._links if l.backlog] if pending else None
        done = 0
        while busy:
            if deadline is not None and wall() > deadline:
                break                           # the rest waits, in order, for the next tick
            if deadline is None and done >= RX_MAX_PER_TICK:
                break
            done += 1
            for link in busy:                   # the endpoints take turns: one flood cannot
                self._receive(link, link.backlog.popleft())     # starve another link
            busy = [l for l in busy if l.backlog]
        self._waiting = bool(busy)
        if pending or self._burst is not None:
            self._report_drops(now)     # the drop counters move only when something was read
        self._mission_poll()

    def _mission_poll(self) -> None:
        try:
            self.mission.poll()
        except Exception:
            self._errors += 1

    def _receive(self, link: _Link, chunk: bytes) -> None:
        try:
            msgs = link.rx_for(chunk).messages(chunk)
        except Exception:
            self._bad += 1
            link.reset(self._new_parser())
            return
        for m in msgs:
            self._dispatch(m)

    def _drop_totals(self) -> tuple[int, int]:
        return (sum(l.counters.dropped_datagrams for l in self._links),
                sum(l.counters.dropped_bytes for l in self._links))

    def _report_drops(self, now: int) -> None:
        """One STATUSTEXT per burst of drops: after a quiet second, or every 10 s of a long one."""
        totals = self._drop_totals()
        if totals != self._burst_seen:
            if self._burst is None:
                self._burst = (now, *self._burst_seen, now)
                self._burst_reported_us = now
            else:
                self._burst = (*self._burst[:3], now)
            self._burst_seen = totals
        if self._burst is None:
            return
        _, d0, b0, last = self._burst
        quiet = now - last >= DROP_BURST_QUIET_US
        if not quiet and now - self._burst_reported_us < DROP_BURST_REPORT_US:
            return
        n, nbytes = totals[0] - d0, totals[1] - b0
        what = f"{n} bad datagrams" if n else "bad bytes"
        self._drop_reports += 1      # short enough for one STATUSTEXT (50 chars) up to 10^5/10^8
        self.statustext(mavlink.MAV_SEVERITY_WARNING, f"MAVLink: dropped {what} ({nbytes} B)")
        self._burst = None if quiet else (now, *totals, last)
        self._burst_reported_us = now

    def _dispatch(self, m) -> None:
        t = m.get_type()
        if t.startswith("UNKNOWN_"):
            t = "UNKNOWN"            # one counter: 2**24 ids would grow the dicts without bound
        if self._tlog is not None:
            self._tlog.write(self._api.now_us(), m.get_msgbuf())
        self._rx[t] = self._rx.get(t, 0) + 1
        if m.get_srcSystem() == self.sysid and m.get_srcComponent() == self.compid:
            return                   # our own packet reflected back (shared UDP port)
        handler = self._handlers.get(t)
        if handler is None:
            self._unknown[t] = self._unknown.get(t, 0) + 1
            return
        try:
            handler(m)
        except Exception:
            self._errors += 1
        if t in _STATE_CHANGING:
            self._status_tick = -1   # a command may arm or switch modes: look at once

    def telemetry_task(self) -> None:
        """Heartbeat on change, home on change, operator text, due streams, mission progress,
        log download (sent together at the end of the tick).

        With the vehicle's ``outbox()`` (one call: the time, home, how many texts and reached
        items wait, the mission index) the tick looks only where something changed: the quiet
        tick (most of them: no heartbeat check due, no stream due, nothing changed) is that
        call and a few compares. It sends, drains and reads what :meth:`_telemetry_reference`
        (every check each tick; without ``outbox`` or with ``reference``) would.

        With the vehicle's ``outbox_quiet`` too, the quiet tick is one call of it (is the clock
        before the next stream, home the same, nothing waiting?) and no tuple: when it says no,
        the tick goes on as above."""
        quiet = self._quiet
        if quiet is not None:
            tick = self._status_tick + 1
            if tick and self.logs.transfer is None:
                try:
                    q = quiet(self.streams.next_due_us, self._home_seen,
                              self.mission.reported_current)
                    if q and tick == STATUS_CHECK_EVERY:
                        # the heartbeat check's tick: quiet too when the state is the last one
                        # looked at (then _check_heartbeat would send nothing)
                        q = self._api.heartbeat_state() == self._hb_state
                        tick = 0
                except Exception:
                    q = False                    # the outbox path below meets (and counts) it
                if q:
                    self._status_tick = tick     # the quiet tick
                    tlog = self._tlog
                    if tlog is not None and tlog.pending:
                        tlog.flush()             # what rx logged this frame, as every tick
                    return
        self._telemetry_outbox()

    def _telemetry_outbox(self) -> None:
        """:meth:`telemetry_task` after its ``outbox_quiet`` question (not asked, or not quiet)."""
        outbox = self._outbox
        if outbox is None:
            self._telemetry_reference()
            return
        try:
            now, home, texts, reached, current = outbox()
        except Exception:
            self._telemetry_reference()          # which meets (and counts) what raises
            return
        tick = self._status_tick + 1
        check = tick == STATUS_CHECK_EVERY or tick == 0
        mission, logs = self.mission, self.logs
        if (not check and now < self.streams.next_due_us and home is self._home_seen
                and not texts and not reached and current == mission.reported_current
                and logs.transfer is None):
            self._status_tick = tick             # the quiet tick
            tlog = self._tlog
            if tlog is not None and tlog.pending:
                tlog.flush()                     # what rx logged this frame, as every tick
            return
        out = self._out = self._out_buf
        try:
            try:
                if check:
                    self._status_tick = 0
                    self._check_heartbeat(self._api)
                else:
                    self._status_tick = tick
                if home is not self._home_seen:
                    self._home_changed(home)
                if texts:
                    for s in self._api.drain_status_text():
                        self.statustext(s.severity, s.text)
            except Exception:
                self._errors += 1
            if now >= self.streams.next_due_us:
                self._send_due(now)
            if reached or current != mission.reported_current:
                try:
                    mission.report()
                except Exception:
                    self._errors += 1
            if logs.transfer is not None:
                try:
                    logs.stream()
                except Exception:
                    self._errors += 1
            if self._tlog is not None:
                self._tlog.flush()
        finally:
            if out:
                self._flush()
            self._out = None

    def _telemetry_reference(self) -> None:
        """The readable telemetry tick: every check, each tick."""
        out = self._out = self._out_buf          # _in_tick, written out: this runs every tick
        try:
            api = self._api
            try:
                # an arm/mode change is looked for every STATUS_CHECK_EVERY ticks (the extra
                # heartbeat within 50 ms of the change) in heartbeat_state(), which skips the
                # sensor and pre-arm checks of the full status
                # (a state-changing message sets the counter to -1: checked on the next tick)
                tick = self._status_tick + 1
                if tick == STATUS_CHECK_EVERY or tick == 0:
                    self._status_tick = 0
                    self._check_heartbeat(api)
                else:
                    self._status_tick = tick
                home = api.home()
                if home is not self._home_seen:    # a GpsFix is immutable: same object, same key
                    self._home_changed(home)
                texts = api.drain_status_text()
                if texts:
                    for s in texts:
                        self.statustext(s.severity, s.text)
            except Exception:
                self._errors += 1
            now = api.now_us()
            if now >= self.streams.next_due_us:  # the idle tick (no stream due): one compare
                self._send_due(now)
            report, stream = self._jobs
            try:
                report()
            except Exception:
                self._errors += 1
            try:
                stream()
            except Exception:
                self._errors += 1
            if self._tlog is not None:
                self._tlog.flush()
        finally:
            if out:
                self._flush()
            self._out = None

    def _check_heartbeat(self, api: VehicleApi) -> None:
        hb = api.heartbeat_state()
        key = (hb[0], hb[1], int(hb[2]))
        self._hb_state = hb
        if key != self._hb_key:
            self._hb_key = key
            self.send(heartbeat_of_state(self.ctx.mav, hb))

    def _home_changed(self, home) -> None:
        self._home_seen = home
        hk = None if home is None else (home.latitude_deg, home.longitude_deg,
                                        home.altitude_msl_m)
        if hk != self._home_key:
            self._home_key = hk
            m = self.streams.builder(mavlink.MAVLINK_MSG_ID_HOME_POSITION)(self.ctx)
            if m is not None:
                self.send(m)

    def _send_due(self, now: int) -> None:
        """Build and send the streams due at ``now`` (the vehicle's status built at most once;
        on the fast path not at all when the vehicle has ``sys_status_state``, which says what
        SYS_STATUS and EXTENDED_SYS_STATE need: TelemetryContext.sys_state).

        Inside the telemetry tick with signing off (the usual case) one loop over the due rows
        of the streams table does it all: each row's builder encodes payload bytes
        (``_payload_ctx``, gcs_bridge/wire_pack.py's PayloadEncoder) and the payload is framed
        with the row's message id and CRC_EXTRA (:meth:`_wire_rows`, looked up once per
        bridge), the sequence number and the datagram's length kept in locals: no message
        object, no Frame, no call per message besides its builder (the framing is
        wire_pack.frame_payload's steps written out in the loop, with wire_pack.FRAMING's
        parts bound once per tick); the same
        bytes, sequence numbers, tlog records and counters as :meth:`send` of each builder's
        message (``reference = True`` runs that path; tests/perf/test_bridge_paths.py and
        tests/bridge/test_tick_paths.py compare them)."""
        if self._reference or self._out is None or self._sign_state.sign_outgoing:
            due = self.streams.due(now)
            if due:
                self._send_due_messages(due, now)
            return
        due = self.streams.due_rows(now)
        if not due:
            return
        rows = self._wire or self._wire_rows()
        ctx = self._payload_ctx
        ctx.memo_status(True, now)
        mav, out, tx, tlog = self._mav, self._out, self._tx, self._tlog
        src, comp = mav.srcSystem, mav.srcComponent
        magic, header, crc_pack, crc = wire_pack.FRAMING
        logged: list[bytes] | None = [] if tlog is not None else None   # this tick's records
        seq, size = mav.seq, self._out_len
        try:
            for i in due:
                builder, name, lo, hi, extra = rows[i]
                try:
                    p = builder(ctx)
                except Exception:
                    self._errors += 1
                    continue
                if p is None:
                    continue
                if type(p) is not bytes:          # a message class of our own: pymavlink packs
                    if logged:
                        tlog.write_many(now, logged)      # the records keep their order
                        logged.clear()
                    mav.seq, self._out_len = seq, size
                    self.send(p)
                    seq, size = mav.seq, self._out_len
                    continue
                # wire_pack.frame_payload(p, lo, hi, extra, seq, src, comp), written out here
                # (no call with seven arguments per message): truncated, header, X.25 CRC
                body = p.rstrip(b"\0") or p[:1]
                buf = header(len(body), 0, 0, seq, src, comp, lo, hi) + body
                buf = magic + buf + crc_pack(crc(buf + extra, 0xFFFF))
                seq = (seq + 1) % 256
                n = len(buf)
                if out and size + n > MAX_DATAGRAM_BYTES:
                    self._flush()
                    size = 0
                out.append(buf)
                size += n
                if logged is not None:
                    logged.append(buf)
                tx[name] = tx.get(name, 0) + 1
        finally:
            mav.seq, self._out_len = seq, size
            ctx.memo_status(False)
            if logged:
                tlog.write_many(now, logged)

    def _wire_rows(self) -> tuple[tuple, ...]:
        """Per row of the streams table: ``(builder, name, id low 16 bits, id high 8 bits,
        CRC_EXTRA byte)`` (wire_pack.wire_spec; a row outside the dialect has its builder and
        placeholders: its builder returns a message class of our own, which :meth:`send`
        packs). Built on the first busy tick of the fast path."""
        rows = []
        for sd in self.streams.table:
            spec = wire_pack.wire_spec(sd.msg_id) or (sd.name, 0, 0, b"")
            rows.append((sd.builder, *spec))
        self._wire = tuple(rows)
        return self._wire

    def _send_due_messages(self, due, now: int) -> None:
        """The readable path of :meth:`_send_due`: each builder's message through :meth:`send`."""
        ctx = self.ctx
        ctx.memo_status(True, now)
        try:
            for sd in due:
                try:
                    m = sd.builder(ctx)
                except Exception:
                    self._errors += 1
                    continue
                if m is not None:
                    self.send(m)
        finally:
            ctx.memo_status(False)

    def heartbeat_task(self) -> None:
        """1 Hz HEARTBEAT on its own task row."""
        self._in_tick(self._heartbeat_tick)

    def _heartbeat_tick(self) -> None:
        try:
            # what a heartbeat says is heartbeat_state(): no full status (sensor and pre-arm
            # checks) for it; the same bytes as build_heartbeat(status())
            hb = self._api.heartbeat_state()
            self.send(heartbeat_of_state(self.ctx.mav, hb))
            self._hb_key = (hb[0], hb[1], int(hb[2]))
            self._hb_state = hb
        except Exception:
            self._errors += 1

    def param_stream_task(self) -> None:
        """50 Hz: the next PARAM_VALUEs of a running PARAM_REQUEST_LIST."""
        if self._param_queue:                # nothing to stream (the usual tick): no batch
            self._in_tick(self._param_stream_tick)

    def _param_stream_tick(self) -> None:
        try:
            self.params.stream_task()
        except Exception:
            self._errors += 1

    # -- lifecycle ------------------------------------------------------------------------
    def stats(self) -> BridgeStats:
        """Counters of the link: messages in and out by type, bad, unknown, dropped, refused, overflows."""
        dropped = self._dropped + sum(getattr(l.transport, "dropped", 0) for l in self._links)
        datagrams, nbytes = self._drop_totals()
        # bad packets: dropped datagrams (UDP), frames that failed to decode on a stream,
        # receiver exceptions
        bad = self._bad + datagrams + sum(l.counters.bad_frames for l in self._links
                                          if not l.rx.message_aligned)
        return BridgeStats(dict(self._rx), dict(self._tx), bad, dict(self._unknown),
                           self._errors, dropped, self.signing.refused_total,
                           datagrams, nbytes, sum(l.overflow for l in self._links),
                           self._drop_reports)

    def close(self) -> None:
        """Flush and close the tlog and every transport (idempotent)."""
        self.logs.close()
        if self._idle_poller is not None and hasattr(self._idle_poller, "close"):
            self._idle_poller.close()
        self._idle_poller = None
        self._rx_idle_refresh()
        if self._tlog is not None:
            self._tlog.close()
        for link in self._links:
            try:
                link.transport.close()
            except Exception:
                pass
