"""The composed firmware as its API and its flight modes see it (a ``typing.Protocol``).

:class:`firmware_model.firmware.Firmware` is the composition root: it builds the HAL's
consumers, the modules, the topics, the flight modes and the API. The API
(:mod:`firmware_model.api`) and the modes (:mod:`firmware_model.modes`) are handed that
object and reach its parts; they name its type through this protocol instead of importing
``firmware.py``, so the imports run one way only (firmware → api, modes → parts → modules),
as ArduCopter's ``Mode`` classes reach the vehicle through the ``copter`` object's members.
"""
from __future__ import annotations

from typing import Protocol

from firmware_model.bus import Topic
from firmware_model.hal import Hal
from firmware_model.messages import (
    AltitudeEstimate, AttitudeEstimate, AttitudeTarget, CommandOutcome, FlightMode, GpsFix,
    ImuSample, MagSample, PositionEstimate, SystemState, VehicleStatus,
)
from firmware_model.modules.altitude import AltitudeModule
from firmware_model.modules.battery import BatteryModule
from firmware_model.modules.commander import Commander
from firmware_model.modules.flight_control import FlightControl
from firmware_model.modules.hover import HoverThrottle
from firmware_model.modules.navigator import Navigator
from firmware_model.modules.pos_control import PosControl
from firmware_model.modules.receiver import ReceiverModule
from firmware_model.modules.sensors import ImuModule
from firmware_model.params import ParamRegistry


class FirmwareParts(Protocol):
    """What the API and the flight modes use of the firmware: its modules, topics and the
    few requests that span modules."""

    hal: Hal
    params: ParamRegistry
    imu: ImuModule
    altitude: AltitudeModule
    receiver: ReceiverModule
    battery: BatteryModule
    commander: Commander
    navigator: Navigator
    control: FlightControl
    pos_control: PosControl
    hover: HoverThrottle
    imu_topic: Topic[ImuSample]
    mag_topic: Topic[MagSample]
    attitude_topic: Topic[AttitudeEstimate]
    altitude_topic: Topic[AltitudeEstimate]
    position_topic: Topic[PositionEstimate]
    #: the last SET_ATTITUDE_TARGET (offboard), None before the first
    offboard_target: AttitudeTarget | None
    #: the GPS fix captured as home, None before the first fix
    home: GpsFix | None

    def status(self) -> VehicleStatus:
        """The vehicle status message of this frame."""
        ...

    def heartbeat_state(self) -> tuple[bool, FlightMode, SystemState]:
        """``(armed, mode, system_state)`` of :meth:`status`, without its checks."""
        ...

    def request_reboot(self) -> CommandOutcome:
        """Accept a reboot when disarmed (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN)."""
        ...

    def offboard_age_s(self) -> float | None:
        """Seconds since the last offboard setpoint, None when none has come."""
        ...
