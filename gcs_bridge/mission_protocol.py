"""Mission protocol (mavlink.io/en/services/mission.html).

``mission_type`` is echoed in every COUNT/ITEM/REQUEST/ACK.  Type 0 (mission)
holds items; fence (1) and rally (2) have none: download answers COUNT 0,
an upload of n > 0 items is refused with MAV_MISSION_UNSUPPORTED and a STATUSTEXT
saying the vehicle has no geofence / rally points.

Upload honesty: an item whose command the navigator cannot fly (not in
``firmware_model.modules.navigator.FLYABLE``) ends the upload at that item with
MAV_MISSION_UNSUPPORTED and a STATUSTEXT naming the item and the command, as PX4
refuses an item it does not know; the stored mission is left as it was.

* Download: REQUEST_LIST → COUNT → (REQUEST_INT | REQUEST)(seq) → ITEM_INT → the
  GCS's ACK.
* Upload: COUNT → the vehicle asks for each item with MISSION_REQUEST_INT,
  re-asking after ``RETRY_US`` of sim time up to ``MAX_RETRIES`` times; then
  ``api.set_mission`` and MISSION_ACK.  More than ``MAX_ITEMS`` → NO_SPACE.
* CLEAR_ALL, SET_CURRENT (reports MISSION_CURRENT; the VehicleApi has no
  setter, so only the current item is accepted), MISSION_ITEM_REACHED from
  :meth:`report` (called every telemetry tick).
"""
from __future__ import annotations

from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from firmware_model.messages import FlightMode, MissionItem
from firmware_model.modules.navigator import FLYABLE
from firmware_model.vehicle_api import VehicleApi
from gcs_bridge.telemetry import mission_current

MAX_ITEMS = 512
RETRY_US = 500_000
MAX_RETRIES = 5
MISSION, FENCE, RALLY, ALL_TYPES = 0, 1, 2, 255
# Frames whose x/y are lat/lon (degE7 in ITEM_INT, degrees in the float ITEM)
GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})
_R = mavlink
TYPE_NAMES = {FENCE: "geofence", RALLY: "rally points"}


def command_name(command: int) -> str:
    """``MAV_CMD_NAV_WAYPOINT`` → ``NAV_WAYPOINT``; unknown ids as their number."""
    e = mavlink.enums["MAV_CMD"].get(command)
    return e.name[len("MAV_CMD_"):] if e is not None else str(command)


class _Upload:
    __slots__ = ("peer", "mission_type", "count", "items", "next_seq", "asked_us", "retries")

    def __init__(self, peer: tuple[int, int], mission_type: int, count: int, now_us: int) -> None:
        self.peer = peer
        self.mission_type = mission_type
        self.count = count
        self.items: list[MissionItem] = []
        self.next_seq = 0
        self.asked_us = now_us
        self.retries = 0


class MissionProtocol:
    """MISSION_* handlers, the upload retry timer and progress reports."""

    def __init__(self, api: VehicleApi, ctx, send: Callable[[object], None],
                 say: Callable[[int, str], None]) -> None:
        self._api = api
        self._ctx = ctx
        self._mav = ctx.mav
        self._send = send
        self._say = say
        #: the upload running (None: none); its retry timer is :meth:`poll`
        self.upload: _Upload | None = None
        #: the mission index MISSION_CURRENT last reported (-1: none yet); :meth:`report` has
        #: nothing to send while the vehicle's index equals it and no item was reached
        self.reported_current = -1
        #: the vehicle's log of items reached, if it keeps one (looked up once)
        self._drain_reached = getattr(api, "drain_mission_reached", None)
        self.handlers = {
            "MISSION_REQUEST_LIST": self.handle_request_list,
            "MISSION_REQUEST_INT": self.handle_request_item,
            "MISSION_REQUEST": self.handle_request_item,
            "MISSION_COUNT": self.handle_count,
            "MISSION_ITEM_INT": self.handle_item_int,
            "MISSION_ITEM": self.handle_item_float,
            "MISSION_ACK": self.handle_ack,
            "MISSION_CLEAR_ALL": self.handle_clear_all,
            "MISSION_SET_CURRENT": self.handle_set_current,
        }

    @property
    def uploading(self) -> bool:
        """True while a mission upload is in progress."""
        return self.upload is not None

    def _for_us(self, msg) -> bool:
        c = self._ctx
        return msg.target_system == c.sysid and msg.target_component in (0, c.compid)

    def _ack(self, peer: tuple[int, int], result: int, mission_type: int) -> None:
        self._send(self._mav.mission_ack_encode(peer[0], peer[1], result, mission_type))

    @staticmethod
    def _peer(msg) -> tuple[int, int]:
        return msg.get_srcSystem(), msg.get_srcComponent()

    def _items(self, mission_type: int) -> tuple[MissionItem, ...]:
        return self._api.mission_items() if mission_type == MISSION else ()

    # -- download ------------------------------------------------------------------------
    def handle_request_list(self, msg) -> None:
        """MISSION_REQUEST_LIST: answer MISSION_COUNT of that mission type (UNSUPPORTED for an
        unknown type)."""
        if not self._for_us(msg):
            return
        mt = msg.mission_type
        if mt not in (MISSION, FENCE, RALLY):
            self._ack(self._peer(msg), _R.MAV_MISSION_UNSUPPORTED, mt)
            return
        p = self._peer(msg)
        self._send(self._mav.mission_count_encode(p[0], p[1], len(self._items(mt)), mt))

    def handle_request_item(self, msg) -> None:
        """MISSION_REQUEST_INT / MISSION_REQUEST: send that item, or an INVALID_SEQUENCE ack."""
        if not self._for_us(msg):
            return
        mt, seq, p = msg.mission_type, msg.seq, self._peer(msg)
        items = self._items(mt)
        if not 0 <= seq < len(items):
            self._ack(p, _R.MAV_MISSION_INVALID_SEQUENCE, mt)
            return
        it = items[seq]
        current = 1 if seq == self._api.mission_current() else 0
        self._send(self._mav.mission_item_int_encode(
            p[0], p[1], seq, it.frame, it.command, current, it.autocontinue, it.param1,
            it.param2, it.param3, it.param4, it.x, it.y, it.z, mt))

    def handle_ack(self, msg) -> None:
        """End of a download (nothing to do); an ACK during our upload aborts it."""
        up = self.upload
        if up is not None and self._for_us(msg) and self._peer(msg) == up.peer \
                and msg.mission_type == up.mission_type:
            self.upload = None

    # -- upload --------------------------------------------------------------------------
    def handle_count(self, msg) -> None:
        """MISSION_COUNT: start an upload and request item 0; count 0 clears the mission; fence
        and rally uploads, and more than ``MAX_ITEMS`` items, are refused with a STATUSTEXT."""
        if not self._for_us(msg):
            return
        mt, count, p = msg.mission_type, msg.count, self._peer(msg)
        self.upload = None
        if mt not in (MISSION, FENCE, RALLY):
            self._ack(p, _R.MAV_MISSION_UNSUPPORTED, mt)
        elif count == 0:
            if mt == MISSION:
                self._api.clear_mission()
            self._ack(p, _R.MAV_MISSION_ACCEPTED, mt)
        elif mt != MISSION:
            self._say(_R.MAV_SEVERITY_WARNING, f"Upload of {TYPE_NAMES[mt]} refused: "
                      f"this vehicle has no {TYPE_NAMES[mt]} (not supported)")
            self._ack(p, _R.MAV_MISSION_UNSUPPORTED, mt)
        elif count > MAX_ITEMS:
            self._say(_R.MAV_SEVERITY_WARNING, f"Mission of {count} items refused: max {MAX_ITEMS}")
            self._ack(p, _R.MAV_MISSION_NO_SPACE, mt)
        else:
            up = _Upload(p, mt, count, self._api.now_us())
            self.upload = up
            self._ask(up)

    def _ask(self, up: _Upload) -> None:
        up.asked_us = self._api.now_us()
        self._send(self._mav.mission_request_int_encode(up.peer[0], up.peer[1], up.next_seq,
                                                        up.mission_type))

    def handle_item_int(self, msg) -> None:
        """MISSION_ITEM_INT of an upload in progress (x, y as sent: degE7 or local ×1e4)."""
        self._accept_item(msg, msg.x, msg.y)

    def handle_item_float(self, msg) -> None:
        """MISSION_ITEM (float, deprecated) of an upload: x, y scaled to MISSION_ITEM_INT's
        integers first."""
        scale = 1e7 if msg.frame in GLOBAL_FRAMES else 1e4 if msg.frame != 2 else 1.0
        self._accept_item(msg, int(round(msg.x * scale)), int(round(msg.y * scale)))

    def _accept_item(self, msg, x: int, y: int) -> None:
        up = self.upload
        if up is None or not self._for_us(msg) or self._peer(msg) != up.peer:
            return
        if msg.seq != up.next_seq:
            if msg.seq > up.next_seq:
                self._ask(up)        # skipped one: ask again for the one we need
            return                   # a duplicate of an item we already have
        if msg.command not in FLYABLE:
            self.upload = None
            self._say(_R.MAV_SEVERITY_WARNING, f"Mission item {msg.seq}: {command_name(msg.command)}"
                      f" ({msg.command}) not supported, upload refused")
            self._ack(up.peer, _R.MAV_MISSION_UNSUPPORTED, up.mission_type)
            return
        up.items.append(MissionItem(
            seq=msg.seq, command=msg.command, frame=msg.frame, param1=msg.param1,
            param2=msg.param2, param3=msg.param3, param4=msg.param4, x=x, y=y, z=msg.z,
            autocontinue=msg.autocontinue, mission_type=up.mission_type))
        up.next_seq += 1
        up.retries = 0
        if up.next_seq < up.count:
            self._ask(up)
            return
        self.upload = None
        outcome = self._api.set_mission(up.items)
        if outcome.accepted:
            self._ack(up.peer, _R.MAV_MISSION_ACCEPTED, up.mission_type)
        else:
            self._say(_R.MAV_SEVERITY_WARNING, f"Mission refused: {outcome.reason}")
            self._ack(up.peer, _R.MAV_MISSION_DENIED if outcome.temporarily
                      else _R.MAV_MISSION_ERROR, up.mission_type)

    # -- other ---------------------------------------------------------------------------
    def handle_clear_all(self, msg) -> None:
        """MISSION_CLEAR_ALL: clear the mission (mission or all types) and abort an upload; acked."""
        if not self._for_us(msg):
            return
        mt, p = msg.mission_type, self._peer(msg)
        if mt in (MISSION, ALL_TYPES):
            self._api.clear_mission()
        if mt in (MISSION, FENCE, RALLY, ALL_TYPES):
            self.upload = None
            self._ack(p, _R.MAV_MISSION_ACCEPTED, mt)
        else:
            self._ack(p, _R.MAV_MISSION_UNSUPPORTED, mt)

    def handle_set_current(self, msg) -> None:
        """MISSION_SET_CURRENT: only the active item can be selected (a STATUSTEXT otherwise);
        answered with MISSION_CURRENT."""
        if not self._for_us(msg):
            return
        if msg.seq != self._api.mission_current():
            self._say(_R.MAV_SEVERITY_WARNING, "MISSION_SET_CURRENT: only the active item "
                      "can be selected")
        self._send(mission_current(self._ctx))

    def poll(self) -> None:
        """Upload retry timer (sim time); called every rx tick."""
        up = self.upload
        if up is None or self._api.now_us() - up.asked_us < RETRY_US:
            return
        up.retries += 1
        if up.retries > MAX_RETRIES:
            self.upload = None
            self._say(_R.MAV_SEVERITY_WARNING, f"Mission upload timed out at item {up.next_seq}")
            self._ack(up.peer, _R.MAV_MISSION_OPERATION_CANCELLED, up.mission_type)
            return
        self._ask(up)

    def report(self) -> None:
        """MISSION_CURRENT on change and MISSION_ITEM_REACHED for items reached.

        A vehicle that logs what it reached (``drain_mission_reached``: only places
        actually reached and held, across DO_JUMPs) is reported from that log;
        otherwise every item the current index moved past counts.
        """
        drain = self._drain_reached
        if drain is not None:
            for seq in drain():
                self._send(self._mav.mission_item_reached_encode(seq))
        cur = self._api.mission_current()
        last = self.reported_current
        if cur == last:
            return
        self.reported_current = cur
        if drain is None and last >= 0 and cur > last and self._api.status().mode is FlightMode.AUTO_MISSION:
            for seq in range(last, cur):
                self._send(self._mav.mission_item_reached_encode(seq))
        self._send(mission_current(self._ctx))
