"""The telemetry streams table and the per-message interval scheduler.

``STREAMS`` is the one data table: message name → builder, default rate and
the legacy REQUEST_DATA_STREAM group it belongs to.  Rates 0 are
"on request only" (REQUEST_MESSAGE, or SET_MESSAGE_INTERVAL to stream them).
:class:`StreamScheduler` keeps one integer interval and next-due time per
message; ``due(now_us)`` is one integer compare when nothing is due, and only
due messages are built (mavlink.io/en/messages/common.html, MESSAGE_INTERVAL).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

from pymavlink.dialects.v20 import common as mavlink

from gcs_bridge import identity as idn
from gcs_bridge import telemetry as tm

Builder = Callable[[tm.TelemetryContext], "mavlink.MAVLink_message | None"]

# MAV_DATA_STREAM groups (MAVProxy still sends REQUEST_DATA_STREAM)
ALL, RAW_SENSORS, EXTENDED_STATUS, RC_CHANNELS, POSITION, EXTRA1, EXTRA2, EXTRA3 = \
    0, 1, 2, 3, 6, 10, 11, 12
NO_GROUP = -1
DISABLED = -1            # MESSAGE_INTERVAL.interval_us: stream disabled
NOT_AVAILABLE = 0        # MESSAGE_INTERVAL.interval_us: no such stream
_NOTHING_DUE: tuple = ()  # what an idle tick's due() returns (shared, never mutated)


@dataclass(frozen=True, slots=True)
class StreamDef:
    """One telemetry stream: message id, builder, default rate and REQUEST_DATA_STREAM group."""
    name: str
    msg_id: int
    builder: Builder
    default_rate_hz: float
    group: int = NO_GROUP


STREAMS: tuple[StreamDef, ...] = (
    #          name                   msg id  builder                 Hz   legacy group
    StreamDef("ATTITUDE",              30, tm.attitude,            10.0, EXTRA1),
    StreamDef("ATTITUDE_QUATERNION",   31, tm.attitude_quaternion, 10.0, EXTRA1),
    StreamDef("HIGHRES_IMU",          105, tm.highres_imu,         10.0, RAW_SENSORS),
    StreamDef("RAW_IMU",               27, tm.raw_imu,              5.0, RAW_SENSORS),
    StreamDef("SCALED_IMU",            26, tm.scaled_imu,           5.0, RAW_SENSORS),
    StreamDef("SYS_STATUS",             1, tm.sys_status,           2.0, EXTENDED_STATUS),
    StreamDef("BATTERY_STATUS",       147, tm.battery_status,       1.0, EXTENDED_STATUS),
    StreamDef("EXTENDED_SYS_STATE",   245, tm.extended_sys_state,   1.0, EXTENDED_STATUS),
    StreamDef("MISSION_CURRENT",       42, tm.mission_current,      1.0, EXTENDED_STATUS),
    StreamDef("LOCAL_POSITION_NED",    32, tm.local_position_ned,   5.0, POSITION),
    StreamDef("GLOBAL_POSITION_INT",   33, tm.global_position_int,  5.0, POSITION),
    StreamDef("GPS_RAW_INT",           24, tm.gps_raw_int,          2.0, EXTENDED_STATUS),
    StreamDef("HOME_POSITION",        242, tm.home_position,        0.5),
    StreamDef("VFR_HUD",               74, tm.vfr_hud,              4.0, EXTRA2),
    StreamDef("SERVO_OUTPUT_RAW",      36, tm.servo_output_raw,     5.0, RC_CHANNELS),
    StreamDef("RC_CHANNELS",           65, tm.rc_channels,          2.0, RC_CHANNELS),
    StreamDef("ATTITUDE_TARGET",       83, tm.attitude_target,     10.0, EXTRA1),
    StreamDef("SYSTEM_TIME",            2, tm.system_time,          1.0, EXTRA3),
    StreamDef("HEARTBEAT",              0, tm.heartbeat,            0.0),
    StreamDef("AUTOPILOT_VERSION",    148, idn.autopilot_version,   0.0),
    StreamDef("PROTOCOL_VERSION",     300, idn.protocol_version,    0.0),
)


def _interval_us(rate_hz: float) -> int:
    return int(round(1e6 / rate_hz)) if rate_hz > 0 else DISABLED


class StreamScheduler:
    """Per-message intervals (µs) and due times, all integers.

    ``next_due_us`` (read it, never write it) is the soonest due time of any stream: a caller
    whose clock is before it knows that :meth:`due` would return nothing."""

    __slots__ = ("_defs", "_index", "_default", "_interval", "_next", "next_due_us", "_fixed",
                 "_active", "_groups", "_merged", "grouped")

    def __init__(self, streams: tuple[StreamDef, ...] = STREAMS, start_us: int = 0,
                 fixed: frozenset[int] = frozenset({0})) -> None:
        ids = [s.msg_id for s in streams]
        if len(set(ids)) != len(ids):
            raise ValueError("StreamScheduler: duplicate message id in the streams table")
        self._defs = streams
        self._index = {s.msg_id: i for i, s in enumerate(streams)}
        self._default = [_interval_us(s.default_rate_hz) for s in streams]
        self._interval = list(self._default)
        self._next = [start_us] * len(streams)
        self._fixed = fixed       # ids whose rate is owned elsewhere (HEARTBEAT task)
        self.next_due_us = start_us
        self._active: tuple[int, ...] = ()
        #: True (the default): :meth:`due_rows` walks the phase groups; False: every streaming
        #: row (:meth:`_due_rows_walk`, the readable reference; the same rows and times)
        self.grouped = True
        self._groups: list[list] = []
        self._merged: dict[tuple[int, ...], tuple[int, ...]] = {}
        self._find_active()

    def _find_active(self) -> None:
        """The table rows :meth:`due` looks at: streaming (interval > 0), not fixed; and their
        phase groups (:meth:`_regroup`)."""
        self._active = tuple(i for i, s in enumerate(self._defs)
                             if self._interval[i] > 0 and s.msg_id not in self._fixed)
        self._regroup()

    def _regroup(self) -> None:
        """The streaming rows grouped by (next due time, interval): the rows of a group fall due
        together and stay together (each moves by the same interval from the same time, and
        restarts its phase at the same tick), so :meth:`due_rows` looks at one time per group.
        Each group is ``[next due µs, interval µs, its rows in table order, its number]``; the
        rows of several groups due at once are merged in table order once per combination
        (``_merged``). Built again whenever a rate or a due time is set from outside."""
        by_key: dict[tuple[int, int], list[int]] = {}
        nxt, ivl = self._next, self._interval
        for i in self._active:
            by_key.setdefault((nxt[i], ivl[i]), []).append(i)
        self._groups = [[t, iv, tuple(rows), g] for g, ((t, iv), rows) in enumerate(by_key.items())]
        self._merged = {}

    def builder(self, msg_id: int) -> Builder | None:
        """The builder of message ``msg_id`` (``None`` if no stream sends it)."""
        i = self._index.get(msg_id)
        return None if i is None else self._defs[i].builder

    def interval_us(self, msg_id: int) -> int:
        """MESSAGE_INTERVAL semantics: −1 disabled, 0 not available, else µs."""
        i = self._index.get(msg_id)
        if i is None:
            return NOT_AVAILABLE
        if msg_id in self._fixed:
            return 1_000_000
        return self._interval[i]

    def set_interval(self, msg_id: int, interval_us: int, now_us: int) -> bool:
        """SET_MESSAGE_INTERVAL: −1 disable, 0 default, > 0 µs.  ``False`` if unknown/fixed."""
        i = self._index.get(msg_id)
        if i is None or msg_id in self._fixed or interval_us < -1:
            return False
        self._interval[i] = self._default[i] if interval_us == 0 else interval_us
        self._next[i] = now_us
        self.next_due_us = min(self.next_due_us, now_us)
        self._find_active()
        return True

    def set_group_rate(self, group: int, rate_hz: int, start: bool, now_us: int) -> int:
        """REQUEST_DATA_STREAM, roughly: set every stream of ``group`` (ALL = every
        grouped stream) to ``rate_hz``, or disable them when ``start`` is false.

        For ALL a start only ever *raises* rates: MAVProxy asks for ALL at 4 Hz on
        connect, which would otherwise drop ATTITUDE below MAVSDK's 10 Hz when
        both are attached.  Returns the number of streams changed.
        """
        changed = 0
        for i, s in enumerate(self._defs):
            if s.group == NO_GROUP or (group != ALL and s.group != group):
                continue
            if not start or rate_hz <= 0:
                new = DISABLED
            else:
                new = _interval_us(float(rate_hz))
                cur = self._interval[i]
                if group == ALL and cur > 0:
                    new = min(cur, new)
            if new != self._interval[i]:
                self._interval[i] = new
                self._next[i] = now_us
                changed += 1
        self.next_due_us = min(self.next_due_us, now_us)
        self._find_active()
        return changed

    @property
    def table(self) -> tuple[StreamDef, ...]:
        """The streams table (the rows :meth:`due_rows` numbers)."""
        return self._defs

    def due(self, now_us: int) -> Sequence[StreamDef]:
        """Streams due at ``now_us``; advances their next-due time without drift.

        Nothing is built or allocated between two due times: the idle tick is one
        comparison and returns the same empty tuple.
        """
        rows = self.due_rows(now_us)
        if not rows:
            return _NOTHING_DUE
        defs = self._defs
        return [defs[i] for i in rows]

    def due_rows(self, now_us: int) -> Sequence[int]:
        """What :meth:`due` returns, as row numbers of :attr:`table` (in table order): for a
        caller that keeps its own per-row data (the bridge's telemetry tick); read it, never
        change it (a group's rows are shared).

        One compare per phase group (:meth:`_regroup`) instead of one per streaming row; each
        due row's next time is kept in ``_next`` as the row walk (:meth:`_due_rows_walk`,
        ``grouped = False``) keeps it."""
        if now_us < self.next_due_us:
            return _NOTHING_DUE
        if not self.grouped:
            out = self._due_rows_walk(now_us)
            self._regroup()              # the groups follow the walk's times
            return out
        nxt = self._next
        soonest = now_us + 3_600_000_000
        first = None
        more: list[int] | None = None
        for g in self._groups:
            t = g[0]
            if now_us >= t:
                iv = g[1]
                t += iv
                if t <= now_us:          # fell behind (a long tick): restart the phase
                    t = now_us + iv
                g[0] = t
                rows = g[2]
                for i in rows:
                    nxt[i] = t
                if first is None:
                    first = g
                elif more is None:
                    more = [first[3], g[3]]
                else:
                    more.append(g[3])
            if t < soonest:
                soonest = t
        self.next_due_us = soonest
        if first is None:
            return []
        if more is None:
            return first[2]
        key = tuple(more)
        rows = self._merged.get(key)
        if rows is None:
            groups = self._groups
            rows = self._merged[key] = tuple(sorted(i for g in key for i in groups[g][2]))
        return rows

    def _due_rows_walk(self, now_us: int) -> list[int]:
        """:meth:`due_rows` as a walk over every streaming row (the readable reference)."""
        out: list[int] = []
        nxt, ivl = self._next, self._interval
        soonest = now_us + 3_600_000_000
        for i in self._active:                 # streaming rows only, in table order
            t = nxt[i]
            if now_us >= t:
                out.append(i)
                iv = ivl[i]
                t += iv
                if t <= now_us:          # fell behind (a long tick): restart the phase
                    t = now_us + iv
                nxt[i] = t
            if t < soonest:
                soonest = t
        self.next_due_us = soonest
        return out
