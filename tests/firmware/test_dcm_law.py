"""dcm_law.dcm_step (Python and compiled) equals DcmEstimator bit for bit on random inputs, and
the heading the law computes from a magnetometer field equals heading_vector's."""
from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_model.lib import dcm_law as DL
from firmware_model.lib.dcm import DcmEstimator, DcmGains, heading_vector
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


#: the law run as Python computes on numpy scalars, which warn at an overflow or a NaN where
#: Python's floats (and the compiled law) are silent; the values are the same
_QUIET = pytest.mark.filterwarnings("ignore::RuntimeWarning")


def _fields(rng, n):
    """Magnetometer fields: random in gauss and in counts, a level field (m_y = 0), zero and
    -0.0 components, subnormal and huge ones (hypot's scaling branches)."""
    out = [tuple(float(v) for v in rng.standard_normal(3) * s) for s in (0.5, 400.0) for _ in range(n)]
    out += [(0.0, 0.0, 0.0), (-0.0, 0.0, -0.0), (0.0, 0.0, 0.45), (0.2, -0.0, 0.4), (-0.3, 0.0, 0.0),
            (5e-324, -3e-320, 1e-310), (1e-310, 2e-311, 0.0), (2.2e-308, 1e-308, -3e-308),
            (1e300, -1.5e300, 2e300), (1.7e308, 1.7e308, 0.0)]
    return out


@_QUIET
@pytest.mark.parametrize("variant", VARIANTS)
def test_the_law_computes_the_heading_vector_of_the_readable_function_bit_for_bit(variant):
    """step_field(field) = heading_vector(field, roll, pitch) at the last step's angles, then the
    step: CPython's math.hypot written out in the law, every branch (zero, subnormal, huge)."""
    rng = np.random.default_rng(33)
    step = compiled(dcm_step, hook(variant))
    gains = DcmGains(0.1, 0.0002, -0.1, -0.0002)
    ref, law = DcmEstimator(gains), DcmLaw(gains, step=step)
    for k, field in enumerate(_fields(rng, 300)):
        gyro = tuple(float(v) for v in rng.standard_normal(3) * 0.5)
        accel = tuple(float(v) for v in rng.standard_normal(3) + (0.0, 0.0, -9.8))
        if k % 7 == 3:
            field = None                                  # no compass this frame
        hdg = None if field is None else heading_vector(field, *ref.euler_rad[:2])
        ref.update(gyro, accel, 0.01, hdg)
        q, euler = law.step_field(gyro, accel, 0.01, field)
        assert bits(q) == bits(ref.q_ned_frd) and bits(euler) == bits(ref.euler_rad), (k, field)
        assert _state(law) == _state(ref), (k, field)
        if hdg is not None:
            assert bits(law._b[DL.HDG:DL.HDG + 2]) == bits(hdg), (k, field)
    # the heading's hypot on its own, at a tilt, against CPython's for every field
    for field in _fields(rng, 200):
        for roll, pitch in ((0.0, 0.0), (0.3, -0.2), (-2.9, 1.4)):
            law._b[DL.EULER], law._b[DL.EULER + 1] = roll, pitch
            law._b[DL.R:DL.R + 9] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
            law.step_field((0.0, 0.0, 0.0), (0.0, 0.0, -9.8), 0.01, field)
            assert bits(law._b[DL.HDG:DL.HDG + 2]) == bits(heading_vector(field, roll, pitch)), (field, roll)


@_QUIET
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("bad", ((math.nan, 0.2, 0.4), (0.1, math.inf, 0.4), (-math.inf, math.nan, 0.0)))
def test_a_non_finite_field_steers_the_law_as_the_readable_heading(variant, bad):
    """A NaN or infinite field: the same heading (hypot's inf-before-NaN rule included), the
    same matrix, and the same error once the quaternion has no norm."""
    ref, law = DcmEstimator(), DcmLaw(step=compiled(dcm_step, hook(variant)))
    hdg = heading_vector(bad, *ref.euler_rad[:2])
    ref.update((0.01, 0.0, 0.0), (0.0, 0.0, -9.8), 0.01, hdg)
    try:
        want = bits(ref.q_ned_frd)
    except ValueError as e:
        want = str(e)
    try:
        got = bits(law.step_field((0.01, 0.0, 0.0), (0.0, 0.0, -9.8), 0.01, bad)[0])
    except ValueError as e:
        got = str(e)
    assert got == want
    assert bits(law._b[DL.HDG:DL.HDG + 2]) == bits(hdg)
    assert bits(law.R) == bits(ref.R) and bits(law.omega_i) == bits(ref.omega_i)
