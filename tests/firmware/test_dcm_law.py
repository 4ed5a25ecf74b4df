"""dcm_law.dcm_step (Python and compiled) equals DcmEstimator bit for bit on random inputs."""
from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_model.lib.dcm import DcmEstimator, DcmGains
from firmware_model.lib.dcm_law import DcmLaw, dcm_step
from firmware_model.lib.law_compiler import compiled
from tests.firmware.law_variants import VARIANTS, bits, hook


def _state(est):
    return bits([*est.R, *est.omega_p, *est.omega_i, *est.euler_rad, *est.q_ned_frd])


@pytest.mark.parametrize("variant", VARIANTS)
def test_dcm_law_equals_the_estimator_bit_for_bit(variant):
    rng = np.random.default_rng(21)
    step = compiled(dcm_step, hook(variant))
    for trial in range(20):
        kp, ki = rng.uniform(0.0, 0.3, 2)
        gains = DcmGains(float(kp), float(ki) * 0.01, -float(kp), -float(ki) * 0.01)
        psi = float(rng.uniform(-math.pi, math.pi))
        ref, law = DcmEstimator(gains), DcmLaw(gains, step=step)
        ref.reset((math.cos(psi), math.sin(psi)))
        law.reset((math.cos(psi), math.sin(psi)))
        assert bits(law.euler_rad) == bits(ref.euler_rad) and bits(law.q_ned_frd) == bits(ref.q_ned_frd)
        for k in range(150):
            gyro = tuple(float(v) for v in rng.standard_normal(3) * (3.0 if trial % 2 else 0.3))
            accel = tuple(float(v) for v in rng.standard_normal(3) * 3.0 + (0.0, 0.0, -9.8))
            dt = float(rng.uniform(0.0002, 0.05))
            hdg = None if k % 4 == 0 else (math.cos(k * 0.07), math.sin(k * 0.07))
            ref.update(gyro, accel, dt, hdg)
            law.update(gyro, accel, dt, hdg)
            assert _state(law) == _state(ref), (trial, k)
        a = (0.3, -0.2, -9.7)
        assert bits(law.earth_accel_m_s2(a)) == bits(ref.earth_accel_m_s2(a))
    # the Python law itself, or numba's compiled entry point for the law's one signature
    assert (step is dcm_step) == (variant == "python")
    if variant == "numba":
        from fcsim.firmware_jit import _dispatcher, law_signature
        assert step is _dispatcher(dcm_step).overloads[law_signature()].entry_point


@pytest.mark.parametrize("variant", VARIANTS)
def test_dcm_law_gains_and_reset_follow_the_estimator(variant):
    law = DcmLaw(step=compiled(dcm_step, hook(variant)))
    law.update((0.1, 0.2, 0.3), (0.5, 0.0, -9.0), 0.01, (0.0, 1.0))
    assert law.omega_i[2] != 0.0 and law.omega_p[2] != 0.0
    law.gains = DcmGains(0.0, 0.0, 0.0, 0.0)
    assert law.gains == DcmGains(0.0, 0.0, 0.0, 0.0)
    law.reset((0.0, 2.0))                                   # yaw 90 deg, corrections zeroed
    assert law.omega_p == [0.0, 0.0, 0.0] == law.omega_i
    assert law.euler_rad[2] == pytest.approx(math.pi / 2, abs=1e-15)
    assert law.R == (0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)


@pytest.mark.parametrize("variant", VARIANTS)
def test_dcm_law_raises_on_reading_a_quaternion_that_has_no_norm_like_the_estimator(variant):
    ref, law = DcmEstimator(), DcmLaw(step=compiled(dcm_step, hook(variant)))
    nan = (math.nan, 0.0, 0.0)
    ref.update(nan, (0.0, 0.0, -9.8), 0.01)
    law.update(nan, (0.0, 0.0, -9.8), 0.01)            # no error yet: as the estimator's update
    assert bits(law.R) == bits(ref.R)
    with pytest.raises(ValueError, match="cannot normalise") as want:
        ref.q_ned_frd
    with pytest.raises(ValueError, match="cannot normalise") as got:
        law.q_ned_frd
    assert str(got.value) == str(want.value)
