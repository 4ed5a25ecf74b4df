"""The flight software's composition root: modules, topics and the ONE task table.

``Firmware(hal, params, loop_rate_hz=100, extra_tasks=())`` builds every
module against the HAL, declares the task table (AeroQuad's 100 Hz frame with
50, 10 and 1 Hz slots, staggered like its 10 Hz tasks) and exposes
:attr:`api`, the :class:`~firmware_model.vehicle_api.VehicleApi` the MAVLink
bridge uses.  The runner calls :meth:`boot` once, :meth:`spin` on every loop
pass between frames (sensor oversampling) and :meth:`tick` once per frame.
"""
from __future__ import annotations

import math
from typing import Callable, Iterable

from firmware_model.bus import Topic
from firmware_model.hal import Hal
from firmware_model.lib.rc import Channel
from firmware_model.messages import (
    AltitudeEstimate, AttitudeEstimate, AttitudeTarget, FlightMode, ImuSample, LandedState,
    MagSample, SensorHealth, SystemState, VehicleStatus,
)
from firmware_model.modules.altitude import AltitudeModule
from firmware_model.modules.battery import BatteryModule
from firmware_model.modules.commander import AUTO_MODES, SEV_NOTICE, SEV_WARNING, Commander
from firmware_model.modules.estimator import EstimatorModule
from firmware_model.modules.flight_control import (
    FlightControl, Setpoint, level_setpoint, stick_setpoint, target_setpoint,
)
from firmware_model.modules.navigator import Navigator
from firmware_model.modules.receiver import ReceiverModule
from firmware_model.modules.sensors import ImuModule, MagModule
from firmware_model.params import ParamRegistry
from firmware_model.scheduler import Scheduler, Task

ALT_STICK_DEADBAND_US = 90


class Firmware:
    """AeroQuad-style flight software on a hardware-shaped HAL."""

    def __init__(self, hal: Hal, params: ParamRegistry, loop_rate_hz: int = 100,
                 extra_tasks: Iterable[Task] = (), stopwatch: Callable[[], int] | None = None) -> None:
        if loop_rate_hz % 100:
            raise ValueError(f"loop_rate_hz {loop_rate_hz} must be a multiple of 100 (AeroQuad's frame)")
        self.hal = hal
        self.params = params
        self.loop_rate_hz = loop_rate_hz
        now = hal.clock.now_us
        self.imu_topic: Topic[ImuSample] = Topic("imu")
        self.mag_topic: Topic[MagSample] = Topic("mag")
        self.attitude_topic: Topic[AttitudeEstimate] = Topic("attitude")
        self.altitude_topic: Topic[AltitudeEstimate] = Topic("altitude")
        self.imu = ImuModule(hal, params, self.imu_topic)
        self.mag = MagModule(hal, params, self.mag_topic)
        self.estimator = EstimatorModule(params, self.imu_topic, self.mag_topic, self.attitude_topic)
        self.altitude = AltitudeModule(hal, self.imu_topic, self.attitude_topic, self.altitude_topic)
        self.receiver = ReceiverModule(hal, params)
        self.battery = BatteryModule(hal, params)
        self.commander = Commander(params, now)
        self.navigator = Navigator(params, now, self.commander.say)
        self.control = FlightControl(hal, params)
        self.setpoint = Setpoint()
        self.offboard_target: AttitudeTarget | None = None
        self.home = None
        self._mag_ok = True
        self._wire_commander()
        fast = loop_rate_hz
        #      name          fn                       rate  budget prio phase   why this order
        tasks = [
            Task("imu", self.imu.run_frame, fast, 60, 0),            # evaluate this frame's IMU first
            Task("estimator", self.estimator.run, fast, 80, 10),     # DCM needs this frame's IMU
            Task("receiver", self.receiver.run, 50, 40, 20),         # AeroQuad 50 Hz readPilotCommands
            Task("commander", self._commander_task, 50, 60, 30),     # gestures, modes, failsafes
            Task("altitude", self.altitude.run, 50, 60, 40, 1),      # range finder + KF, odd frames
            Task("control", self._control_task, fast, 120, 50),      # setpoints, PIDs, mixer, PWM
            Task("mag", self.mag.run, 10, 40, 60),                   # AeroQuad 10 Hz task 1
            Task("battery", self.battery.run, 10, 30, 70, 1),        # AeroQuad 10 Hz task 2 (staggered)
            Task("home", self._capture_home, 10, 10, 75, 3),         # first GPS fix becomes home
            Task("storage", self._storage_task, 1, 500, 80, 2),      # save changed parameters
        ]
        self._frame_dt_s = 1.0 / fast
        self.scheduler = Scheduler(fast, tasks + list(extra_tasks), stopwatch=stopwatch)
        from firmware_model.api import FirmwareApi  # local: api imports this module's types
        self.api = FirmwareApi(self)

    # -- wiring ------------------------------------------------------------------------
    def _wire_commander(self) -> None:
        c = self.commander
        c.prearm_inputs = self._prearm_inputs
        c.on_arm = self._on_arm
        c.on_disarm = self._on_disarm
        c.on_mode = self._on_mode

    def _prearm_inputs(self) -> dict:
        att = self.attitude_topic.latest
        alt = self.altitude_topic.latest
        gyro_ok, accel_ok = self.imu.healthy()
        age = self.offboard_age_s()
        return {
            "calibrating": self.imu.calibrating,
            "gyro_calibrated": self.imu.gyro_calibrated,
            "gyro_ok": gyro_ok, "accel_ok": accel_ok,
            "q_ned_frd": att.q_ned_frd if att else None,
            "throttle_us": self.receiver.throttle_us,
            "battery_critical": self.battery.status.critical,
            "battery_v": self.battery.status.voltage_v,
            "rc_lost": self.receiver.rc_lost,
            "offboard_fresh": age is not None and age <= self.params.get("FS_OFFB_TIMEOUT"),
            "altitude_ok": alt is not None and alt.valid,
        }

    def _on_arm(self) -> None:
        self.control.zero_integrals()
        self.battery.reset_alarm()
        self.home = self.hal.gps.latest() or self.home
        att = self.attitude_topic.latest
        self.control.hold_heading_rad = att.euler_rad[2] if att else None
        if self.commander.mode in AUTO_MODES:
            self._on_mode(self.commander.mode)

    def _on_disarm(self) -> None:
        self.control.reset_flight()

    def _on_mode(self, mode: FlightMode) -> None:
        self.control.zero_integrals()
        alt = self.altitude_topic.latest
        att = self.attitude_topic.latest
        h = alt.height_m if alt else 0.0
        yaw = att.euler_rad[2] if att else 0.0
        if mode in AUTO_MODES:
            self.navigator.enter(mode, h, yaw)
        elif mode is FlightMode.ALT_HOLD:
            self.control.altitude_target_m = h

    # -- runner entry points ---------------------------------------------------------
    def boot(self) -> None:
        """AeroQuad setup(): parameters, drivers; calibrations start (non-blocking)."""
        self.imu.boot()
        self.mag.boot()
        self.altitude.boot()

    def spin(self) -> None:
        """One main-loop pass between frames: oversample the IMU."""
        self.imu.spin()

    def tick(self) -> None:
        """One frame of the task table."""
        self.scheduler.tick()

    # -- tasks -----------------------------------------------------------------------
    def offboard_age_s(self) -> float | None:
        t = self.offboard_target
        return None if t is None else (self.hal.clock.now_us() - t.timestamp_us) * 1e-6

    def _commander_task(self) -> None:
        c = self.commander
        in_flight = self.control.in_flight
        c.run_sticks(self.receiver.commands_us, in_flight)
        gyro_ok, accel_ok = self.imu.healthy()
        mag_ok = self.mag.healthy() or not self.mag.present
        if mag_ok != self._mag_ok:           # a compass dying is a warning, not a failsafe
            self._mag_ok = mag_ok
            c.say(SEV_NOTICE if mag_ok else SEV_WARNING,
                  "Compass back" if mag_ok else "Compass failed: heading from gyro only")
        rc_in_control = c.mode in (FlightMode.RATE, FlightMode.ATTITUDE, FlightMode.ALT_HOLD)
        c.check_failsafes(self.receiver.rc_lost, rc_in_control, self.offboard_age_s(),
                          self.battery.alarm_latched, gyro_ok, accel_ok, in_flight)

    def _control_task(self) -> None:
        c = self.commander
        sp = self.setpoint
        att = self.attitude_topic.latest
        alt = self.altitude_topic.latest
        height = alt.height_m if alt else 0.0
        climb = alt.climb_m_s if alt else 0.0
        yaw = att.euler_rad[2] if att else 0.0
        mode = c.mode
        cmds = self.receiver.commands_us
        max_tilt = math.radians(self.params.get("ATT_MAX_DEG"))
        stick = cmds[Channel.THROTTLE]
        if mode in (FlightMode.RATE, FlightMode.ATTITUDE):
            stick_setpoint(sp, cmds, mode, max_tilt)
        elif mode is FlightMode.ALT_HOLD:
            stick_setpoint(sp, cmds, FlightMode.ATTITUDE, max_tilt)
            self._alt_hold(sp, stick, height)
        elif mode is FlightMode.OFFBOARD:
            t = self.offboard_target
            target_setpoint(sp, t.q_ned_frd if t else None, t.body_rates_rad_s if t else None,
                            t.thrust_norm if t else 0.0, 1000)
            stick = sp.throttle_us
        else:
            if c.armed and self.navigator.run(self._frame_dt_s, height, climb, yaw):
                c.disarm(force=True, source="landed")
            level_setpoint(sp, self.navigator.yaw_rad)
            sp.altitude_m = self.navigator.altitude_m
            sp.climb_m_s = self.navigator.climb_m_s
            if mode is FlightMode.AUTO_TAKEOFF and self.navigator.takeoff_complete(height):
                c.set_mode(FlightMode.AUTO_LOITER, source="navigator")
            stick = 1500 if c.armed else 1000
        if c.failsafe == "battery" and int(self.params.get("FS_BAT_ACTION")) == 1 and sp.altitude_m is None:
            # AeroQuad auto-descent caps the throttle; its 1450 µs is for 1-2 kg frames,
            # here the cap sits just under this vehicle's hover throttle
            sp.throttle_us = min(sp.throttle_us, int(self.params.get("ALT_HOVER_US")) - 30)
        if sp.altitude_m is None:
            stick = min(stick, sp.throttle_us)
        self.control.run(c.armed, sp, att, height, climb, stick_us=stick)

    def _alt_hold(self, sp: Setpoint, stick_us: int, height_m: float) -> None:
        ctl = self.control
        if ctl.altitude_target_m is None:
            ctl.altitude_target_m = height_m
        rate = self.params.get("ALT_RATE_M_S")
        if stick_us > 1500 + ALT_STICK_DEADBAND_US:
            sp.climb_m_s = rate
        elif stick_us < 1500 - ALT_STICK_DEADBAND_US:
            sp.climb_m_s = -rate
        else:
            sp.climb_m_s = 0.0
        sp.altitude_m = ctl.altitude_target_m + sp.climb_m_s * self._frame_dt_s

    def _capture_home(self) -> None:
        """Home is the first GPS fix after boot, then where the vehicle arms."""
        if self.home is None:
            self.home = self.hal.gps.latest()

    def _storage_task(self) -> None:
        if not self.commander.armed and self.params.get("SYS_AUTOSAVE"):
            self.params.save_if_dirty(self.hal.storage)

    # -- status ----------------------------------------------------------------------
    def status(self) -> VehicleStatus:
        c = self.commander
        gyro_ok, accel_ok = self.imu.healthy()
        alt = self.altitude_topic.latest
        present = SensorHealth(gyro=self.imu.gyro.detected, accel=self.imu.accel.detected,
                               mag=self.mag.present, rangefinder=self.altitude.present,
                               gps=self.hal.gps.latest() is not None, rc=self.receiver.rc_seen,
                               battery=self.battery.status.voltage_v > 0.5, motors=True)
        healthy = SensorHealth(gyro=gyro_ok and self.imu.gyro_calibrated, accel=accel_ok,
                               mag=self.mag.healthy(), rangefinder=bool(alt and alt.valid),
                               gps=present.gps, rc=self.receiver.rc_seen and not self.receiver.rc_lost,
                               battery=not self.battery.status.critical, motors=True)
        failures = c.prearm_failures() if not c.armed else ()
        in_flight = self.control.in_flight
        if not c.armed or not in_flight:
            landed = LandedState.ON_GROUND
        elif c.mode is FlightMode.AUTO_TAKEOFF:
            landed = LandedState.TAKEOFF
        elif c.mode is FlightMode.AUTO_LAND:
            landed = LandedState.LANDING
        else:
            landed = LandedState.IN_AIR
        if c.failsafe in ("gyro_failure",):
            state = SystemState.EMERGENCY
        elif c.failsafe is not None:
            state = SystemState.CRITICAL
        elif self.imu.calibrating:
            state = SystemState.CALIBRATING
        else:
            state = SystemState.ACTIVE if c.armed else SystemState.STANDBY
        return VehicleStatus(self.hal.clock.now_us(), c.armed, c.mode, state, landed, in_flight,
                             not failures, failures, c.failsafe, present, healthy)
