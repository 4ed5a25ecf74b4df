"""HEARTBEAT contents.

``type`` QUADROTOR, ``autopilot`` PX4: fcsim's flight modes are put on the wire as
PX4 custom modes (``main << 16 | sub << 24``, PX4 ``px4_custom_mode.h``), and the
autopilot field is what tells a ground station how to read them.  With PX4,
QGroundControl loads its PX4 firmware plugin (mode names, take-off, land, RTL,
pause, mission start), pymavlink/MAVProxy decode the mode names
(``mavutil.interpret_px4_mode``) and MAVSDK uses its PX4 code paths.  docs/mavlink.md
explains the choice.  ``base_mode`` = CUSTOM_MODE_ENABLED | SAFETY_ARMED when armed |
the flags the mode implies (PX4 commander's ``get_base_mode`` mapping).
"""
from __future__ import annotations

from types import MappingProxyType

from pymavlink.dialects.v20 import common as mavlink

from firmware_model.messages import FlightMode, SystemState, VehicleStatus

#: MAV_AUTOPILOT the vehicle reports (its custom modes are PX4's)
AUTOPILOT = mavlink.MAV_AUTOPILOT_PX4

_MANUAL = mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
_STAB = mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
_GUIDED = mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
_AUTO = mavlink.MAV_MODE_FLAG_AUTO_ENABLED

MODE_FLAGS = MappingProxyType({
    FlightMode.RATE: _MANUAL,
    FlightMode.ATTITUDE: _MANUAL | _STAB,
    FlightMode.ALT_HOLD: _MANUAL | _STAB,
    FlightMode.POSITION: _MANUAL | _STAB | _GUIDED,
    FlightMode.OFFBOARD: _GUIDED | _STAB,
    FlightMode.AUTO_TAKEOFF: _AUTO | _GUIDED | _STAB,
    FlightMode.AUTO_LOITER: _AUTO | _GUIDED | _STAB,
    FlightMode.AUTO_MISSION: _AUTO | _GUIDED | _STAB,
    FlightMode.AUTO_RTL: _AUTO | _GUIDED | _STAB,
    FlightMode.AUTO_LAND: _AUTO | _GUIDED | _STAB,
})


def base_mode(status: VehicleStatus) -> int:
    """MAV_MODE_FLAG bits for ``status``."""
    return _base_mode(status.armed, status.mode)


def _base_mode(armed: bool, mode: FlightMode) -> int:
    bits = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MODE_FLAGS.get(mode, 0)
    if armed:
        bits |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    return bits


def heartbeat_key(status: VehicleStatus) -> tuple[bool, FlightMode, int]:
    """What a client reads from a heartbeat; a change triggers an extra one."""
    return status.armed, status.mode, int(status.system_state)


def build_heartbeat(mav: mavlink.MAVLink, status: VehicleStatus) -> mavlink.MAVLink_message:
    """The vehicle's HEARTBEAT for ``status``."""
    return heartbeat_of_state(mav, (status.armed, status.mode, status.system_state))


def heartbeat_of_state(mav: mavlink.MAVLink, state: tuple[bool, FlightMode, SystemState]):
    """The vehicle's HEARTBEAT for ``VehicleApi.heartbeat_state()``'s ``(armed, mode,
    system_state)``: the same message as :func:`build_heartbeat` of the status they come from,
    without building the status (its sensor and pre-arm checks)."""
    armed, mode, system_state = state
    return mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, AUTOPILOT, _base_mode(armed, mode),
                                mode.custom_mode, int(system_state))
