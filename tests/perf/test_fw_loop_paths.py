"""The firmware's fast loop (imu -> estimator -> control) on its compiled laws: the one-call
paths equal the readable ones, and the buffers the laws are called on are what they were
compiled for.

``fcsim.firmware_jit.njit_law`` hands the firmware numba's compiled entry point for the one
signature (a C-contiguous float64 buffer), without the dispatcher's per-call type check, so
the buffers' type and length are checked here; ``DcmLaw.step`` (the estimator's one call)
must equal ``update`` followed by the two properties, bit for bit, NaN and -0.0 included.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import fcsim.runner as runner
from fcsim.config import load_vehicle
from fcsim.plant import jit
from firmware_model.lib import control_law as CL
from firmware_model.lib import dcm_law as DL
from firmware_model.lib import imu_law as IL
from firmware_model.lib.dcm import DcmGains
from firmware_model.lib.dcm_law import DcmLaw, dcm_step
from firmware_model.lib.law_compiler import compiled
from tests.firmware.law_variants import VARIANTS, bits, hook


def test_the_law_buffers_are_the_compiled_signature(monkeypatch):
    if not jit._enabled():
        pytest.skip("FCSIM_JIT=0: no compiled laws")
    from fcsim.firmware_jit import njit_law
    monkeypatch.setattr(runner, "firmware_compiler", lambda: njit_law)
    fw = runner.Simulation(load_vehicle(), seed=3).firmware
    for buf, n in ((fw.imu._b, IL.LEN), (fw.estimator._filter._b, DL.LEN), (fw.control._b, CL.LEN)):
        assert buf.dtype == np.float64 and buf.flags.c_contiguous and buf.ndim == 1 and buf.size == n
    for law in (fw.imu._law, fw.estimator._filter._step, fw.control._law):
        assert type(law).__name__ == "builtin_function_or_method"      # the compiled entry point


@pytest.mark.parametrize("variant", VARIANTS)
def test_dcm_step_equals_update_then_the_properties(variant):
    rng = np.random.default_rng(5)
    step = compiled(dcm_step, hook(variant))
    gains = DcmGains(0.2, 0.001, -0.2, -0.001)
    a, b = DcmLaw(gains, step=step), DcmLaw(gains, step=step)
    for k in range(400):
        gyro = tuple(float(v) for v in rng.standard_normal(3))
        accel = tuple(float(v) for v in rng.standard_normal(3) * 2.0 + (0.0, 0.0, -9.8))
        if k % 50 == 7:
            gyro = (-0.0, 0.0, -0.0)
        dt = float(rng.uniform(0.0002, 0.05))
        hdg = None if k % 3 == 0 else (math.cos(k * 0.1), math.sin(k * 0.1))
        a.update(gyro, accel, dt, hdg)
        q, euler = b.step(gyro, accel, dt, hdg)
        assert bits(q) == bits(a.q_ned_frd) and bits(euler) == bits(a.euler_rad), k
        assert type(q) is tuple and type(euler) is tuple and all(type(v) is float for v in q + euler)
        state = np.r_[DL.R:DL.GYRO, DL.EULER:DL.LEN]       # matrix, corrections, gains, outputs
        assert bits(b._b[state]) == bits(a._b[state]), k
    # a NaN rate poisons the matrix: both raise the same error when the quaternion is read
    a.update((math.nan, 0.0, 0.0), (0.0, 0.0, -9.8), 0.01, None)
    with pytest.raises(ValueError) as ref_err:
        a.q_ned_frd
    with pytest.raises(ValueError) as err:
        b.step((math.nan, 0.0, 0.0), (0.0, 0.0, -9.8), 0.01, None)
    assert str(err.value) == str(ref_err.value)
