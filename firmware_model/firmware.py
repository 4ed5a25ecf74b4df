"""The flight software's composition root: modules, topics and the ONE task table.

``Firmware(hal, params, loop_rate_hz=100)`` builds every module against the
HAL, declares the task table (AeroQuad's 100 Hz frame with 50, 10 and 1 Hz
slots, staggered like its 10 Hz tasks) and exposes :attr:`api`, the
:class:`~firmware_model.vehicle_api.VehicleApi` the MAVLink bridge uses; the
bridge, built afterwards, appends its rows with ``scheduler.add_tasks``.  The runner calls :meth:`boot` once, :meth:`spin` on every loop
pass between frames (sensor oversampling) and :meth:`tick` once per frame.
In the control task the active flight mode (one class per mode,
``firmware_model/modes/``) fills the setpoint the PID cascade flies.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from firmware_model.api import FirmwareApi
from firmware_model.bus import Topic
from firmware_model.fast_loop import FastLoop
from firmware_model.hal import Hal
from firmware_model.lib import chain_law
from firmware_model.lib.control_law import PROG_ALT_HOLD
from firmware_model.messages import (
    AltitudeEstimate, AttitudeEstimate, AttitudeTarget, CommandOutcome, FlightMode, ImuSample,
    LandedState, MagSample, PositionEstimate, SensorHealth, SystemState, VehicleStatus,
)
from firmware_model.modes import Frame, build_modes
from firmware_model.modes.base import new_frame
from firmware_model.modules.altitude import AltitudeModule
from firmware_model.modules.battery import BatteryModule, descent_ceiling_us
from firmware_model.modules.commander import AUTO_MODES, PILOT_MODES, SEV_NOTICE, SEV_WARNING, Commander
from firmware_model.modules.estimator import EstimatorModule
from firmware_model.modules.flight_control import FlightControl, Setpoint
from firmware_model.modules.gps_nav_aq import AeroQuadGpsNavigator
from firmware_model.modules.heading_fusion import HeadingFusion
from firmware_model.modules.hover import HoverThrottle
from firmware_model.modules.navigator import Navigator
from firmware_model.modules.pos_control import PosControl
from firmware_model.modules.position import PositionModule
from firmware_model.modules.receiver import ReceiverModule
from firmware_model.modules.sensors import ImuModule, MagModule
from firmware_model.params import ParamRegistry
from firmware_model.scheduler import Scheduler, Task


class Firmware:
    """AeroQuad-style flight software on a hardware-shaped HAL."""

    #: run the imu, estimator and control rows as fused runs where they are due together
    #: (firmware_model/fast_loop.py; compiled laws only).  False: the rows one by one (the
    #: reference the fused runs are proven equal to)
    fuse_fast_loop = True
    #: the control row, where it runs alone, as FastLoop.control (the program case in one path;
    #: with the fused runs only).  False: ``_control_task`` (the reference it is proven equal to)
    fast_control = True

    def __init__(self, hal: Hal, params: ParamRegistry, loop_rate_hz: int = 100,
                 stopwatch: Callable[[], int] | None = None,
                 api=None, compile: Callable | None = None) -> None:
        # api: the FirmwareApi of the firmware this one replaces (a reboot), rebound here
        # compile: the builder's hook for the per-frame laws (firmware_model.lib.law_compiler):
        # None flies the readable reference classes, a callable (numba.njit) their compiled laws
        self.compile = compile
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
        self.position_topic: Topic[PositionEstimate] = Topic("position")
        #: the fast loop's chain buffer (firmware_model/lib/chain_law.py), whose parts are the
        #: IMU, DCM and control laws' buffers; None: each module allocates its own
        self._chain_b = chain = (np.zeros(chain_law.LEN) if compile is not None and self.fuse_fast_loop
                                 else None)
        part = (lambda a, b: None) if chain is None else (lambda a, b: chain[a:b])
        self.imu = ImuModule(hal, params, self.imu_topic, compile=compile,
                             buffer=part(chain_law.IMU, chain_law.DCM))
        self.mag = MagModule(hal, params, self.mag_topic)
        self.estimator = EstimatorModule(params, self.imu_topic, self.mag_topic, self.attitude_topic,
                                         compile=compile, buffer=part(chain_law.DCM, chain_law.CTL))
        self.altitude = AltitudeModule(hal, self.imu_topic, self.attitude_topic, self.altitude_topic,
                                       compile=compile)
        self.position = PositionModule(hal, self.imu_topic, self.attitude_topic, self.position_topic)
        self.heading_fusion = HeadingFusion(self.imu_topic, self.mag_topic)
        self.receiver = ReceiverModule(hal, params)
        self.battery = BatteryModule(hal, params)
        self.commander = Commander(params, now)
        self.navigator = Navigator(params, now, self.commander.say)
        self.control = FlightControl(hal, params, compile=compile,
                                     buffer=part(chain_law.CTL, chain_law.CTL_RUN))
        self.pos_control = PosControl(params)
        self.hover = HoverThrottle(params)
        self.setpoint = Setpoint()
        self.offboard_target: AttitudeTarget | None = None
        self.home = None
        #: a reboot was asked for (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN); the runner performs it
        self.reboot_requested = False
        self._mag_ok = True
        #: AeroQuad auto-descent ramp: (start µs, start throttle µs), None until the alarm
        self._bat_ramp: tuple[int, int] | None = None
        #: AeroQuad's GPS navigator state (AQ_NAV 1), shared by its position hold and navigation
        self.aq_gps = AeroQuadGpsNavigator()
        self.modes = build_modes(self)
        self._wire_commander()
        self._wire_navigator()
        fast = loop_rate_hz
        self._frame_dt_s = 1.0 / fast
        self._ctl_version = -1               # parameter version the control task's settings are from
        self._ctl_mode = self._ctl_mode_obj = None   # the control task's mode and its class
        #: the mode's program for the control law's call (see the end of _control_task), None: its run
        self._ctl_prog: tuple | None = None
        #: the fused imu/estimator/control runs (None: the rows one by one)
        self.fast_loop = FastLoop(self) if self.fuse_fast_loop and FastLoop.applies(self) else None
        control_row = (self.fast_loop.control if self.fast_loop is not None and self.fast_control
                       and FastLoop.flies_control(self) else self._control_task)
        #      name          fn                       rate  budget prio phase   why this order
        tasks = [
            Task("imu", self.imu.run_frame, fast, 60, 0),            # evaluate this frame's IMU first
            Task("estimator", self.estimator.run, fast, 80, 10),     # DCM needs this frame's IMU
            Task("receiver", self.receiver.run, 50, 40, 20),         # AeroQuad 50 Hz readPilotCommands
            Task("commander", self._commander_task, 50, 60, 30),     # gestures, modes, failsafes
            Task("altitude", self.altitude.run, 50, 60, 40, 1),      # range finder + KF, odd frames
            Task("position", self.position.run, 50, 40, 45, 1),      # GPS + IMU position, after altitude
            # setpoints, PIDs, mixer, PWM; SCHED_AQ_ORDER 1: before the pilot commands, as AeroQuad's loop
            Task("control", control_row, fast, 120, 15 if params.get("SCHED_AQ_ORDER") else 50),
            Task("mag", self._mag_task, 10, 40, 60),                 # AeroQuad 10 Hz task 1 (+ heading fusion)
            Task("battery", self.battery.run, 10, 30, 70, 1),        # AeroQuad 10 Hz task 2 (staggered)
            Task("home", self._capture_home, 10, 10, 75, 3),         # first GPS fix becomes home
            Task("storage", self._storage_task, 1, 500, 80, 2),      # save changed parameters
        ]
        self.scheduler = Scheduler(fast, tasks, stopwatch=stopwatch)
        if self.fast_loop is not None:
            self.scheduler.fuse(("imu", "estimator", "control"), self.fast_loop.imu_estimator_control)
            self.scheduler.fuse(("imu", "estimator"), self.fast_loop.imu_estimator)
        if api is None:
            api = FirmwareApi(self)
        else:                                # a reboot: the old API now speaks for this firmware
            api.bind(self)
        self.api = api

    # -- wiring ------------------------------------------------------------------------
    def _wire_commander(self) -> None:
        c = self.commander
        c.prearm_inputs = self._prearm_inputs
        c.on_arm = self._on_arm
        c.on_disarm = self._on_disarm
        c.on_calibrate = self._on_calibrate_gesture
        c.on_mode = self._on_mode
        c.enter_mode = self._enter_mode
        c.mode_refusal = lambda m: self.modes[m].refusal()

    def _wire_navigator(self) -> None:
        nav, pos = self.navigator, self.position
        nav.to_local = pos.to_local

        def home_ne():
            h = self.home
            return None if h is None else pos.to_local(h.latitude_deg, h.longitude_deg)
        nav.home_ne = home_ne
        nav.home_alt_msl_m = lambda: None if self.home is None else self.home.altitude_msl_m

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
        self.pos_control.reset()
        self.battery.reset_alarm()
        self._bat_ramp = None
        self.home = self.hal.gps.latest() or self.home
        att = self.attitude_topic.latest
        self.control.hold_heading_rad = att.euler_rad[2] if att else None
        if self.commander.mode in AUTO_MODES:
            self._enter_mode(self.commander.mode, False)

    def _on_calibrate_gesture(self) -> None:
        self.imu.start_calibration(gyro=True, accel=True)
        self.control.zero_integrals()

    def _on_disarm(self) -> None:
        self.control.reset_flight()
        self.navigator.live = False
        self.navigator.phase = "idle"
        self.hover.save()

    def current_frame(self) -> Frame:
        att = self.attitude_topic.latest
        alt = self.altitude_topic.latest
        return new_frame(att, alt.height_m if alt else 0.0, alt.climb_m_s if alt else 0.0,
                     att.euler_rad[2] if att else 0.0, self.position_topic.latest, self._frame_dt_s)

    def _enter_mode(self, mode: FlightMode, check: bool) -> CommandOutcome:
        """The mode class accepts (and initialises) or refuses; failsafes pass check=False."""
        out = self.modes[mode].enter(self.current_frame(), check)
        if out.accepted:
            self.control.zero_integrals()
        return out

    def _on_mode(self, mode: FlightMode) -> None:
        """After a mode change (the mode class was entered in ``_enter_mode``)."""

    def crash_detected(self, time_s: float, impact_m_s: float) -> None:
        """The runner saw the vehicle hit the ground (the simulation's crash detector)."""
        self.commander.crash(time_s, impact_m_s)

    def request_reboot(self) -> CommandOutcome:
        if self.commander.armed:
            return CommandOutcome(False, "Reboot denied: armed")
        self.reboot_requested = True
        self.commander.say(SEV_NOTICE, "Rebooting")
        return CommandOutcome(True)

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
        rx = self.receiver
        in_flight = self.control.in_flight
        c.run_sticks(rx.commands_us, in_flight, rx.rc_seen and not rx.rc_lost)   # rc_present
        gyro_ok, accel_ok = self.imu.healthy()
        mag_ok = self.mag.healthy() or not self.mag.present
        if mag_ok != self._mag_ok:           # a compass dying is a warning, not a failsafe
            self._mag_ok = mag_ok
            c.say(SEV_NOTICE if mag_ok else SEV_WARNING,
                  "Compass back" if mag_ok else "Compass failed: heading from gyro only")
        # the receiver flies a manual mode unless a ground station's joystick does
        mode = c.mode
        rc_in_control = mode in PILOT_MODES and not rx.gcs_controlled
        # the offboard age matters only in OFFBOARD (no failsafe enters OFFBOARD)
        c.check_failsafes(rx.rc_lost, rc_in_control,
                          self.offboard_age_s() if mode is FlightMode.OFFBOARD else None,
                          self.battery.alarm_latched, gyro_ok, accel_ok, in_flight,
                          rx.pilot_present)

    def _control_task(self) -> None:
        """The active mode fills the setpoint; the cascade, mixer and PWM follow.

        A mode whose per-frame setpoint is arithmetic (``Mode.program``: fcsim's ALT_HOLD, RATE,
        ATTITUDE) flies it in the control law's call while the mode, the parameter version and
        the vehicle's state allow (armed, an attitude estimate; ALT_HOLD: a height estimate;
        RATE and ATTITUDE: no failsafe, the throttle stick not centred on hover); the frame
        before it, and every frame of the other modes, runs the mode's ``run`` here."""
        c = self.commander
        prog = self._ctl_prog
        if prog is not None and c.mode is self._ctl_mode and self.params.version == self._ctl_version and c.armed:
            att = self.attitude_topic.latest
            alt = self.altitude_topic.latest
            if att is not None:
                control = self.control
                if self._ctl_hdg_fusion:
                    control.heading_override_rad = heading = self.heading_fusion.heading_rad
                else:
                    heading = None
                if prog[0] == PROG_ALT_HOLD:
                    if alt is not None:
                        control.fly_alt_hold(self.setpoint, self.receiver.commands_us, att, alt.height_m,
                                             alt.climb_m_s, heading, self.hover, prog, self._frame_dt_s)
                        return
                elif c.failsafe is None and not (prog[4] and self.receiver.joystick_throttle):
                    if alt is None:
                        height_m = climb_m_s = 0.0
                    else:
                        height_m, climb_m_s = alt.height_m, alt.climb_m_s
                    control.fly_sticks(self.setpoint, self.receiver.commands_us, att, height_m,
                                       climb_m_s, heading, self.hover, prog, self._frame_dt_s)
                    return
        sp = self.setpoint
        # current_frame, inlined (the one Frame of this frame)
        att = self.attitude_topic.latest
        alt = self.altitude_topic.latest
        if alt is None:
            height_m = climb_m_s = 0.0
        else:
            height_m, climb_m_s = alt.height_m, alt.climb_m_s
        frame = new_frame(att, height_m, climb_m_s, att.euler_rad[2] if att is not None else 0.0,
                          self.position_topic.latest, self._frame_dt_s)
        mode = c.mode
        if mode is not self._ctl_mode:       # the mode object, looked up once per mode change
            self._ctl_mode = mode
            self._ctl_mode_obj = self.modes[mode]
        m = self._ctl_mode_obj
        stick = m.run(sp, frame)
        p = self.params
        if p.version != self._ctl_version:   # the task's settings, once per parameter version
            self._ctl_version = p.version
            self._ctl_bat_descent = int(p.get("FS_BAT_ACTION")) == 1
            self._ctl_hdg_fusion = p.get("HDG_FUSION")
        alt_sp = sp.altitude_m
        if (alt_sp is None and c.failsafe == "battery" and self._ctl_bat_descent
                and not m.throttle_is_held()):
            sp.throttle_us = min(sp.throttle_us, self._battery_ceiling_us(sp.throttle_us))
        if alt_sp is None:
            stick = min(stick, sp.throttle_us)
        control, hover = self.control, self.hover
        control.hover_us = hover.hover_us
        control.heading_override_rad = self.heading_fusion.heading_rad if self._ctl_hdg_fusion else None
        armed = c.armed
        # the hover throttle learns from the frames flown under the altitude controller
        learn = hover if armed and alt_sp is not None and att is not None else None
        control.run(armed, sp, att, height_m, climb_m_s, stick, learn, self._frame_dt_s)
        # the next frames' program (control.run read this parameter version's settings)
        prog = m.program() if control.law_programs() else None
        if prog is not None:
            # (kind, learn, max_tilt_rad, rate_m_s, a joystick's throttle would be centred)
            kind = prog[0]
            learn = hover.learning() if kind == PROG_ALT_HOLD else False
            prog = (kind, learn, prog[1], prog[2], kind != PROG_ALT_HOLD and hover.stick_curve() == 0)
        self._ctl_prog = prog

    def _battery_ceiling_us(self, throttle_us: int) -> int:
        """The auto-descent throttle ceiling (FS_BAT_ACTION 1).

        FS_BAT_THR_US 0 (fcsim): just under this vehicle's hover throttle, at once
        (AeroQuad's 1450 µs is for 1-2 kg frames). Otherwise AeroQuad's ramp from the
        throttle at the alarm to FS_BAT_THR_US over FS_BAT_RAMP_S.
        """
        target = int(self.params.get("FS_BAT_THR_US"))
        if target <= 0:
            return int(self.hover.hover_us) - 30
        now = self.hal.clock.now_us()
        if self._bat_ramp is None:
            self._bat_ramp = (now, max(int(throttle_us), target))
        t0, start = self._bat_ramp
        return descent_ceiling_us(start, target, (now - t0) // 1000, int(self.params.get("FS_BAT_RAMP_S") * 1000))

    def _mag_task(self) -> None:
        """AeroQuad 10 Hz task 1: the magnetometer, then (HDG_FUSION 1) the MARG heading filter."""
        self.mag.run()
        if self.params.get("HDG_FUSION"):
            self.heading_fusion.run()

    def _capture_home(self) -> None:
        """Home is the first GPS fix after boot, then where the vehicle arms."""
        if self.home is None:
            self.home = self.hal.gps.latest()

    def _storage_task(self) -> None:
        if not self.commander.armed and self.params.get("SYS_AUTOSAVE"):
            self.params.save_if_dirty(self.hal.storage)

    # -- status ----------------------------------------------------------------------
    def status_parts(self) -> tuple[bool, tuple, LandedState, tuple[bool, ...], tuple[bool, ...]]:
        """``(armed, failures, landed, present, healthy)`` of :meth:`status`: the pre-arm failures
        (``()`` while armed), the landed state, and the present and healthy flags as tuples in
        :class:`SensorHealth`'s field order. What SYS_STATUS and EXTENDED_SYS_STATE say, without
        building the status and its two sensor records (the bridge's busy tick reads it through
        ``FirmwareApi.sys_status_state``)."""
        c = self.commander
        imu, receiver, battery = self.imu, self.receiver, self.battery.status
        gyro_ok, accel_ok = imu.healthy()
        alt = self.altitude_topic.latest
        gps = self.hal.gps.latest() is not None
        rc = receiver.rc_seen
        #          gyro, accel, mag, baro, rangefinder, gps, rc, battery, motors
        present = (imu.gyro.detected, imu.accel.detected, self.mag.present, False,
                   self.altitude.present, gps, rc, battery.voltage_v > 0.5, True)
        healthy = (gyro_ok and imu.gyro_calibrated, accel_ok, self.mag.healthy(), False,
                   bool(alt and alt.valid), gps, rc and not receiver.rc_lost, not battery.critical, True)
        armed = c.armed
        failures = c.prearm_failures() if not armed else ()
        if not armed or not self.control.in_flight:
            landed = LandedState.ON_GROUND
        elif c.mode is FlightMode.AUTO_TAKEOFF:
            landed = LandedState.TAKEOFF
        elif self.modes[c.mode].landing():
            landed = LandedState.LANDING
        else:
            landed = LandedState.IN_AIR
        return armed, failures, landed, present, healthy

    def status(self) -> VehicleStatus:
        armed, failures, landed, present, healthy = self.status_parts()
        c = self.commander
        return VehicleStatus(self.hal.clock.now_us(), armed, c.mode, self._system_state(),
                             landed, self.control.in_flight, not failures, failures, c.failsafe,
                             SensorHealth(*present), SensorHealth(*healthy))

    def _system_state(self) -> SystemState:
        c = self.commander
        if c.crashed or c.failsafe in ("gyro_failure",):
            return SystemState.EMERGENCY
        if c.failsafe is not None:
            return SystemState.CRITICAL
        if self.imu.calibrating:
            return SystemState.CALIBRATING
        return SystemState.ACTIVE if c.armed else SystemState.STANDBY

    def heartbeat_state(self) -> tuple[bool, FlightMode, SystemState]:
        """``(armed, mode, system_state)`` of :meth:`status`, without its sensor and pre-arm
        checks: what a heartbeat says, cheap enough to look at every few frames."""
        c = self.commander
        return c.armed, c.mode, self._system_state()
