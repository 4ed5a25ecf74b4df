"""The position estimate on local floats equals the attribute-by-attribute form it
replaced, message by message: before the first fix, between fixes, at each new fix
(noisy, moving), with the attitude or IMU missing, and after the fix goes stale."""
from __future__ import annotations

import math

import numpy as np

from firmware_model.bus import Topic
from firmware_model.messages import GpsFix, new_attitude_estimate, new_imu_sample
from firmware_model.modules.position import (
    FIX_STALE_US, K_POS, K_VEL, PositionModule, ne_offset_m,
)


class _Clock:
    t = 0

    def now_us(self) -> int:
        return self.t


class _Gps:
    fix = None

    def latest(self):
        return self.fix


class _Hal:
    def __init__(self) -> None:
        self.clock, self.gps = _Clock(), _Gps()


class _Reference:
    """PositionModule.run as it was written (each update on the attributes)."""

    def __init__(self, hal, imu, att, dt) -> None:
        self.hal, self.imu, self.att, self.dt = hal, imu, att, dt
        self.origin, self._fix_us = None, -1
        self.n = self.e = self.vn = self.ve = 0.0

    def run(self):
        now = self.hal.clock.now_us()
        fix = self.hal.gps.latest()
        att, imu = self.att.latest, self.imu.latest
        if self.origin is None:
            if fix is None or fix.fix_type < 3:
                return (now, 0.0, 0.0, 0.0, 0.0, False)
            self.origin = fix
            self._fix_us = fix.timestamp_us
            self.vn, self.ve = fix.velocity_ned_m_s[0], fix.velocity_ned_m_s[1]
        dt = self.dt
        if att is not None and imu is not None:
            w, x, y, z = att.q_ned_frd
            vx, vy, vz = imu.accel_m_s2
            tx = 2.0 * (y * vz - z * vy)
            ty = 2.0 * (z * vx - x * vz)
            tz = 2.0 * (x * vy - y * vx)
            an = vx + w * tx + (y * tz - z * ty)
            ae = vy + w * ty + (z * tx - x * tz)
        else:
            an = ae = 0.0
        self.n += self.vn * dt + 0.5 * an * dt * dt
        self.e += self.ve * dt + 0.5 * ae * dt * dt
        self.vn += an * dt
        self.ve += ae * dt
        if fix is not None and fix.fix_type >= 3 and fix.timestamp_us != self._fix_us:
            self._fix_us = fix.timestamp_us
            o = self.origin
            gn, ge = ne_offset_m(fix.latitude_deg, fix.longitude_deg, o.latitude_deg, o.longitude_deg)
            self.n += K_POS * (gn - self.n)
            self.e += K_POS * (ge - self.e)
            self.vn += K_VEL * (fix.velocity_ned_m_s[0] - self.vn)
            self.ve += K_VEL * (fix.velocity_ned_m_s[1] - self.ve)
        valid = fix is not None and fix.fix_type >= 3 and now - self._fix_us <= FIX_STALE_US \
            and math.isfinite(self.n + self.e)
        return (now, self.n, self.e, self.vn, self.ve, valid)


def test_position_on_locals_equals_the_attribute_form():
    rng = np.random.default_rng(31)
    hal = _Hal()
    imu, att, out = Topic("imu"), Topic("att"), Topic("pos")
    fast = PositionModule(hal, imu, att, out)
    ref = _Reference(hal, imu, att, 1.0 / 50)
    valid = 0
    for k in range(3000):
        hal.clock.t = k * 20_000
        if k % 10 == 0 and 30 < k < 2500 and not 1200 < k < 1400:      # 5 Hz fixes, a gap
            hal.gps.fix = GpsFix(hal.clock.t, 3 if k > 40 else 2, 4.6 + float(rng.standard_normal()) * 1e-5,
                                 -74.06 + float(rng.standard_normal()) * 1e-5, 2600.0,
                                 tuple(float(v) for v in rng.standard_normal(3)), 10, 0.8, 1.2)
        if k % 300 != 7:                                   # now and then no fresh attitude/IMU
            q = rng.standard_normal(4)
            q = tuple(float(v) for v in q / np.linalg.norm(q))
            att.publish(new_attitude_estimate(hal.clock.t, q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
            a = tuple(float(v) for v in rng.standard_normal(3) + (0.0, 0.0, -9.8))
            imu.publish(new_imu_sample(hal.clock.t, (0.0, 0.0, 0.0), a, a, (0, 0, 0), (0, 0, 0)))
        fast.run()
        want = ref.run()
        m = out.latest
        assert (m.timestamp_us, m.north_m, m.east_m, m.vn_m_s, m.ve_m_s, m.valid) == want, k
        assert (fast.n, fast.e, fast.vn, fast.ve) == (ref.n, ref.e, ref.vn, ref.ve)
        valid += m.valid
    assert 1500 < valid < 2900                             # valid with fixes, stale in the gap
