"""The fast loop: the imu, estimator and control rows as one fused run.

ArduCopter's fast loop runs ``ins.update()``, ``read_AHRS()`` and the rate controller back to
back (``ArduCopter/Copter.cpp``, ``fast_loop``); AeroQuad's 100 Hz task runs
``measureCriticalSensors``, ``calculateKinematics`` and ``processFlightControl`` in one block
(``AeroQuad/AeroQuad.ino``).  The firmware's table keeps them as three rows (imu, estimator,
control); with the compiled laws the scheduler runs them, in the frames where they are due
one after the other, as one call of :meth:`FastLoop.imu_estimator` or
:meth:`FastLoop.imu_estimator_control` (``Scheduler.fuse``).

Each fused call does exactly what the rows do in that order.  It first asks, cheaply, whether
the frame is the common case: the parameter version the fast case was last confirmed at (so
the IMU bias, the estimator's settings and the control task's settings are those of this
version), no calibration running, the DCM law initialised.  Then the numeric part is ONE
compiled call, the chain law (``firmware_model/lib/chain_law.py``): the drivers' sums read and
zeroed, the IMU law, the DCM law on its outputs and, for the control row when
``_control_task`` would fly a mode's program (ALT_HOLD, ATTITUDE, RATE), the control law's
program on the DCM's outputs.  Around it only what Python must do: the DCM's dt and
magnetometer and the program's sticks, height and hover value in, the ImuSample and
AttitudeEstimate published (the same values and timestamps as the rows; the altitude,
position, heading and telemetry readers see no difference), the drivers' rates, the setpoint,
hover value, motors and ``pwm.write_us`` as the rows leave them.  Every other case calls the
rows' own fns, so the rows stay the reference (proven equal bit for bit in
tests/perf/test_chain11_fast_loop.py, the chain against the laws in
tests/firmware/test_chain_law.py).  The frame's time is read once: the HAL's clock holds
still within a frame (the runner advances it between frames).  A law that raises (a
non-finite IMU value or DCM norm) raises from the fused call as from the rows, with the
later laws' inputs already packed (the frame is lost either way).

Where the control row runs alone (at 100 Hz every frame: the 50 Hz rows sit between the
estimator and control; at 400 Hz 2 of 8 frames) its fn is :meth:`FastLoop.control`: the same
program case as ``_control_task`` written as one path over the control law's buffer
(``Firmware.fast_control``; proven equal in tests/perf/test_loop12_control_row.py).
"""
from __future__ import annotations

import struct

import numpy as np

from firmware_model.lib import chain_law as CH
from firmware_model.lib import imu_law as IL
from firmware_model.lib import control_law as CL
from firmware_model.lib import dcm_law as DL
from firmware_model.lib.control_law import PROG_ALT_HOLD
from firmware_model.lib.dcm_law import HDG_FROM_MAG, NO_HDG, _INF
from firmware_model.lib.law_compiler import compiled
from firmware_model.messages import new_attitude_estimate, new_imu_sample
from firmware_model.modules.estimator import DT_MAX_S, DT_MIN_S, MAG_FRESH_US
from firmware_model.modules.flight_control import (
    _CH_PITCH, _CH_ROLL, _CH_THROTTLE, _CH_YAW, _OUT_AT, _pack_program, _unpack_program,
)
from firmware_model.modules.flight_control import _PROG_AT as _CTL_PROG_AT
from firmware_model.modules.flight_control import FlightControl

#: FlightControl's program methods, which FastLoop.control writes as one path
_FLY_METHODS = ("fly_alt_hold", "fly_sticks", "_fly", "_load")
_FLY_OWN = tuple(getattr(FlightControl, n) for n in _FLY_METHODS)
from firmware_model.modules.sensors import _IL_CONSTS_AT, _IL_PACK_CONSTS

#: the IMU law's G_INT and A_INT (the drivers' integer_mean)
assert IL.A_INT == IL.G_INT + 1
_INT_PACK = struct.Struct("@2d").pack_into
_INT_AT = 8 * (CH.IMU + IL.G_INT)

_PROG_RATE = CL.PROG_RATE
#: the DCM's per-frame inputs DT..MAG (dt, HDG 0.0 0.0, HAS_HDG, STEP 1.0, MAG) in the chain buffer
_DCM_PACK = struct.Struct("@8d").pack_into
_DCM_AT = 8 * (CH.DCM + DL.DT)
#: the program's inputs but roll, pitch and the gyro (PROG, P_NOW, then P_HDG .. P_BASE), then
#: CTL_RUN and CTL_HDG, in the chain buffer
assert CL.P_ROLL == CL.P_NOW + 1 and CL.P_HDG == CL.P_GYRO + 3 and CH.CTL_RUN == CH.CTL + CL.P_BASE + 1
_PROG_PACK = struct.Struct(f"@2d{8 * (CL.P_HDG - CL.P_ROLL)}x10d").pack_into
_PROG_AT = 8 * (CH.CTL + CL.PROG)


class FastLoop:
    """The fused runs of one :class:`~firmware_model.firmware.Firmware` (compiled laws only)."""

    __slots__ = ("_fw", "_ok_version", "_imu", "_est", "_params", "_imu_topic", "_att_topic",
                 "_chain", "_cb", "_g_src", "_a_src", "_gacc", "_aacc", "_g_int", "_a_int", "_alt_topic")

    def __init__(self, fw) -> None:
        self._fw = fw
        self._imu = fw.imu
        self._est = fw.estimator
        self._params = fw.params
        self._imu_topic = fw.imu_topic
        self._att_topic = fw.attitude_topic
        #: the parameter version at which the rows last left the fast case (-1: not yet)
        self._ok_version = -1
        #: the chain law (firmware_model/lib/chain_law.py) over the firmware's chain buffer
        self._chain = compiled(CH.chain_step, fw.compile)
        self._cb = fw._chain_b
        #: the drivers' accumulators the int64 views _gacc, _aacc were made from (None: not yet)
        self._g_src = self._a_src = self._gacc = self._aacc = None
        #: the drivers' integer_mean flags last packed into the chain buffer (None: not yet)
        self._g_int = self._a_int = None
        self._alt_topic = fw.altitude_topic

    @staticmethod
    def applies(fw) -> bool:
        """Whether the fused runs can take shortcuts for this firmware: the IMU and DCM laws are
        compiled (the other estimators, and the readable classes, always run the rows)."""
        return fw.imu._law is not None and fw.estimator._law and fw._chain_b is not None

    @staticmethod
    def flies_control(fw) -> bool:
        """Whether the control row alone may be :meth:`control`: the firmware's FlightControl
        flies the programs with FlightControl's own methods (a subclass's override or a spy set
        on the class is honoured: the row is then ``_control_task``, which calls them)."""
        t = type(fw.control)
        return all(getattr(t, n) is f for n, f in zip(_FLY_METHODS, _FLY_OWN))

    def _rows_ie(self) -> None:
        """The rows' own fns, then whether the next frame may take the shortcut."""
        self._imu.run_frame()
        self._est.run()
        self._confirm()

    def _confirm(self) -> None:
        imu, est, v = self._imu, self._est, self._params.version
        self._ok_version = v if (imu._bias_version == v and est._version == v and est._initialised) else -1

    def imu_estimator(self) -> None:
        """The imu and estimator rows (``ImuModule.run_frame``, ``EstimatorModule.run``)."""
        imu = self._imu
        if (self._params.version != self._ok_version or imu._gyro_cal is not None
                or imu._accel_cal is not None):
            self._rows_ie()
            return
        self._publish(imu, self._inputs(imu), self._chain(self._cb, self._gacc, self._aacc))

    def imu_estimator_control(self) -> None:
        """The imu, estimator and control rows (``Firmware._control_task`` last)."""
        imu = self._imu
        v = self._params.version
        if v != self._ok_version or imu._gyro_cal is not None or imu._accel_cal is not None:
            self._rows_ie()
            self._fw._control_task()
            return
        fw = self._fw
        c = fw.commander
        prog = fw._ctl_prog
        # _control_task's program case (the attitude estimate is this frame's): ALT_HOLD with a
        # height estimate; ATTITUDE / RATE without a failsafe, the throttle stick as given
        alt = self._alt_topic._latest
        if prog is None or c.mode is not fw._ctl_mode or v != fw._ctl_version or not c.armed:
            self._publish(imu, self._inputs(imu), self._chain(self._cb, self._gacc, self._aacc))
            fw._control_task()
            return
        kind = prog[0]
        if kind == PROG_ALT_HOLD:
            if alt is None:
                self._publish(imu, self._inputs(imu), self._chain(self._cb, self._gacc, self._aacc))
                fw._control_task()
                return
            height_m, climb_m_s = alt.height_m, alt.climb_m_s
        elif c.failsafe is not None or (prog[4] and fw.receiver.joystick_throttle):
            self._publish(imu, self._inputs(imu), self._chain(self._cb, self._gacc, self._aacc))
            fw._control_task()
            return
        elif alt is None:
            height_m = climb_m_s = 0.0
        else:
            height_m, climb_m_s = alt.height_m, alt.climb_m_s
        now = self._inputs(imu)
        control = fw.control
        if fw._ctl_hdg_fusion:
            control.heading_override_rad = heading = fw.heading_fusion.heading_rad
        else:
            heading = None
        # FlightControl.fly_alt_hold / fly_sticks and _fly: the program's inputs (roll, pitch and
        # the gyro the chain hands over from the DCM), the chain's call, the outputs
        if prog is not control._prog:
            control._load(prog, fw._frame_dt_s)
        hover = fw.hover
        base = control.hover_us = hover.value_us
        cmds = fw.receiver.commands_us
        sp = fw.setpoint
        sp.throttle_us = stick = cmds[_CH_THROTTLE]
        cb = self._cb
        # (the HAL's clock holds still within a frame: the runner advances it between frames)
        if heading is None:
            _PROG_PACK(cb, _PROG_AT, kind, now, 0.0, height_m, climb_m_s, cmds[_CH_ROLL],
                       cmds[_CH_PITCH], cmds[_CH_YAW], stick, base, 1.0, 0.0)
        else:
            _PROG_PACK(cb, _PROG_AT, kind, now, heading, height_m, climb_m_s,
                       cmds[_CH_ROLL], cmds[_CH_PITCH], cmds[_CH_YAW], stick, base, 1.0, 1.0)
        self._publish(imu, now, self._chain(cb, self._gacc, self._aacc))
        _program_out(control, control._b, kind, sp, hover)

    def control(self) -> None:
        """The control row alone (``Firmware._control_task``), where it is not fused (at 100 Hz
        the 50 Hz rows sit between the estimator and control every frame; at 400 Hz on 2 of 8
        frames).  The program case (the mode, the parameter version and the vehicle's state as
        ``_control_task`` asks them) is ``FlightControl.fly_alt_hold`` / ``fly_sticks`` and
        ``_fly`` written as one path: the program's inputs in one ``pack_into`` on the control
        law's buffer, the law, its outputs to the setpoint, hover value, motors and
        ``pwm.write_us``; every other case is ``_control_task`` itself."""
        fw = self._fw
        c = fw.commander
        prog = fw._ctl_prog
        if prog is None or c.mode is not fw._ctl_mode or self._params.version != fw._ctl_version or not c.armed:
            fw._control_task()
            return
        att = self._att_topic._latest
        if att is None:
            fw._control_task()
            return
        alt = self._alt_topic._latest
        kind = prog[0]
        if kind == PROG_ALT_HOLD:
            if alt is None:
                fw._control_task()
                return
            height_m, climb_m_s = alt.height_m, alt.climb_m_s
        elif c.failsafe is not None or (prog[4] and fw.receiver.joystick_throttle):
            fw._control_task()
            return
        elif alt is None:
            height_m = climb_m_s = 0.0
        else:
            height_m, climb_m_s = alt.height_m, alt.climb_m_s
        control = fw.control
        roll, pitch, yaw = att.euler_rad
        if fw._ctl_hdg_fusion:
            control.heading_override_rad = heading = fw.heading_fusion.heading_rad
            if heading is not None:          # (None: no fused heading yet, the DCM's yaw)
                yaw = heading
        if prog is not control._prog:
            control._load(prog, fw._frame_dt_s)
        gx, gy, gz = att.rates_rad_s
        hover = fw.hover
        base = control.hover_us = hover.value_us
        cmds = fw.receiver.commands_us
        sp = fw.setpoint
        sp.throttle_us = stick = cmds[_CH_THROTTLE]
        b = control._b
        _pack_program(b, _CTL_PROG_AT, kind, control._hal.clock.now_us(), roll, pitch, gx, gy, gz,
                      yaw, height_m, climb_m_s, cmds[_CH_ROLL], cmds[_CH_PITCH], cmds[_CH_YAW],
                      stick, base)
        control._law(b)
        _program_out(control, b, kind, sp, hover)

    def _inputs(self, imu) -> int:
        """The IMU's sums and the DCM's dt and magnetometer into the chain buffer (as
        ``run_frame`` and ``DcmLaw.step_field`` pack them); returns the frame's time (µs)."""
        g, a, b = imu.gyro, imu.accel, imu._b
        zero, scale, bias = g.zero, a.scale_m_s2_per_lsb, a.bias_m_s2
        if zero is not imu._c_zero or scale is not imu._c_scale or bias is not imu._c_bias:
            imu._c_zero, imu._c_scale, imu._c_bias = zero, scale, bias
            (z0, z1, z2), (k0, k1, k2), (b0, b1, b2) = zero, scale, bias
            _IL_PACK_CONSTS(b, _IL_CONSTS_AT, z0, z1, z2, k0, k1, k2, b0, b1, b2)
        # the drivers' accumulators (sums then count: _sum is _acc[0:3], _count is _acc[3]) as
        # int64 arrays the chain reads and zeroes (made again when a driver adopts other slots)
        if g._acc is not self._g_src or a._acc is not self._a_src:
            self._g_src, self._a_src = g._acc, a._acc
            self._gacc = np.frombuffer(g._acc, dtype=np.int64)
            self._aacc = np.frombuffer(a._acc, dtype=np.int64)
        # the drivers' integer_mean flags, packed when they change (run_frame packs the same
        # values into the same slots every frame)
        gi, ai = g.integer_mean, a.integer_mean
        if gi is not self._g_int or ai is not self._a_int:
            self._g_int, self._a_int = gi, ai
            _INT_PACK(b, _INT_AT, gi, ai)
        now = imu._now_us()
        # EstimatorModule.run with the DCM law (this version's settings, initialised, a new sample)
        est = self._est
        mag = est._mag._latest if est._use_mag else None
        if mag is not None and now - mag.timestamp_us > MAG_FRESH_US:
            mag = None
        dt = (now - est._last_us) * 1e-6
        if DT_MIN_S > dt:
            dt = DT_MIN_S
        if DT_MAX_S < dt:
            dt = DT_MAX_S
        est._last_us = now
        if mag is None:
            _DCM_PACK(self._cb, _DCM_AT, dt, 0.0, 0.0, NO_HDG, 1.0, 0.0, 0.0, 0.0)
        else:
            mx, my, mz = mag.field_gauss
            _DCM_PACK(self._cb, _DCM_AT, dt, 0.0, 0.0, HDG_FROM_MAG, 1.0, mx, my, mz)
        return now

    def _publish(self, imu, now: int, out) -> None:
        """The chain's outputs: the drivers' rates, the ImuSample, the AttitudeEstimate."""
        gyro, accel, filtered, gyro_raw, accel_raw, q, euler, n = out
        imu.gyro.rate_rad_s = gyro
        imu.accel.accel_m_s2 = accel
        topic = self._imu_topic              # Topic.publish, inlined
        topic._latest = new_imu_sample(now, gyro, accel, filtered, gyro_raw, accel_raw)
        topic.timestamp_us = now
        topic.seq = seq = topic.seq + 1
        self._est._last_imu_seq = seq
        if not 0.0 < n < _INF:               # DcmLaw.step_field's question
            raise ValueError(f"quat.normalize: cannot normalise {q!r} (norm {n})")
        topic = self._att_topic
        topic._latest = new_attitude_estimate(now, q, euler, gyro)
        topic.timestamp_us = now
        topic.seq += 1


def _program_out(control, b, kind: float, sp, hover) -> None:
    """A program's outputs from the control law's buffer ``b``, as ``FlightControl._fly`` and
    ``fly_alt_hold`` / ``fly_sticks`` leave them: the motors to the PWM HAL, the setpoint's
    fields of the program's kind, the learnt hover value."""
    (value_us, sp_a, sp_b, yaw_rate, climb, alt_sp,
     o0, o1, o2, o3) = _unpack_program(b, _OUT_AT)
    control.motors_us = motors = [o0, o1, o2, o3]
    control._hal.pwm.write_us(motors)
    sp.yaw_rate_rad_s = yaw_rate
    if kind == PROG_ALT_HOLD:
        sp.roll_rad, sp.pitch_rad, sp.climb_m_s, sp.altitude_m = sp_a, sp_b, climb, alt_sp
        if control._prog_learn:
            hover.value_us = value_us
    elif kind == _PROG_RATE:
        sp.rates_rad_s = (sp_a, sp_b, yaw_rate)
    else:
        sp.roll_rad, sp.pitch_rad = sp_a, sp_b
