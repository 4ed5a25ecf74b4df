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
version), no calibration running, the DCM law initialised.  Then it evaluates the IMU law,
publishes the ImuSample, steps the DCM law on that sample, publishes the AttitudeEstimate
(the same values and timestamps as the rows; the altitude, position, heading and telemetry
readers see no difference) and, for the control row, flies the ALT_HOLD program in the
control law's call when ``_control_task`` would.  Every other case calls the rows' own fns,
so the rows stay the reference (proven equal bit for bit in tests/perf/test_chain11_*.py).
"""
from __future__ import annotations

from firmware_model.lib.control_law import PROG_ALT_HOLD
from firmware_model.lib.dcm_law import HDG_FROM_MAG, NO_HDG, _IN_AT as _DCM_IN_AT
from firmware_model.lib.dcm_law import _INF, _pack_inputs as _dcm_pack
from firmware_model.messages import new_attitude_estimate, new_imu_sample
from firmware_model.modules.estimator import DT_MAX_S, DT_MIN_S, MAG_FRESH_US
from firmware_model.modules.flight_control import (
    _CH_PITCH, _CH_ROLL, _CH_THROTTLE, _CH_YAW, _OUT_AT, _PROG_AT, _pack_program, _unpack_program,
)
from firmware_model.modules.sensors import _IL_CONSTS_AT, _IL_IN_AT, _IL_PACK_CONSTS, _IL_PACK_INPUTS


class FastLoop:
    """The fused runs of one :class:`~firmware_model.firmware.Firmware` (compiled laws only)."""

    __slots__ = ("_fw", "_ok_version", "_imu", "_est", "_params", "_imu_topic", "_att_topic")

    def __init__(self, fw) -> None:
        self._fw = fw
        self._imu = fw.imu
        self._est = fw.estimator
        self._params = fw.params
        self._imu_topic = fw.imu_topic
        self._att_topic = fw.attitude_topic
        #: the parameter version at which the rows last left the fast case (-1: not yet)
        self._ok_version = -1

    @staticmethod
    def applies(fw) -> bool:
        """Whether the fused runs can take shortcuts for this firmware: the IMU and DCM laws are
        compiled (the other estimators, and the readable classes, always run the rows)."""
        return fw.imu._law is not None and fw.estimator._law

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
        self._ie(imu)

    def imu_estimator_control(self) -> None:
        """The imu, estimator and control rows (``Firmware._control_task`` last)."""
        imu = self._imu
        v = self._params.version
        if v != self._ok_version or imu._gyro_cal is not None or imu._accel_cal is not None:
            self._rows_ie()
            self._fw._control_task()
            return
        now, euler, gyro = self._ie(imu)
        fw = self._fw
        c = fw.commander
        prog = fw._ctl_prog
        # _control_task's program case for ALT_HOLD (the attitude estimate was just published)
        if prog is not None and prog[0] == PROG_ALT_HOLD and c.mode is fw._ctl_mode \
                and v == fw._ctl_version and c.armed:
            alt = fw.altitude_topic.latest
            if alt is not None:
                control = fw.control
                roll, pitch, yaw = euler
                if fw._ctl_hdg_fusion:
                    control.heading_override_rad = yaw = fw.heading_fusion.heading_rad
                    if yaw is None:
                        yaw = euler[2]
                # FlightControl.fly_alt_hold and _fly, inlined
                b = control._b
                if prog is not control._prog:
                    control._load(prog, fw._frame_dt_s)
                hover = fw.hover
                base = control.hover_us = hover.value_us
                cmds = fw.receiver.commands_us
                sp = fw.setpoint
                sp.throttle_us = stick = cmds[_CH_THROTTLE]
                _pack_program(b, _PROG_AT, PROG_ALT_HOLD, fw.hal.clock.now_us(), roll, pitch,
                              gyro[0], gyro[1], gyro[2], yaw, alt.height_m, alt.climb_m_s,
                              cmds[_CH_ROLL], cmds[_CH_PITCH], cmds[_CH_YAW], stick, base)
                control._law(b)
                (value_us, sp.roll_rad, sp.pitch_rad, sp.yaw_rate_rad_s, sp.climb_m_s, sp.altitude_m,
                 o0, o1, o2, o3) = _unpack_program(b, _OUT_AT)
                control.motors_us = motors = [o0, o1, o2, o3]
                fw.hal.pwm.write_us(motors)
                if control._prog_learn:
                    hover.value_us = value_us
                return
        fw._control_task()

    def _ie(self, imu):
        """The two rows' common case; returns the frame's ``(now, euler, gyro)``."""
        # ImuModule.run_frame with the law (the bias is this version's, no calibration)
        g, a, b = imu.gyro, imu.accel, imu._b
        zero, scale, bias = g.zero, a.scale_m_s2_per_lsb, a.bias_m_s2
        if zero is not imu._c_zero or scale is not imu._c_scale or bias is not imu._c_bias:
            imu._c_zero, imu._c_scale, imu._c_bias = zero, scale, bias
            (z0, z1, z2), (k0, k1, k2), (b0, b1, b2) = zero, scale, bias
            _IL_PACK_CONSTS(b, _IL_CONSTS_AT, z0, z1, z2, k0, k1, k2, b0, b1, b2)
        # the drivers' accumulators (sums then count: _sum is _acc[0:3], _count is _acc[3])
        ga, aa = g._acc, a._acc
        _IL_PACK_INPUTS(b, _IL_IN_AT, ga[0], ga[1], ga[2], ga[3], aa[0], aa[1], aa[2], aa[3],
                        g.integer_mean, a.integer_mean)
        ga[0] = ga[1] = ga[2] = ga[3] = 0
        aa[0] = aa[1] = aa[2] = aa[3] = 0
        gyro, accel, filtered, gyro_raw, accel_raw = imu._law(b)
        g.rate_rad_s = gyro
        a.accel_m_s2 = accel
        now = imu._now_us()
        topic = self._imu_topic              # Topic.publish, inlined
        topic._latest = new_imu_sample(now, gyro, accel, filtered, gyro_raw, accel_raw)
        topic.timestamp_us = now
        topic.seq = seq = topic.seq + 1
        # EstimatorModule.run with the DCM law (this version's settings, initialised, a new sample)
        est = self._est
        est._last_imu_seq = seq
        mag = est._mag.latest if est._use_mag else None
        if mag is not None and now - mag.timestamp_us > MAG_FRESH_US:
            mag = None
        dt = (now - est._last_us) * 1e-6
        if DT_MIN_S > dt:
            dt = DT_MIN_S
        if DT_MAX_S < dt:
            dt = DT_MAX_S
        est._last_us = now
        f = est._filter                      # DcmLaw.step_field, inlined
        db = f._b
        gx, gy, gz = gyro
        ax, ay, az = filtered
        if mag is None:
            _dcm_pack(db, _DCM_IN_AT, gx, gy, gz, ax, ay, az, dt, 0.0, 0.0, NO_HDG, 1.0, 0.0, 0.0, 0.0)
        else:
            mx, my, mz = mag.field_gauss
            _dcm_pack(db, _DCM_IN_AT, gx, gy, gz, ax, ay, az, dt, 0.0, 0.0, HDG_FROM_MAG, 1.0, mx, my, mz)
        q, euler, n = f._step(db)
        if not 0.0 < n < _INF:
            raise ValueError(f"quat.normalize: cannot normalise {q!r} (norm {n})")
        out = self._att_topic
        out._latest = new_attitude_estimate(now, q, euler, gyro)
        out.timestamp_us = now
        out.seq += 1
        return now, euler, gyro
