"""The firmware's implementation of :class:`firmware_model.vehicle_api.VehicleApi`.

Every request goes through the commander (arming, modes) or the modules'
public setters (setpoints, overrides); getters return the latest messages.
"""
from __future__ import annotations

from typing import Sequence

from firmware_model.messages import (
    AltitudeEstimate, AttitudeEstimate, AttitudeTarget, BatteryStatus, CommandOutcome,
    FlightMode, GpsFix, ImuSample, LandedState, MagSample, ManualControl, MissionItem, PositionEstimate,
    StatusText, SystemState, VehicleStatus,
)
from firmware_model.parts import FirmwareParts

_IDENTITY = (1.0, 0.0, 0.0, 0.0)
MAX_MISSION_ITEMS = 512


def _quiet_probe(fw: FirmwareParts):
    """``(outbox_quiet, rebind)``: :meth:`FirmwareApi.outbox_quiet` as a closure over the parts it
    reads (the clock's reader, the commander's text queue, the navigator: fixed for a firmware's
    life, as the modules that bind ``hal.clock.now_us`` once rely on), so that the telemetry
    tick's quiet test (most ticks) loads no attribute chain; ``rebind(fw)`` points the same
    function at a new firmware (a reboot), so a holder of it (the MAVLink bridge) never keeps a
    dead one. The same answer as the method, which stays the readable reference
    (tests/perf/test_link11_quiet.py)."""
    now_us, texts, nav = fw.hal.clock.now_us, fw.commander.texts, fw.navigator

    def outbox_quiet(before_us: int, home: GpsFix | None, current: int) -> bool:
        return (now_us() < before_us and fw.home is home and not texts
                and not nav._reached_out and nav.current == current)

    def rebind(new: FirmwareParts) -> None:
        nonlocal fw, now_us, texts, nav
        fw, now_us, texts, nav = new, new.hal.clock.now_us, new.commander.texts, new.navigator

    return outbox_quiet, rebind


class FirmwareApi:
    """The firmware's :class:`~firmware_model.vehicle_api.VehicleApi`."""

    def __init__(self, fw: FirmwareParts) -> None:
        self._fw = fw
        self.params = fw.params
        # the instance's outbox_quiet: the method below with the firmware's parts bound once
        # (see _quiet_probe); bind() points it at the new firmware
        self.outbox_quiet, self._rebind_quiet = _quiet_probe(fw)

    def bind(self, fw: FirmwareParts) -> None:
        """Speak for ``fw`` from now on: a reboot builds a new firmware under the same
        API, so the MAVLink bridge holding it keeps its link."""
        self._fw = fw
        self.params = fw.params
        self._rebind_quiet(fw)

    def now_us(self) -> int:
        return self._fw.hal.clock.now_us()

    # -- telemetry ---------------------------------------------------------------------
    def status(self) -> VehicleStatus:
        return self._fw.status()

    def heartbeat_state(self) -> tuple[bool, FlightMode, SystemState]:
        return self._fw.heartbeat_state()

    def sys_status_state(self) -> tuple[bool, bool, LandedState, tuple[bool, ...], tuple[bool, ...]]:
        """``(armed, prearm_ok, landed_state, present, healthy)`` of :meth:`status`, with
        ``present`` and ``healthy`` as tuples in :class:`SensorHealth`'s field order: what the
        SYS_STATUS and EXTENDED_SYS_STATE streams say, from ``Firmware.status_parts`` (the parts
        :meth:`status` is built from) without building the status records."""
        armed, failures, landed, present, healthy = self._fw.status_parts()
        return armed, not failures, landed, present, healthy

    def attitude(self) -> AttitudeEstimate:
        a = self._fw.attitude_topic.latest
        return a if a is not None else AttitudeEstimate(self.now_us(), _IDENTITY, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def imu(self) -> ImuSample | None:
        return self._fw.imu_topic.latest

    def mag(self) -> MagSample | None:
        return self._fw.mag_topic.latest

    def altitude(self) -> AltitudeEstimate:
        a = self._fw.altitude_topic.latest
        return a if a is not None else AltitudeEstimate(self.now_us(), 0.0, 0.0, "none", False)

    def gps(self) -> GpsFix | None:
        return self._fw.hal.gps.latest()

    def home(self) -> GpsFix | None:
        return self._fw.home

    def battery(self) -> BatteryStatus:
        return self._fw.battery.status

    def servo_outputs_us(self) -> tuple[int, ...]:
        return tuple(self._fw.control.motors_us)

    def rc_channels_us(self) -> tuple[int, ...]:
        return tuple(self._fw.receiver.commands_us)

    def attitude_target(self) -> AttitudeTarget | None:
        return self._fw.offboard_target if self._fw.commander.mode is FlightMode.OFFBOARD else None

    def drain_status_text(self) -> list[StatusText]:
        q = self._fw.commander.texts
        if not q:
            return []
        out = list(q)
        q.clear()
        return out

    def outbox(self) -> tuple[int, GpsFix | None, int, int, int]:
        """``(now_us, home, status texts waiting, mission items reached waiting, mission
        current)``: :meth:`now_us`, :meth:`home`, how many messages :meth:`drain_status_text`
        and :meth:`drain_mission_reached` would return, :meth:`mission_current`; in one call
        that drains nothing, for a telemetry tick that reads nothing else while they stand still."""
        fw = self._fw
        nav = fw.navigator
        return (fw.hal.clock.now_us(), fw.home, len(fw.commander.texts), len(nav._reached_out),
                nav.current)

    def outbox_quiet(self, before_us: int, home: GpsFix | None, current: int) -> bool:
        """True when :meth:`outbox` would say that nothing waits: the clock is before
        ``before_us``, home is the object ``home``, no status text and no reached mission item
        waits, and the mission index is ``current``. One call that builds nothing, for the
        telemetry tick that has nothing to do (most of them)."""
        fw = self._fw
        nav = fw.navigator
        return (fw.hal.clock.now_us() < before_us and fw.home is home and not fw.commander.texts
                and not nav._reached_out and nav.current == current)

    # -- commands ----------------------------------------------------------------------
    def arm(self, force: bool = False) -> CommandOutcome:
        return self._fw.commander.arm(force=force, source="gcs")

    def disarm(self, force: bool = False) -> CommandOutcome:
        fw = self._fw
        flying = fw.control.in_flight and fw.altitude_topic.latest is not None \
            and fw.altitude_topic.latest.height_m > 0.1
        return fw.commander.disarm(force=force, in_flight=flying, source="gcs")

    def set_mode(self, mode: FlightMode) -> CommandOutcome:
        return self._fw.commander.set_mode(mode, source="gcs")

    def calibrate(self, gyro: bool, accel: bool) -> CommandOutcome:
        if self._fw.commander.armed:
            return CommandOutcome(False, "Calibration denied: armed", temporarily=True)
        self._fw.imu.start_calibration(gyro, accel)
        self._fw.commander.say(6, "Calibrating: keep the vehicle still and level")
        return CommandOutcome(True)

    def takeoff(self, altitude_m: float) -> CommandOutcome:
        fw = self._fw
        out = fw.commander.set_mode(FlightMode.AUTO_TAKEOFF, source="gcs")
        if out.accepted and altitude_m == altitude_m and altitude_m > 0:  # NaN → default
            fw.navigator.set_takeoff_altitude(altitude_m)
        return out

    def land(self) -> CommandOutcome:
        return self._fw.commander.set_mode(FlightMode.AUTO_LAND, source="gcs")

    # -- setpoints ---------------------------------------------------------------------
    def set_attitude_target(self, target: AttitudeTarget) -> None:
        self._fw.offboard_target = target

    def set_manual_control(self, control: ManualControl) -> None:
        self._fw.receiver.set_manual(control)

    def set_rc_override(self, channels_us: Sequence[int]) -> None:
        self._fw.receiver.set_override(channels_us)

    def gcs_heartbeat(self) -> None:
        self._fw.commander.gcs_heartbeat()

    # -- mission -----------------------------------------------------------------------
    def mission_items(self) -> tuple[MissionItem, ...]:
        return self._fw.navigator.items

    def set_mission(self, items: Sequence[MissionItem]) -> CommandOutcome:
        if len(items) > MAX_MISSION_ITEMS:
            return CommandOutcome(False, f"Mission too long ({len(items)} > {MAX_MISSION_ITEMS})")
        if self._fw.commander.mode is FlightMode.AUTO_MISSION and self._fw.commander.armed:
            return CommandOutcome(False, "Mission upload denied: mission running", temporarily=True)
        self._fw.navigator.set_items(items)
        return CommandOutcome(True)

    def clear_mission(self) -> None:
        self._fw.navigator.set_items(())

    def mission_current(self) -> int:
        return self._fw.navigator.current

    def set_mission_current(self, seq: int) -> CommandOutcome:
        """MISSION_SET_CURRENT / MAV_CMD_DO_SET_MISSION_CURRENT: fly item ``seq`` next
        (at once when the mission is running, else when it is started or resumed)."""
        fw = self._fw
        if not fw.navigator.set_current(seq):
            return CommandOutcome(False, f"Mission item {seq} does not exist")
        if fw.commander.mode is FlightMode.AUTO_MISSION:
            fw.modes[FlightMode.AUTO_MISSION].jump_to(seq, fw.current_frame())
        return CommandOutcome(True)

    def drain_mission_reached(self) -> list[int]:
        """Sequence numbers of items reached (and held) since the last call."""
        return self._fw.navigator.drain_reached()

    def reboot(self) -> CommandOutcome:
        """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: the runner restarts the firmware (and the
        simulation at home) after this frame; refused while armed."""
        return self._fw.request_reboot()

    def reposition(self, latitude_deg: float, longitude_deg: float, altitude_m: float,
                   yaw_rad: float) -> CommandOutcome:
        """Go to a place and/or height (m above home) and/or heading while holding
        (AUTO_LOITER, PX4's DO_REPOSITION); NaN leaves that target unchanged."""
        fw = self._fw
        nav = fw.navigator
        if fw.commander.mode is not FlightMode.AUTO_LOITER or not nav.live:
            return CommandOutcome(False, "Reposition denied: not holding (AUTO_LOITER)")
        target = None
        if latitude_deg == latitude_deg and longitude_deg == longitude_deg:
            target = nav.to_local(latitude_deg, longitude_deg)
            if target is None:
                return CommandOutcome(False, "Reposition denied: no position estimate",
                                      temporarily=True)
        if target is not None:
            nav.target_ne = target
        if altitude_m == altitude_m:
            nav.final_altitude_m = float(altitude_m)
        if yaw_rad == yaw_rad:
            nav.yaw_rad = float(yaw_rad)
        return CommandOutcome(True)

    def position(self) -> PositionEstimate | None:
        return self._fw.position_topic.latest

    def start_mission(self) -> CommandOutcome:
        if not self._fw.navigator.items:
            return CommandOutcome(False, "Mission start denied: no mission")
        return self._fw.commander.set_mode(FlightMode.AUTO_MISSION, source="gcs")
