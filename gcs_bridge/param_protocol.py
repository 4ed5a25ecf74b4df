"""Parameter protocol over the shared ``ParamRegistry`` (mavlink.io/en/services/parameter.html).

* PARAM_REQUEST_LIST → every parameter as PARAM_VALUE with ``param_count``
  and its stable (name-sorted) ``param_index``, *paced*: :meth:`stream_task`
  runs at 50 Hz and sends ``PARAMS_PER_TICK`` per run (250/s), never one
  burst that overflows a UDP socket or a 57600-baud radio.  A new request
  restarts the list (QGC retries after 5 s).
* PARAM_REQUEST_READ by name (``param_index == -1``) or by index (QGC re-requests
  missing indices that way).  Unknown names/indices are silently ignored, as
  PX4 does; the GCS times out.
* PARAM_SET → ``registry.set`` (type and range checked) → PARAM_VALUE with the
  stored value (the new one, or the unchanged one plus a STATUSTEXT why), then
  the ``persist`` callback (the firmware owns storage).
* ``ALIASES``: PX4 names a client sets by itself, read and set by name only (not in
  the list, so ``param_count`` stays the registry's): MAVSDK's
  ``Action.set_takeoff_altitude`` writes ``MIS_TAKEOFF_ALT`` on a PX4 vehicle, which
  here is ``NAV_TKOFF_ALT``.  The echo carries the name the client asked for.
Accepts ``target_component`` 0 and ours.  Values are encoded by :mod:`codec`.
"""
from __future__ import annotations

from collections import deque
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from firmware_model.params import ParamHandle, ParamRegistry, SetResult
from gcs_bridge.codec import (
    ParamEncoding, decode_param_id, decode_param_value, encode_param_id, encode_param_value,
)

PARAMS_PER_TICK = 5
#: PX4 parameter name → the registry's parameter (by name only; never listed)
ALIASES = {"MIS_TAKEOFF_ALT": "NAV_TKOFF_ALT"}


class ParamProtocol:
    """PARAM_* handlers and the paced list sender."""

    def __init__(self, params: ParamRegistry, mav: mavlink.MAVLink, send: Callable[[object], None],
                 say: Callable[[int, str], None], *, sysid: int, compid: int,
                 persist: Callable[[], object], encoding: ParamEncoding = ParamEncoding.C_CAST,
                 per_tick: int = PARAMS_PER_TICK) -> None:
        self._params = params
        self._mav = mav
        self._send = send
        self._say = say
        self._sysid = sysid
        self._compid = compid
        self._persist = persist
        self._encoding = encoding
        self._per_tick = per_tick
        #: parameter indices still to be sent (one deque for the protocol's life: the bridge's
        #: 50 Hz task tests it without a call; read it, never change it)
        self.queue: deque[int] = deque()
        self._queue = self.queue

    @property
    def pending(self) -> int:
        """PARAM_VALUEs still to be sent for a running list request."""
        return len(self._queue)

    def _for_us(self, msg) -> bool:
        return msg.target_system == self._sysid and msg.target_component in (0, self._compid)

    def _find(self, name: str) -> ParamHandle | None:
        h = self._params.find(name)
        if h is None and name in ALIASES:
            h = self._params.find(ALIASES[name])
        return h

    def value_message(self, h: ParamHandle, name: str | None = None):
        """PARAM_VALUE for ``h`` (under ``name`` when the request used another spelling), value
        encoded with the link's parameter encoding."""
        d = h.definition
        return self._mav.param_value_encode(
            encode_param_id(name or d.name), encode_param_value(d.type, h.value, self._encoding),
            int(d.type), self._params.count, h.index)

    # -- handlers ------------------------------------------------------------------------
    def handle_request_list(self, msg) -> None:
        """PARAM_REQUEST_LIST: queue every parameter; ``stream_task`` sends them."""
        if self._for_us(msg):
            q = self._queue                  # a new request restarts the list
            q.clear()
            q.extend(range(self._params.count))

    def handle_request_read(self, msg) -> None:
        """PARAM_REQUEST_READ: answer PARAM_VALUE for the index, or for the name when the index
        is −1; nothing for an unknown one."""
        if not self._for_us(msg):
            return
        name = None
        if msg.param_index == -1:
            name = decode_param_id(msg.param_id)
            h = self._find(name)
        else:
            h = self._params.by_index(msg.param_index)
        if h is not None:
            self._send(self.value_message(h, name))

    def handle_set(self, msg) -> None:
        """PARAM_SET: apply, answer PARAM_VALUE with the value now held (also when refused, with
        a STATUSTEXT saying why) and save on success."""
        if not self._for_us(msg):
            return
        name = decode_param_id(msg.param_id)
        h = self._find(name)
        if h is None:
            self._say(mavlink.MAV_SEVERITY_WARNING, f"PARAM_SET {name}: unknown parameter")
            return
        value = decode_param_value(h.definition.type, msg.param_value, self._encoding)
        result = self._params.set(h.definition.name, value)
        self._send(self.value_message(h, name))
        if result is SetResult.OK:
            self._persist()
        else:
            d = h.definition
            self._say(mavlink.MAV_SEVERITY_WARNING,
                      f"{name}: {result.value} ({value!r}; range {d.min:g}..{d.max:g})")

    # -- 50 Hz task ---------------------------------------------------------------------
    def stream_task(self) -> None:
        """50 Hz task: send the next queued PARAM_VALUEs (a few per tick)."""
        q = self._queue
        for _ in range(min(self._per_tick, len(q))):
            h = self._params.by_index(q.popleft())
            if h is not None:
                self._send(self.value_message(h))
