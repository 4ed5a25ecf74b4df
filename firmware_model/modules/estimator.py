"""Attitude estimation shell: DCM (default), ARG or MARG on each new IMU frame.

AeroQuad's ``calculateKinematics`` gets the global ``G_Dt`` of the 100 Hz task;
here dt comes from the IMU sample timestamps and is clamped to
[0.2 ms, 50 ms] (PX4 style), so the first frame after boot does not integrate
"time since boot" (AeroQuad's task timestamps start at 0, so its first 100 Hz
``G_Dt`` is the whole boot time: a quirk deliberately not copied).
"""
from __future__ import annotations

import math

from firmware_model.bus import Topic
from firmware_model.lib import quat
from firmware_model.lib.dcm import DcmEstimator, DcmGains, heading_vector
from firmware_model.lib.dcm_law import DcmLaw, dcm_step
from firmware_model.lib.law_compiler import compiled
from firmware_model.lib.mahony import ArgEstimator, MargEstimator
from firmware_model.messages import AttitudeEstimate, ImuSample, MagSample, new_attitude_estimate
from firmware_model.params import ParamRegistry

DT_MIN_S, DT_MAX_S = 0.0002, 0.05
#: a magnetometer sample older than this is not used (the 10 Hz task publishes only
#: on a good read; a dead compass must not pin the heading to its last field)
MAG_FRESH_US = 300_000
#: EST_TYPE values
DCM, ARG, MARG = 0, 1, 2


class EstimatorModule:
    """``compile``: the builder's hook for the DCM's per-frame law (``firmware_model.lib.law_compiler``);
    None runs the readable :class:`DcmEstimator`, otherwise :class:`DcmLaw` over the compiled law."""

    def __init__(self, params: ParamRegistry, imu: Topic[ImuSample], mag: Topic[MagSample],
                 out: Topic[AttitudeEstimate], compile=None, buffer=None) -> None:
        # buffer: the DCM law's buffer when the composition root holds it (see ImuModule)
        self._buffer = buffer
        self._params = params
        self._compile = compile
        self._imu = imu
        self._mag = mag
        self._out = out
        self.kind = int(params.get("EST_TYPE"))
        self._use_mag = bool(params.get("EST_USE_MAG"))
        self._version = -1
        self._filter = self._make()
        #: the DCM runs as its compiled law (DcmLaw): run() takes its one-call step
        self._law = isinstance(self._filter, DcmLaw)
        #: the law's one-call step, bound once (the filter object lives as long as the module)
        self._step_field = self._filter.step_field if self._law else None
        self._last_imu_seq = 0
        self._last_us: int | None = None
        self._initialised = False

    def _make(self):
        if self.kind == ARG:
            return ArgEstimator()
        if self.kind == MARG:
            return MargEstimator()
        if self._compile is not None:
            return DcmLaw(self._gains(), step=compiled(dcm_step, self._compile), buffer=self._buffer)
        return DcmEstimator(self._gains())

    def _gains(self) -> DcmGains:
        p = self._params
        return DcmGains(p.get("EST_KP_RP"), p.get("EST_KI_RP"), p.get("EST_KP_YAW"), p.get("EST_KI_YAW"))

    def run(self) -> None:
        p = self._params
        if p.version != self._version:
            self._version = p.version
            self._use_mag = bool(p.get("EST_USE_MAG"))
            if self.kind == DCM:
                self._filter.gains = self._gains()
        imu = self._imu
        seq = imu.seq
        if seq == self._last_imu_seq:           # Topic.updated_since, inlined
            return
        self._last_imu_seq = seq
        s = imu.latest
        ts = s.timestamp_us
        mag = self._mag.latest if self._use_mag else None
        if mag is not None and ts - mag.timestamp_us > MAG_FRESH_US:
            mag = None                       # compass dead or stalled: heading from the gyro
        f = self._filter
        if not self._initialised:
            # initializeKinematics: start level with the magnetometer's heading
            if self.kind == DCM and mag is not None:
                f.reset(heading_vector(mag.field_gauss, 0.0, 0.0))
            elif mag is not None:
                hx, hy = heading_vector(mag.field_gauss, 0.0, 0.0)
                f.reset(quat.from_euler(0.0, 0.0, math.atan2(hy, hx)))
            self._initialised = True
            self._last_us = ts
            self._publish(s)
            return
        dt = (ts - self._last_us) * 1e-6
        # min(max(dt, DT_MIN_S), DT_MAX_S), the comparisons the builtins make
        if DT_MIN_S > dt:
            dt = DT_MIN_S
        if DT_MAX_S < dt:
            dt = DT_MAX_S
        self._last_us = ts
        if self._law:
            # DcmLaw: the heading vector, the step and its outputs in one call
            gyro = s.gyro_rad_s
            q, euler = self._step_field(gyro, s.accel_filtered_m_s2, dt,
                                        None if mag is None else mag.field_gauss)
            self._out.publish(new_attitude_estimate(ts, q, euler, gyro), ts)
            return
        kind = self.kind
        if kind == DCM:
            hdg = None
            if mag is not None:
                roll, pitch, _ = f.euler_rad
                hdg = heading_vector(mag.field_gauss, roll, pitch)
            f.update(s.gyro_rad_s, s.accel_filtered_m_s2, dt, hdg)
        elif kind == MARG:
            f.update(s.gyro_rad_s, s.accel_filtered_m_s2, dt, mag.field_gauss if mag else None)
        else:
            f.update(s.gyro_rad_s, s.accel_filtered_m_s2, dt)
        # _publish, inlined (every frame)
        self._out.publish(new_attitude_estimate(s.timestamp_us, f.q_ned_frd, f.euler_rad, s.gyro_rad_s))

    def _publish(self, s: ImuSample) -> None:
        f = self._filter
        self._out.publish(new_attitude_estimate(s.timestamp_us, f.q_ned_frd, f.euler_rad, s.gyro_rad_s))
