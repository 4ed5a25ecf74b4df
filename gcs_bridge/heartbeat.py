"""HEARTBEAT contents (mavlink-clients.md §1, §8.1 item 1).

``type`` QUADROTOR, ``autopilot`` GENERIC (the honest choice for QGC, §2.7),
``base_mode`` = CUSTOM_MODE_ENABLED | SAFETY_ARMED-when-armed | the flags the
mode implies (PX4 commander's ``get_base_mode`` mapping), ``custom_mode`` in
the PX4 layout (``main << 16 | sub << 24``) so MAVSDK decodes the mode and its
offboard watchdog stays happy (§3.5).
"""
from __future__ import annotations

from types import MappingProxyType

from pymavlink.dialects.v20 import common as mavlink

from firmware_model.messages import FlightMode, VehicleStatus

_MANUAL = mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
_STAB = mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
_GUIDED = mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
_AUTO = mavlink.MAV_MODE_FLAG_AUTO_ENABLED

MODE_FLAGS = MappingProxyType({
    FlightMode.RATE: _MANUAL,
    FlightMode.ATTITUDE: _MANUAL | _STAB,
    FlightMode.ALT_HOLD: _MANUAL | _STAB,
    FlightMode.OFFBOARD: _GUIDED | _STAB,
    FlightMode.AUTO_TAKEOFF: _AUTO | _GUIDED | _STAB,
    FlightMode.AUTO_LOITER: _AUTO | _GUIDED | _STAB,
    FlightMode.AUTO_MISSION: _AUTO | _GUIDED | _STAB,
    FlightMode.AUTO_LAND: _AUTO | _GUIDED | _STAB,
})


def base_mode(status: VehicleStatus) -> int:
    """MAV_MODE_FLAG bits for ``status``."""
    bits = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MODE_FLAGS.get(status.mode, 0)
    if status.armed:
        bits |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    return bits


def heartbeat_key(status: VehicleStatus) -> tuple[bool, FlightMode, int]:
    """What a client reads from a heartbeat; a change triggers an extra one."""
    return status.armed, status.mode, int(status.system_state)


def build_heartbeat(mav: mavlink.MAVLink, status: VehicleStatus) -> mavlink.MAVLink_message:
    """The vehicle's HEARTBEAT for ``status``."""
    return mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_GENERIC,
                                base_mode(status), status.mode.custom_mode,
                                int(status.system_state))
