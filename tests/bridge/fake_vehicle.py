"""A scriptable VehicleApi for bridge tests: real ParamRegistry, settable
status and sources, every command recorded in ``calls``."""
from __future__ import annotations

from dataclasses import replace
from typing import Sequence

from firmware_model.messages import (
    AltitudeEstimate, AttitudeEstimate, AttitudeTarget, BatteryStatus, CommandOutcome,
    FlightMode, GpsFix, ImuSample, LandedState, MagSample, ManualControl, MissionItem,
    SensorHealth, StatusText, SystemState, VehicleStatus,
)
from firmware_model.params import ParamDef, ParamRegistry, ParamType

PARAM_DEFS = (
    ParamDef("RATE_RLL_P", ParamType.REAL32, 0.15, 0.0, 1.0, "", "Roll rate P", "RATE"),
    ParamDef("RATE_RLL_I", ParamType.REAL32, 0.05, 0.0, 1.0, "", "Roll rate I", "RATE"),
    ParamDef("COM_ARM_CHK", ParamType.INT32, 1, 0, 1, "", "Pre-arm checks on", "COM"),
    ParamDef("MOT_PWM_MIN", ParamType.UINT16, 1000, 800, 1400, "us", "Motor idle", "MOT"),
    ParamDef("SYS_FLAGS", ParamType.UINT8, 3, 0, 255, "", "Flags", "SYS"),
    ParamDef("SYS_OFFSET", ParamType.INT8, -2, -100, 100, "", "Offset", "SYS"),
    ParamDef("NAV_TKOFF_ALT", ParamType.REAL32, 1.0, 0.2, 4.0, "m", "Take-off altitude", "NAV"),
)

FLYING_HEALTH = SensorHealth(gyro=True, accel=True, mag=True, baro=True, gps=True, rc=True,
                             battery=True, motors=True)


class FakeClock:
    __slots__ = ("t_us",)

    def __init__(self, t_us: int = 0) -> None:
        self.t_us = t_us

    def now_us(self) -> int:
        return self.t_us

    def advance(self, dt_us: int) -> None:
        self.t_us += dt_us


class FakeVehicle:
    """Implements ``firmware_model.vehicle_api.VehicleApi``."""

    def __init__(self, clock: FakeClock | None = None) -> None:
        self.clock = clock or FakeClock()
        self.params = ParamRegistry(PARAM_DEFS)
        self.calls: list[tuple] = []
        self.status_value = VehicleStatus(
            timestamp_us=0, armed=False, mode=FlightMode.ATTITUDE,
            system_state=SystemState.STANDBY, landed_state=LandedState.ON_GROUND,
            in_flight=False, prearm_ok=True, prearm_failures=(), failsafe=None,
            present=FLYING_HEALTH, healthy=FLYING_HEALTH)
        self.attitude_value = AttitudeEstimate(0, (1.0, 0.0, 0.0, 0.0), (0.1, -0.2, 0.3),
                                               (0.01, 0.02, 0.03))
        self.imu_value: ImuSample | None = ImuSample(0, (0.0, 0.0, 0.0), (0.0, 0.0, -9.81),
                                                     (0.0, 0.0, -9.81), (1, 2, 3), (4, 5, -256))
        self.mag_value: MagSample | None = MagSample(0, (0.2, 0.0, 0.4), (100, 0, 200))
        self.altitude_value = AltitudeEstimate(0, 0.0, 0.0, "baro", True)
        self.gps_value: GpsFix | None = GpsFix(0, 3, 47.397742, 8.545594, 488.0,
                                               (0.0, 0.0, 0.0), 10, 1.5, 2.5)
        self.home_value: GpsFix | None = self.gps_value
        self.battery_value = BatteryStatus(0, 12.4, 5.0, 100.0, 80, 3, False, False)
        self.servos = (1000, 1000, 1000, 1000)
        self.rc = (1500, 1500, 1500, 1000, 1000)
        self.target: AttitudeTarget | None = None
        self.texts: list[StatusText] = []
        self.mission: tuple[MissionItem, ...] = ()
        self.current = 0
        # scripted outcomes (None = accept and apply)
        self.arm_outcome: CommandOutcome | None = None
        self.mode_outcome: CommandOutcome | None = None
        self.mission_outcome: CommandOutcome | None = None

    # -- helpers for tests -------------------------------------------------------------
    def set_status(self, **changes) -> None:
        self.status_value = replace(self.status_value, **changes)

    def names(self) -> list[str]:
        return [c[0] for c in self.calls]

    # -- VehicleApi ----------------------------------------------------------------------
    def now_us(self) -> int:
        return self.clock.now_us()

    def status(self) -> VehicleStatus:
        return self.status_value

    def heartbeat_state(self) -> tuple[bool, FlightMode, SystemState]:
        st = self.status_value
        return st.armed, st.mode, st.system_state

    def attitude(self) -> AttitudeEstimate:
        return self.attitude_value

    def imu(self) -> ImuSample | None:
        return self.imu_value

    def mag(self) -> MagSample | None:
        return self.mag_value

    def altitude(self) -> AltitudeEstimate:
        return self.altitude_value

    def gps(self) -> GpsFix | None:
        return self.gps_value

    def home(self) -> GpsFix | None:
        return self.home_value

    def battery(self) -> BatteryStatus:
        return self.battery_value

    def servo_outputs_us(self) -> tuple[int, ...]:
        return self.servos

    def rc_channels_us(self) -> tuple[int, ...]:
        return self.rc

    def attitude_target(self) -> AttitudeTarget | None:
        return self.target if self.status_value.mode is FlightMode.OFFBOARD else None

    def outbox(self):
        return self.clock.now_us(), self.home_value, len(self.texts), 0, self.current

    def outbox_quiet(self, before_us: int, home, current: int) -> bool:
        return (self.clock.now_us() < before_us and self.home_value is home and not self.texts
                and self.current == current)

    def drain_status_text(self) -> list[StatusText]:
        out, self.texts = self.texts, []
        return out

    def _apply(self, name: str, outcome: CommandOutcome | None, args: tuple, **changes):
        self.calls.append((name, *args))
        if outcome is not None and not outcome.accepted:
            return outcome
        if changes:
            self.set_status(**changes)
        return CommandOutcome(True)

    def arm(self, force: bool = False) -> CommandOutcome:
        return self._apply("arm", self.arm_outcome if not force else None, (force,), armed=True)

    def disarm(self, force: bool = False) -> CommandOutcome:
        return self._apply("disarm", None, (force,), armed=False)

    def set_mode(self, mode: FlightMode) -> CommandOutcome:
        return self._apply("set_mode", self.mode_outcome, (mode,), mode=mode)

    def calibrate(self, gyro: bool, accel: bool) -> CommandOutcome:
        return self._apply("calibrate", None, (gyro, accel))

    def takeoff(self, altitude_m: float) -> CommandOutcome:
        return self._apply("takeoff", None, (altitude_m,), mode=FlightMode.AUTO_TAKEOFF)

    def land(self) -> CommandOutcome:
        return self._apply("land", None, (), mode=FlightMode.AUTO_LAND)

    def set_attitude_target(self, target: AttitudeTarget) -> None:
        self.calls.append(("set_attitude_target", target))
        self.target = target

    def set_manual_control(self, control: ManualControl) -> None:
        self.calls.append(("set_manual_control", control))

    def set_rc_override(self, channels_us: Sequence[int]) -> None:
        self.calls.append(("set_rc_override", tuple(channels_us)))

    def gcs_heartbeat(self) -> None:
        self.calls.append(("gcs_heartbeat",))

    def mission_items(self) -> tuple[MissionItem, ...]:
        return self.mission

    def set_mission(self, items: Sequence[MissionItem]) -> CommandOutcome:
        self.calls.append(("set_mission", tuple(items)))
        if self.mission_outcome is not None and not self.mission_outcome.accepted:
            return self.mission_outcome
        self.mission = tuple(items)
        return CommandOutcome(True)

    def clear_mission(self) -> None:
        self.calls.append(("clear_mission",))
        self.mission = ()

    def mission_current(self) -> int:
        return self.current

    def reposition(self, latitude_deg: float, longitude_deg: float, altitude_m: float,
                   yaw_rad: float) -> CommandOutcome:
        """Go to a place / altitude (above home) / heading in hold; NaN = unchanged."""
        return self._apply("reposition", None, (latitude_deg, longitude_deg, altitude_m, yaw_rad))

    def start_mission(self) -> CommandOutcome:
        return self._apply("start_mission", None, (), mode=FlightMode.AUTO_MISSION)
