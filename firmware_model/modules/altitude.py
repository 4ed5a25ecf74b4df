"""Altitude estimate from the MaxSonar range finder and the accelerometer.

The thesis asks for "a distance sensor for vertical control" (future work); the
MaxSonar (AeroQuad's sonar builds) is read on an analog pin at 50 Hz, tilt
compensated, and fused with the earth-frame vertical acceleration in a
two-state Kalman filter (filterpy): x = [height_m, climb_m_s], up positive.
Above the sonar's range (4.5 m) the GPS altitude (relative to its first fix)
takes over with its own, larger measurement noise.
"""
from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import KalmanFilter

from firmware_model.bus import Topic
from firmware_model.hal import PIN_RANGEFINDER, Hal
from firmware_model.lib import quat
from firmware_model.messages import AltitudeEstimate, AttitudeEstimate, ImuSample

#: MaxSonar LV analog output: Vcc/512 per inch, on a 3.3 V board
VOLTS_PER_M = (3.3 / 512.0) / 0.0254
RANGE_MAX_M = 4.5
RANGE_NOISE_M = 0.01
GPS_ALT_NOISE_M = 0.7
ACCEL_NOISE_M_S2 = 0.5


def range_from_volts(volts: float) -> float:
    """MaxSonar analog voltage → distance, m."""
    return volts / VOLTS_PER_M


class AltitudeModule:
    def __init__(self, hal: Hal, imu: Topic[ImuSample], attitude: Topic[AttitudeEstimate],
                 out: Topic[AltitudeEstimate], rate_hz: int = 50) -> None:
        self._hal = hal
        self._imu = imu
        self._att = attitude
        self._out = out
        self._dt = 1.0 / rate_hz
        kf = KalmanFilter(dim_x=2, dim_z=1, dim_u=1)
        dt = self._dt
        kf.F = np.array([[1.0, dt], [0.0, 1.0]])
        kf.B = np.array([[0.5 * dt * dt], [dt]])
        kf.H = np.array([[1.0, 0.0]])
        q = ACCEL_NOISE_M_S2 ** 2
        kf.Q = q * np.array([[dt ** 4 / 4, dt ** 3 / 2], [dt ** 3 / 2, dt * dt]])
        kf.R = np.array([[RANGE_NOISE_M ** 2]])
        kf.P = np.diag([1.0, 1.0])
        self._kf = kf
        self._u = np.zeros((1, 1))
        self._z = np.zeros((1, 1))
        self.present = False
        self.range_m = 0.0
        self._ground_range_m: float | None = None
        self._gps_ref_m: float | None = None
        self._gps_seen_us = -1
        self._r_range = np.array([[RANGE_NOISE_M ** 2]])
        self._r_gps = np.array([[GPS_ALT_NOISE_M ** 2]])

    def boot(self) -> None:
        self.present = self._hal.analog.read_volts(PIN_RANGEFINDER) > 0.0

    def run(self) -> None:
        now = self._hal.clock.now_us()
        att = self._att.latest
        imu = self._imu.latest
        up_accel = 0.0
        cos_tilt = 1.0
        if att is not None and imu is not None:
            a_ned = quat.rotate(att.q_ned_frd, imu.accel_m_s2)
            up_accel = -(a_ned[2] + 9.8065)
            r = quat.to_matrix(att.q_ned_frd)
            cos_tilt = r[8]
        kf = self._kf
        self._u[0, 0] = up_accel
        kf.predict(u=self._u)
        rng = range_from_volts(self._hal.analog.read_volts(PIN_RANGEFINDER))
        self.range_m = rng
        valid = 0.02 < rng < RANGE_MAX_M * 0.98 and cos_tilt > 0.7
        source = "rangefinder" if self.present else "none"
        fix = self._hal.gps.latest()
        if fix is not None and fix.fix_type >= 3 and self._gps_ref_m is None:
            self._gps_ref_m = fix.altitude_msl_m
        if valid:
            h = rng * cos_tilt
            if self._ground_range_m is None:
                self._ground_range_m = h
            self._z[0, 0] = h - self._ground_range_m
            kf.update(self._z, R=self._r_range)
        elif fix is not None and self._gps_ref_m is not None and fix.timestamp_us != self._gps_seen_us:
            self._gps_seen_us = fix.timestamp_us
            self._z[0, 0] = fix.altitude_msl_m - self._gps_ref_m
            kf.update(self._z, R=self._r_gps)
            valid, source = True, "gps"
        elif fix is not None and now - self._gps_seen_us < 500_000:
            valid, source = True, "gps"
        height, climb = float(kf.x[0, 0]), float(kf.x[1, 0])
        self._out.publish(AltitudeEstimate(now, height, climb, source,
                                           bool(valid) and (self.present or source == "gps")
                                           and math.isfinite(height)))
