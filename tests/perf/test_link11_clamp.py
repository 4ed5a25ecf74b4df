"""The telemetry builders' clamps (gcs_bridge/telemetry.py ``_clamp``, ``_i16``: a Python float
rounded by adding and subtracting 1.5 * 2**52, a Python int only clamped, anything else through
the readable ``clamp_reference``) return what the reference returns, value and type, for every
bound pair the builders use, over seeded floats, exact ties, ints, the bounds' neighbours, -0.0,
subnormals, huge values, NaN, infinities, bools and numpy scalars (float32 arithmetic would not
round by the constant: those must take the reference)."""
from __future__ import annotations

import math
import random

import numpy as np
import pytest

from gcs_bridge import telemetry as tm

BOUNDS = [(0, tm.UINT16_MAX - 1), (-1, tm.INT16_MAX), (-1, 100), (-1, 2**31 - 1),
          (0, tm.UINT16_MAX), (0, 254), (0, 2**32 - 1), (0, 100),
          (tm.INT16_MIN, tm.INT16_MAX)]


def _values(rng: random.Random, lo: int, hi: int, n: int) -> list:
    special = [0.0, -0.0, 0.5, -0.5, 1.5, -1.5, 2.5, 5e-324, -5e-324, 2.2e-308, 1e300, -1e300,
               math.inf, -math.inf, math.nan, True, False, 0, -1, lo, hi, lo - 1, hi + 1,
               lo - 0.5, hi + 0.5, lo + 0.5, hi - 0.5, float(lo), float(hi), 2**60, -2**60,
               float(2**51), 2.0**52 + 1, np.float32(2.5), np.float32(1e5 + 0.5),
               np.float32(3.4e38), np.float64(2.5), np.float64(-0.5), np.int64(70_000),
               np.int32(-7), np.float32("nan"), np.float16(1.5)]
    out = list(special)
    span = max(abs(lo), abs(hi)) * 1.5 + 10
    for _ in range(n):
        k = rng.randrange(6)
        if k == 0:
            out.append(rng.uniform(-span, span))
        elif k == 1:
            out.append(rng.randrange(int(-span), int(span)) + 0.5)     # an exact tie
        elif k == 2:
            out.append(rng.randrange(int(-span), int(span)))          # an int
        elif k == 3:
            out.append(rng.uniform(-3, 3))
        elif k == 4:
            out.append(rng.choice((lo, hi)) + rng.choice((-1, 1)) * rng.random())
        else:
            out.append(np.float32(rng.uniform(-span, span)) if rng.random() < 0.5
                       else np.float64(rng.uniform(-span, span)))
    return out


@pytest.mark.filterwarnings("ignore::RuntimeWarning")    # numpy's own round of a huge float16
@pytest.mark.parametrize("lo, hi", BOUNDS)
def test_clamp_returns_the_reference_value_and_type(lo, hi):
    rng = random.Random(lo * 7 + hi)
    for v in _values(rng, lo, hi, 20_000):
        want = tm.clamp_reference(v, lo, hi)
        got = tm._clamp(v, lo, hi)
        assert got == want and type(got) is type(want), (v, got, want)
        if (lo, hi) == (tm.INT16_MIN, tm.INT16_MAX):
            got = tm._i16(v)
            assert got == want and type(got) is type(want), (v, got, want)


def test_the_rounder_is_exact_below_its_bound_and_the_bounds_are_within_it():
    assert tm.ROUNDER == 1.5 * 2.0**52
    assert all(max(abs(lo), abs(hi)) < tm.ROUNDER_EXACT_BELOW for lo, hi in BOUNDS)
    rng = random.Random(5)
    for _ in range(20_000):
        v = rng.uniform(-1, 1) * 2.0 ** rng.randrange(0, 51)
        assert int(v + tm.ROUNDER - tm.ROUNDER) == round(v), v
