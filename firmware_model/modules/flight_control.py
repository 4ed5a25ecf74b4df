"""AeroQuad's ``processFlightControl`` (100 Hz): setpoints → PID cascade → mixer → PWM.

The cascade is AeroQuad's (``FlightControlProcessor.h``): rate mode PIDs on the gyro;
attitude mode angle PIDs feeding inner "attitude gyro" PIDs; yaw is a rate
loop with heading hold on top.  The control pitch axis is nose-down positive
(AeroQuad negates pitch and gyro y), which the mixer table expects.

Where the setpoint comes from depends on the mode: the sticks (RATE,
ATTITUDE, ALT_HOLD), an offboard target (OFFBOARD) or the navigator (AUTO_*
and failsafe descents); the altitude controller replaces the throttle stick in
ALT_HOLD and AUTO modes.
"""
from __future__ import annotations

import math
import struct

import numpy as np

from firmware_model.hal import Hal
from firmware_model.lib import control_law as CL
from firmware_model.lib import quat
from firmware_model.lib.law_compiler import compiled
from firmware_model.lib.mixer import QUAD_X, MotorLimits, motor_outputs
from firmware_model.lib.pid import PidGains, PidState, update_pid, zero_integral
from firmware_model.lib.rc import ANGLE_RAD_PER_US, MIDCOMMAND_US, RATE_RAD_S_PER_US, Channel
from firmware_model.modules.heading_aq import AeroQuadHeadingHold
from firmware_model.messages import AttitudeEstimate, FlightMode
from firmware_model.params import ParamRegistry

#: the law's per-frame inputs and outputs, each one struct call on its buffer (byte offsets)
_pack_inputs = struct.Struct(CL.INPUTS_FORMAT).pack_into
_unpack_outputs = struct.Struct(CL.OUTPUTS_FORMAT).unpack_from
_IN_AT, _OUT_AT = 8 * CL.NOW, 8 * CL.IN_FLIGHT
#: fcsim ALT_HOLD's program (FlightControl.fly_alt_hold): its settings, inputs, outputs
_pack_settings = struct.Struct(CL.PROGRAM_SETTINGS_FORMAT).pack_into
_pack_program = struct.Struct(CL.PROGRAM_INPUTS_FORMAT).pack_into
_unpack_program = struct.Struct(CL.PROGRAM_OUTPUTS_FORMAT).unpack_from
_SET_AT, _PROG_AT = 8 * CL.P_HDG_MODE, 8 * CL.PROG
_unpack_cmd, _CMD_AT = struct.Struct("@3d").unpack_from, 8 * CL.CMD

#: PIDs zeroed by AeroQuad's zeroIntegralError (not heading, not the inner attitude-gyro loops)
ZEROED_ON_ARM = ("rate_roll", "rate_pitch", "yaw", "att_roll", "att_pitch", "alt")
ALT_MODES = (FlightMode.ALT_HOLD, FlightMode.AUTO_TAKEOFF, FlightMode.AUTO_LOITER,
             FlightMode.AUTO_MISSION, FlightMode.AUTO_LAND)


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Setpoint:
    """What the active source asks for this frame (mutable, reused every frame)."""

    __slots__ = ("roll_rad", "pitch_rad", "yaw_rad", "yaw_rate_rad_s", "rates_rad_s",
                 "throttle_us", "altitude_m", "climb_m_s", "rate_mode")

    def __init__(self) -> None:
        self.roll_rad = 0.0
        self.pitch_rad = 0.0             # NED/FRD sign: nose up positive
        self.yaw_rad: float | None = None    # heading target (None: rate only)
        self.yaw_rate_rad_s = 0.0
        self.rates_rad_s: tuple[float, float, float] | None = None  # body rates (rate mode)
        self.throttle_us = 1000
        self.altitude_m: float | None = None  # altitude target (None: throttle as given)
        self.climb_m_s = 0.0
        self.rate_mode = False


class FlightControl:
    """``compile``: the builder's hook (``firmware_model.lib.law_compiler``).  None flies the
    readable cascade below; a hook flies :func:`~firmware_model.lib.control_law.control_step`
    compiled, its seven PIDs' states in the law's buffer behind :class:`PidSlot` views
    (``self.pid`` reads the same either way).  ``in_flight``, ``hold_heading_rad`` and
    ``altitude_target_m`` live in that buffer's slots on both paths (so the law's call
    updates them in place), behind properties that read and write them as before."""

    def __init__(self, hal: Hal, params: ParamRegistry, compile=None, buffer=None) -> None:
        # buffer: the law's buffer when the composition root holds it (see ImuModule)
        self._hal = hal
        self._params = params
        self._version = -1
        self.pid = {name: PidState() for name in
                    ("rate_roll", "rate_pitch", "yaw", "att_roll", "att_pitch", "att_gyro_roll",
                     "att_gyro_pitch", "heading", "alt", "zdamp")}
        self._law = None if compile is None else compiled(CL.control_step, compile)
        self._b = np.zeros(CL.LEN) if buffer is None else buffer
        self._m = memoryview(self._b)
        self._mi = self._m.cast("B").cast("q")       # the int64 slots (THR_INT, OUT_INT)
        if self._law is not None:
            for k, name in enumerate(CL.PID_NAMES):
                self.pid[name] = CL.PidSlot(self._m, k * CL.PID_SLOTS)
            for k, row in enumerate(QUAD_X):
                o = CL.MIX + 4 * k
                self._m[o:o + 4] = np.array((row.throttle, row.pitch, row.roll, row.yaw), dtype=float)
        self._prog = None                    # the program whose settings the law's buffer holds
        self.gains: dict[str, PidGains] = {}
        self.limits = MotorLimits()
        self.in_flight = False
        self.motors_us: list[int] = [1000, 1000, 1000, 1000]
        self.axis_cmd = (0.0, 0.0, 0.0)
        self.throttle_us = 1000
        self.hold_heading_rad = None
        self.altitude_target_m = None
        #: the altitude controller's base throttle (learnt, firmware_model.modules.hover); None: ALT_HOVER_US
        self.hover_us: float | None = None
        #: heading for the heading hold from AeroQuad's MARG heading filter (HDG_FUSION 1); None: the estimator's yaw
        self.heading_override_rad: float | None = None
        #: AeroQuad's heading hold (HDG_CAPTURE_MS > 0)
        self.heading_aq = AeroQuadHeadingHold()

    # -- the state the law's call updates in place (its buffer's slots) -----------------
    @property
    def in_flight(self) -> bool:
        """AeroQuad's ``inFlight``: set once the throttle passes the armed minimum, until disarm."""
        return self._m[CL.IN_FLIGHT] != 0.0

    @in_flight.setter
    def in_flight(self, v: bool) -> None:
        self._m[CL.IN_FLIGHT] = 1.0 if v else 0.0

    @property
    def axis_cmd(self) -> tuple[float, float, float]:
        """The roll, pitch, yaw axis commands of the last armed frame (µs, not truncated)."""
        return _unpack_cmd(self._b, _CMD_AT)

    @axis_cmd.setter
    def axis_cmd(self, v) -> None:
        m = self._m
        m[CL.CMD], m[CL.CMD + 1], m[CL.CMD + 2] = v

    @property
    def throttle_us(self) -> int:
        """The throttle the last armed frame flew (µs)."""
        return self._mi[CL.THR_INT]

    @throttle_us.setter
    def throttle_us(self, v: int) -> None:
        self._mi[CL.THR_INT] = v

    @property
    def hold_heading_rad(self) -> float | None:
        """The heading the heading hold holds (None: none captured)."""
        m = self._m
        return m[CL.HOLD] if m[CL.HOLD_SET] != 0.0 else None

    @hold_heading_rad.setter
    def hold_heading_rad(self, v: float | None) -> None:
        m = self._m
        if v is None:
            m[CL.HOLD_SET] = 0.0
        else:
            m[CL.HOLD_SET], m[CL.HOLD] = 1.0, v

    @property
    def altitude_target_m(self) -> float | None:
        """The altitude controller's target (None: the throttle is flown as given)."""
        m = self._m
        return m[CL.ALT_TARGET] if m[CL.ALT_SET] != 0.0 else None

    @altitude_target_m.setter
    def altitude_target_m(self, v: float | None) -> None:
        m = self._m
        if v is None:
            m[CL.ALT_SET] = 0.0
        else:
            m[CL.ALT_SET], m[CL.ALT_TARGET] = 1.0, v

    def _refresh(self) -> None:
        p = self._params
        self._version = p.version
        g = p.get
        rw, aw = g("RATE_WINDUP"), g("ATT_WINDUP")
        self.gains = {
            "rate_roll": PidGains(g("RATE_RLL_P"), g("RATE_RLL_I"), g("RATE_RLL_D"), rw),
            "rate_pitch": PidGains(g("RATE_PIT_P"), g("RATE_PIT_I"), g("RATE_PIT_D"), rw),
            "yaw": PidGains(g("RATE_YAW_P"), g("RATE_YAW_I"), 0.0, rw),
            "att_roll": PidGains(g("ATT_RLL_P"), g("ATT_RLL_I"), 0.0, aw),
            "att_pitch": PidGains(g("ATT_PIT_P"), g("ATT_PIT_I"), 0.0, aw),
            "att_gyro_roll": PidGains(g("ATT_GYR_RLL_P"), 0.0, g("ATT_GYR_RLL_D"), rw),
            "att_gyro_pitch": PidGains(g("ATT_GYR_PIT_P"), 0.0, g("ATT_GYR_PIT_D"), rw),
            "heading": PidGains(g("HDG_P"), g("HDG_I"), 0.0, 1000.0),
            "alt": PidGains(g("ALT_P"), g("ALT_I"), 0.0, g("ALT_WINDUP")),
            "zdamp": PidGains(g("ALT_ZDAMP_P"), 0.0, 0.0, 1000.0),
        }
        self.limits = MotorLimits(min_armed_us=int(g("MOT_MIN_ARMED")), max_us=int(g("MOT_MAX")))
        # the frame's other settings, read once per parameter version (every set bumps it)
        self._thr_max = int(g("THR_MAX"))
        self._alt_limit_us = g("ALT_LIMIT_US")
        self._alt_hover_us = g("ALT_HOVER_US")
        self._hdg_hold = g("HDG_HOLD")
        self._hdg_capture_ms = g("HDG_CAPTURE_MS")
        self._pid_stale_dt = g("PID_STALE_DT")
        self._yaw_dir = int(g("MOT_YAW_DIR"))
        #: AeroQuad's timed heading capture is configured (it runs when there is no heading target)
        self._timed_capture_cfg = self._hdg_hold and self._hdg_capture_ms > 0
        if self._law is not None:
            m = self._m
            for k, name in enumerate(CL.PID_NAMES):
                gn, o = self.gains[name], k * CL.PID_SLOTS
                m[o + CL.KP], m[o + CL.KI], m[o + CL.KD], m[o + CL.GUARD] = gn.p, gn.i, gn.d, gn.windup_guard
            lim = self.limits
            m[CL.MIN_ARMED], m[CL.MAX_US], m[CL.LOW_STICK] = lim.min_armed_us, lim.max_us, lim.low_stick_us
            m[CL.YAW_DIR] = self._yaw_dir
            m[CL.ALT_LIMIT], m[CL.THR_MAX] = self._alt_limit_us, self._thr_max

    def law_programs(self) -> bool:
        """Whether a mode's program may fly in the law (:meth:`fly_alt_hold`): the law compiled and
        no AeroQuad timed heading capture, for the settings last read."""
        return self._law is not None and not self._timed_capture_cfg

    def zero_integrals(self) -> None:
        now = self._hal.clock.now_us()
        for name in ZEROED_ON_ARM:
            zero_integral(self.pid[name], now)

    def reset_flight(self) -> None:
        """On disarm: AeroQuad clears inFlight."""
        self.in_flight = False
        self.hold_heading_rad = None
        self.altitude_target_m = None
        self.heading_aq = AeroQuadHeadingHold()

    def _pid(self, name: str, target: float, measured: float, now: int) -> float:
        return update_pid(self.pid[name], self.gains[name], target, measured, now, self.in_flight)

    def run(self, armed: bool, sp: Setpoint, att: AttitudeEstimate | None,
            height_m: float, climb_m_s: float, stick_us: int | None = None,
            hover=None, dt_s: float = 0.0) -> list[int]:
        """One frame: returns (and writes) the motor pulses in output-channel order.

        ``stick_us`` is the pilot's throttle for AeroQuad's low-stick rule (motors
        pinned to idle below 1100 µs); default: the throttle being flown.  ``hover``
        (a :class:`~firmware_model.modules.hover.HoverThrottle`, with the frame's ``dt_s``):
        once in flight, learn the hover throttle from this frame
        (``hover.learn(throttle, climb, max(|roll|, |pitch|), dt_s)``; the law learns in its call).
        """
        if self._params.version != self._version:
            self._refresh()
        now = self._hal.clock.now_us()
        if att is None or not armed:
            self.motors_us = motor_outputs(1000, 0, 0, 0, armed=False, throttle_stick_us=1000,
                                           in_flight=False, rate_mode=sp.rate_mode, limits=self.limits)
            self._hal.pwm.write_us(self.motors_us)
            return self.motors_us
        if self._law is not None:
            return self._run_law(sp, att, height_m, climb_m_s, stick_us, now, hover, dt_s)
        roll, pitch, yaw = att.euler_rad
        gx, gy, gz = att.rates_rad_s
        throttle = self._throttle(sp, height_m, climb_m_s, now)
        if sp.rates_rad_s is not None:
            # rate mode: AeroQuad PID 0/1 on the gyro, control pitch nose-down positive
            r_sp, p_sp, y_sp = sp.rates_rad_s
            roll_cmd = self._pid("rate_roll", r_sp, gx, now)
            pitch_cmd = self._pid("rate_pitch", -p_sp, -gy, now)
            yaw_rate = y_sp
        else:
            roll_rate = self._pid("att_roll", sp.roll_rad, roll, now)
            pitch_rate = self._pid("att_pitch", -sp.pitch_rad, -pitch, now)
            roll_cmd = self._pid("att_gyro_roll", roll_rate, gx, now)
            pitch_cmd = self._pid("att_gyro_pitch", pitch_rate, -gy, now)
            yaw_rate = sp.yaw_rate_rad_s
        hdg = yaw if self.heading_override_rad is None else self.heading_override_rad
        yaw_rate += self._heading_hold(sp, hdg, throttle, now)
        yaw_rate = max(-math.pi, min(math.pi, yaw_rate))
        yaw_cmd = self._pid("yaw", yaw_rate, gz, now)
        if armed and throttle > self.limits.min_armed_us:
            self.in_flight = True  # AeroQuad: stays true until disarm
        self.axis_cmd = (roll_cmd, pitch_cmd, yaw_cmd)
        self.throttle_us = throttle
        self.motors_us = motor_outputs(
            throttle, roll_cmd, pitch_cmd, yaw_cmd, armed=True,
            throttle_stick_us=throttle if stick_us is None else stick_us,
            in_flight=self.in_flight, rate_mode=sp.rate_mode,
            yaw_direction=self._yaw_dir, limits=self.limits)
        self._hal.pwm.write_us(self.motors_us)
        if hover is not None and self.in_flight:
            hover.learn(throttle, climb_m_s, max(abs(roll), abs(pitch)), dt_s)
        return self.motors_us

    def _run_law(self, sp: Setpoint, att: AttitudeEstimate, height_m: float, climb_m_s: float,
                 stick_us: int | None, now: int, hover, dt_s: float) -> list[int]:
        """``run`` armed, in the law: the inputs into its buffer in one ``pack_into``, one call,
        the outputs back in one ``unpack_from``.

        AeroQuad's timed heading capture (HDG_CAPTURE_MS > 0, no heading target) stays in
        Python, and with it the throttle it needs: both are computed first (their PIDs are
        independent of the cascade's, and ``inFlight`` changes only after the yaw PID).
        Slots a branch does not use get 0.0 (the law does not read them)."""
        roll, pitch, yaw = att.euler_rad
        ovr = self.heading_override_rad
        hdg = yaw if ovr is None else ovr
        rates = sp.rates_rad_s
        yaw_rate = sp.yaw_rate_rad_s if rates is None else rates[2]
        hdg_mode = yaw_sp_set = yaw_sp = 0.0
        alt_sp = climb_sp = base = 0.0
        thr_mode = 0.0
        timed_capture = self._timed_capture_cfg and sp.yaw_rad is None
        if timed_capture:
            throttle = self._throttle(sp, height_m, climb_m_s, now)
            yaw_rate += self._heading_hold(sp, hdg, throttle, now)
        else:
            alt_sp = sp.altitude_m
            if alt_sp is None:
                self.altitude_target_m = None
                throttle = min(int(sp.throttle_us), self._thr_max)
                alt_sp = 0.0
            else:
                self.altitude_target_m = alt_sp
                thr_mode, climb_sp, throttle = 1.0, sp.climb_m_s, 0.0
                base = self.hover_us
                if base is None:
                    base = self._alt_hover_us
            if self._hdg_hold:
                hdg_mode = 1.0
                target = sp.yaw_rad
                if target is not None:
                    yaw_sp_set, yaw_sp = 1.0, target
        if rates is None:
            mode_rates, sp_a, sp_b = 0.0, sp.roll_rad, sp.pitch_rad
        else:
            mode_rates, sp_a, sp_b = 1.0, rates[0], rates[1]
        gx, gy, gz = att.rates_rad_s
        if stick_us is None:
            stick_set, stick_us = 0.0, 0.0
        else:
            stick_set = 1.0
        if hover is not None and hover.learning():
            learn, value_us = 1.0, hover.value_us
        else:
            learn = value_us = 0.0
        b = self._b
        m = self._m                          # the held heading as it is (the law's slots; the
        hold_set, hold = m[CL.HOLD_SET], m[CL.HOLD]   # law reads HOLD only with HOLD_SET 1.0)
        _pack_inputs(b, _IN_AT, now, mode_rates, sp_a, sp_b, roll, pitch, gx, gy, gz, yaw_rate,
                     stick_set, stick_us, sp.rate_mode, thr_mode, alt_sp, climb_sp, height_m,
                     climb_m_s, base, hdg_mode, hdg, yaw_sp_set, yaw_sp, sp.yaw_rate_rad_s,
                     learn, dt_s, self.in_flight, throttle, hold_set, hold, value_us)
        self._law(b)
        (in_flight, throttle, hold_set, hold, value_us,
         c0, c1, c2, o0, o1, o2, o3) = _unpack_outputs(b, _OUT_AT)
        if learn:
            hover.value_us = value_us
        # in_flight, the held heading, the axis commands and the throttle: the law left them in their slots
        self.motors_us = motors = [int(o0), int(o1), int(o2), int(o3)]
        self._hal.pwm.write_us(motors)
        return motors

    def fly_alt_hold(self, sp: Setpoint, cmds, att: AttitudeEstimate, height_m: float, climb_m_s: float,
                     heading_rad: float | None, hover, prog: tuple, dt_s: float) -> None:
        """One armed ALT_HOLD frame (ALT_HOLD_TYPE 0), the mode's setpoint arithmetic in the law's call.

        The law's program (``control_law.PROG``) runs the operations of ``AltHoldMode.run``
        (``stick_setpoint`` in attitude mode, then ``hold_altitude``) before the cascade, so this
        frame equals that run followed by ``run(True, sp, att, height_m, climb_m_s, stick, hover)``
        for the case the firmware's control task hands it: the law compiled, the settings of this
        parameter version read (``_refresh``), no timed heading capture (the law takes the
        frame's height as the target when none is held, as ``hold_altitude`` does).
        ``prog``: ``(kind, hover.learning(), max_tilt_rad, rate_m_s, ...)`` of this parameter
        version, a new tuple per version (its settings are written into the law's buffer when
        it changes; ``kind`` is ``control_law.PROG_ALT_HOLD``).
        ``sp.yaw_rad``, ``rates_rad_s`` and ``rate_mode`` keep the None, None, False the mode's
        own run of the frame before left.  Proven equal bit for bit (tests/perf/test_fw_ctl_program.py)."""
        (value_us, sp.roll_rad, sp.pitch_rad, sp.yaw_rate_rad_s, sp.climb_m_s,
         sp.altitude_m) = self._fly(CL.PROG_ALT_HOLD, sp, cmds, att, height_m, climb_m_s, heading_rad,
                                    hover, prog, dt_s)
        if self._prog_learn:
            hover.value_us = value_us

    def fly_sticks(self, sp: Setpoint, cmds, att: AttitudeEstimate, height_m: float, climb_m_s: float,
                   heading_rad: float | None, hover, prog: tuple, dt_s: float) -> None:
        """One armed ATTITUDE or RATE frame whose throttle stick is flown as given, in the law's call.

        The law's program (``PROG_ATTITUDE`` / ``PROG_RATE``) runs ``StickMode.run``'s
        ``stick_setpoint`` (the throttle through ``HoverThrottle.stick_throttle_us`` when that
        returns the stick unchanged), so this frame equals that run followed by the control
        task's ``run(True, sp, att, height_m, climb_m_s, stick)``: no altitude target, no hover
        learning, and (the task's condition) no battery failsafe's ceiling.  ``prog`` as for
        :meth:`fly_alt_hold`; ``sp.rates_rad_s`` is made (RATE), the other fields keep what the
        mode's run of the frame before left."""
        kind = prog[0]
        _, sp_a, sp_b, yaw_rate, _, _ = self._fly(kind, sp, cmds, att, height_m, climb_m_s, heading_rad,
                                                  hover, prog, dt_s)
        sp.yaw_rate_rad_s = yaw_rate
        if kind == CL.PROG_RATE:
            sp.rates_rad_s = (sp_a, sp_b, yaw_rate)
        else:
            sp.roll_rad, sp.pitch_rad = sp_a, sp_b

    def _fly(self, kind: float, sp: Setpoint, cmds, att: AttitudeEstimate, height_m: float,
             climb_m_s: float, heading_rad: float | None, hover, prog: tuple, dt_s: float) -> tuple:
        """The programs' one call: the settings (once per ``prog``), the frame's inputs in one
        ``pack_into``, the law, the motor pulses to the PWM HAL; returns the program's setpoint
        outputs ``(hover value, a, b, yaw rate, climb, altitude target)``."""
        b = self._b
        if prog is not self._prog:
            self._load(prog, dt_s)
        roll, pitch, yaw = att.euler_rad
        gx, gy, gz = att.rates_rad_s
        base = self.hover_us = hover.value_us
        sp.throttle_us = stick = cmds[_CH_THROTTLE]
        _pack_program(b, _PROG_AT, kind, self._hal.clock.now_us(), roll, pitch, gx, gy, gz,
                      yaw if heading_rad is None else heading_rad, height_m, climb_m_s,
                      cmds[_CH_ROLL], cmds[_CH_PITCH], cmds[_CH_YAW], stick, base)
        self._law(b)
        out = _unpack_program(b, _OUT_AT)
        self.motors_us = motors = list(out[6:])
        self._hal.pwm.write_us(motors)
        return out[:6]

    def _load(self, prog: tuple, dt_s: float) -> None:
        """A program's settings into the law's buffer (once per program tuple)."""
        self._prog = prog
        _, self._prog_learn, max_tilt_rad, rate_m_s, _ = prog
        _pack_settings(self._b, _SET_AT, 1.0 if self._hdg_hold else 0.0, self._prog_learn, dt_s,
                       max_tilt_rad, rate_m_s)

    def _throttle(self, sp: Setpoint, height_m: float, climb_m_s: float, now: int) -> int:
        thr_max = self._thr_max
        if sp.altitude_m is None:
            self.altitude_target_m = None
            return min(int(sp.throttle_us), thr_max)
        lim = self._alt_limit_us
        self.altitude_target_m = sp.altitude_m
        alt = self._pid("alt", sp.altitude_m, height_m, now)
        damp = self._pid("zdamp", sp.climb_m_s, climb_m_s, now)
        base = self.hover_us if self.hover_us is not None else self._alt_hover_us
        thr = base + max(-lim, min(lim, alt)) + max(-lim, min(lim, damp))
        return int(max(1000, min(thr_max, thr)))

    def _heading_hold(self, sp: Setpoint, yaw: float, throttle: int, now: int) -> float:
        """Yaw-rate correction (rad/s) holding ``sp.yaw_rad`` or the captured heading."""
        if not self._hdg_hold:
            return 0.0
        target = sp.yaw_rad
        capture_ms = self._hdg_capture_ms
        if target is None and capture_ms > 0:
            aq = self.heading_aq
            aq.capture_us = int(capture_ms * 1000)
            # PID_STALE_DT 1: AeroQuad's reset clears integratedError only, so the first
            # update after a capture sees dt = time since the PID last ran
            restart_us = None if self._pid_stale_dt else now
            out = aq.update(math.degrees(yaw), throttle <= 1100, abs(sp.yaw_rate_rad_s) <= 25 * 0.005, now,
                            lambda rel: self._pid("heading", 0.0, rel, now),
                            lambda: zero_integral(self.pid["heading"], restart_us))
            self.hold_heading_rad = math.radians(aq.set_deg)
            return math.radians(out)
        if target is None:
            # AeroQuad: low throttle or a yaw stick outside the dead band re-captures the heading
            if throttle <= 1100 or abs(sp.yaw_rate_rad_s) > 25 * 0.005:
                self.hold_heading_rad = yaw
                zero_integral(self.pid["heading"], now)
                return 0.0
            if self.hold_heading_rad is None:
                self.hold_heading_rad = yaw
            target = self.hold_heading_rad
        else:
            self.hold_heading_rad = target
        err_deg = math.degrees(wrap_pi(target - yaw))
        if abs(err_deg) < 0.25:
            return 0.0
        return math.radians(self._pid("heading", 0.0, -err_deg, now))


# enum members bound once (an enum class attribute costs ~0.25 us, a module global ~0.02 us)
_CH_ROLL, _CH_PITCH, _CH_YAW, _CH_THROTTLE = Channel.ROLL, Channel.PITCH, Channel.YAW, Channel.THROTTLE
_RATE = FlightMode.RATE
_MID_US, _RATE_PER_US, _ANGLE_PER_US = MIDCOMMAND_US, RATE_RAD_S_PER_US, ANGLE_RAD_PER_US
#: ALT_HOLD's stick dead band round centre (firmware_model.modes.alt_hold reads it)
ALT_STICK_DEADBAND_US = CL.ALT_STICK_DEADBAND_US


def stick_setpoint(sp: Setpoint, commands_us, mode: FlightMode, max_tilt_rad: float) -> None:
    """Fill ``sp`` from the receiver commands (AeroQuad stick scaling, ``Receiver.h``)."""
    # rc.stick_to_rate_rad_s and rc.stick_to_angle_rad, inlined (the same expressions)
    roll_us = commands_us[_CH_ROLL]
    pitch_us = commands_us[_CH_PITCH]
    sp.yaw_rate_rad_s = yaw_rate = (commands_us[_CH_YAW] - _MID_US) * _RATE_PER_US
    sp.yaw_rad = None
    sp.throttle_us = commands_us[_CH_THROTTLE]
    sp.altitude_m = None
    sp.climb_m_s = 0.0
    if mode is _RATE:
        # stick > 1500 on pitch is nose down (AeroQuad); FRD pitch rate is nose up
        sp.rates_rad_s = ((roll_us - _MID_US) * _RATE_PER_US, -((pitch_us - _MID_US) * _RATE_PER_US), yaw_rate)
        sp.rate_mode = True
    else:
        sp.rates_rad_s = None
        # max(-limit, min(limit, a)), the comparisons the builtins make (NaN in: limit out)
        a = (roll_us - _MID_US) * _ANGLE_PER_US
        a = a if a < max_tilt_rad else max_tilt_rad
        sp.roll_rad = a if a > -max_tilt_rad else -max_tilt_rad
        a = -((pitch_us - _MID_US) * _ANGLE_PER_US)
        a = a if a < max_tilt_rad else max_tilt_rad
        sp.pitch_rad = a if a > -max_tilt_rad else -max_tilt_rad
        sp.rate_mode = False


def level_setpoint(sp: Setpoint, yaw_rad: float | None) -> None:
    sp.rates_rad_s = None
    sp.roll_rad = 0.0
    sp.pitch_rad = 0.0
    sp.yaw_rad = yaw_rad
    sp.yaw_rate_rad_s = 0.0
    sp.rate_mode = False


def target_setpoint(sp: Setpoint, q_ned_frd, rates, thrust: float | None, fallback_thr_us: int) -> None:
    """Offboard SET_ATTITUDE_TARGET: attitude (+ yaw) or body rates, thrust 0..1."""
    if q_ned_frd is not None:
        roll, pitch, yaw = quat.to_euler(q_ned_frd)
        level_setpoint(sp, yaw)
        sp.roll_rad, sp.pitch_rad = roll, pitch
    elif rates is not None:
        sp.rates_rad_s = tuple(rates)
        sp.yaw_rate_rad_s = rates[2]
        sp.yaw_rad = None
        sp.rate_mode = True
    sp.altitude_m = None
    sp.throttle_us = int(1000 + 1000 * thrust) if thrust is not None else fallback_thr_us
