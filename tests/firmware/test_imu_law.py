"""imu_law.imu_step (Python and compiled) inside ImuModule equals the drivers' evaluate and
AccelFilter bit for bit: random bursts, NACKed passes (no sample: the last value kept),
integer and float means, a bias change and a filter re-seed; and numba's round() is
Python's (half to even)."""
from __future__ import annotations

import numpy as np
import pytest

from firmware_model.bus import Topic
from firmware_model.lib.law_compiler import compiled
from firmware_model.modules.sensors import ImuModule
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamRegistry
from tests.firmware.law_variants import VARIANTS, bits, hook


class _Bus:
    """Both chips' data registers from one seeded stream; ``nack`` of the reads answer None."""

    def __init__(self, seed: int, nack: float, spread: int):
        self.rng = np.random.default_rng(seed)
        self.nack, self.spread = nack, spread

    def read(self, address, register, count):
        if self.rng.random() < self.nack:
            return None
        v = self.rng.integers(-self.spread, self.spread + 1, 3)
        order = "big" if address == 0x68 else "little"
        return b"".join(int(x).to_bytes(2, order, signed=True) for x in v)

    def write(self, address, register, data):
        return True


class _Clock:
    t_us = 0

    def now_us(self):
        return self.t_us


class _Hal:
    def __init__(self, seed, nack, spread):
        self.i2c, self.clock = _Bus(seed, nack, spread), _Clock()


def _imu(compile, integer_mean, nack, spread):
    params = ParamRegistry(FIRMWARE_PARAMS)
    topic = Topic("imu")
    imu = ImuModule(_Hal(5, nack, spread), params, topic, compile=compile)
    imu.gyro_cal = None
    imu.gyro.zero = (3, -11, 0)
    imu.gyro.integer_mean = imu.accel.integer_mean = integer_mean
    return imu, params, topic


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("integer_mean", (True, False))
@pytest.mark.parametrize("nack,spread", ((0.0, 30000), (0.3, 3)))
def test_imu_law_equals_the_drivers_and_filter_bit_for_bit(variant, integer_mean, nack, spread):
    ref, p_ref, t_ref = _imu(None, integer_mean, nack, spread)
    law, p_law, t_law = _imu(hook(variant), integer_mean, nack, spread)
    assert law._law is not None and ref._law is None
    counts = np.random.default_rng(9).integers(0, 7, 600)
    for k, n in enumerate(counts):
        if k == 200:
            for p in (p_ref, p_law):
                p.set("ACC_BIAS_Y", 0.25)
        if k == 300:
            ref._filter.reset()
            law._filter.reset()
        for imu in (ref, law):
            imu._hal.clock.t_us = k * 10_000
            for _ in range(n):
                imu.spin()
            imu.run_frame()
        a, b = t_ref.latest, t_law.latest
        assert (b.timestamp_us, b.gyro_raw, b.accel_raw) == (a.timestamp_us, a.gyro_raw, a.accel_raw), k
        assert all(type(v) is int for v in b.gyro_raw + b.accel_raw)
        assert type(b) is type(a) and all(type(v) is float for v in b.gyro_rad_s + b.accel_m_s2 + b.accel_filtered_m_s2)
        assert bits(b.gyro_rad_s + b.accel_m_s2 + b.accel_filtered_m_s2) == \
            bits(a.gyro_rad_s + a.accel_m_s2 + a.accel_filtered_m_s2), k
        assert bits(law.gyro.rate_rad_s + law.accel.accel_m_s2) == bits(ref.gyro.rate_rad_s + ref.accel.accel_m_s2)
        assert law.gyro.sample_count == 0 == law.accel.sample_count


def test_numba_round_is_pythons_half_to_even():
    hook("numba")                                   # skips when FCSIM_JIT=0
    from fcsim.firmware_jit import _dispatcher      # the laws' numba options, any signature
    fn = _dispatcher(_round_all)
    xs = np.array([0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 2.4999999999999996, -3.5000000000000004, 1e15 + 0.5, 7.0])
    out = np.zeros_like(xs)
    fn(xs, out)
    assert out.tolist() == [float(round(x)) for x in xs.tolist()]


def _round_all(xs, out):
    for i in range(xs.size):
        out[i] = float(round(xs[i]))
