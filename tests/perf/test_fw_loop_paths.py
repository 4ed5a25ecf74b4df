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
from firmware_model.lib.dcm import DcmGains, heading_vector
from firmware_model.lib.dcm_law import DcmLaw, dcm_step
from firmware_model.lib.law_compiler import compiled
from firmware_model.lib.rc import Channel, stick_to_angle_rad, stick_to_rate_rad_s
from firmware_model.messages import FlightMode
from firmware_model.modules.flight_control import Setpoint, stick_setpoint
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


@pytest.mark.parametrize("variant", VARIANTS)
def test_dcm_step_field_equals_the_readable_heading_then_update_then_the_properties(variant):
    """The estimator's one call with the compass (the heading computed in the law) against
    heading_vector at euler_rad's roll and pitch, then update, then the two properties."""
    rng = np.random.default_rng(8)
    step = compiled(dcm_step, hook(variant))
    a, b = DcmLaw(step=step), DcmLaw(step=step)
    for k in range(400):
        gyro = tuple(float(v) for v in rng.standard_normal(3) * 0.4)
        accel = tuple(float(v) for v in rng.standard_normal(3) * 2.0 + (0.0, 0.0, -9.8))
        field = None if k % 5 == 0 else tuple(float(v) for v in rng.standard_normal(3) * 0.4)
        if k % 50 == 7:
            gyro, field = (-0.0, 0.0, -0.0), (0.0, -0.0, 0.4)
        dt = float(rng.uniform(0.0002, 0.05))
        a.update(gyro, accel, dt, None if field is None else heading_vector(field, *a.euler_rad[:2]))
        q, euler = b.step_field(gyro, accel, dt, field)
        assert bits(q) == bits(a.q_ned_frd) and bits(euler) == bits(a.euler_rad), k
        assert type(q) is tuple and type(euler) is tuple and all(type(v) is float for v in q + euler)
        state = np.r_[DL.R:DL.GYRO, DL.EULER:DL.LEN]
        assert bits(b._b[state]) == bits(a._b[state]), k
    a.update((math.nan, 0.0, 0.0), (0.0, 0.0, -9.8), 0.01, heading_vector((0.2, 0.0, 0.4), *a.euler_rad[:2]))
    with pytest.raises(ValueError) as ref_err:
        a.q_ned_frd
    with pytest.raises(ValueError) as err:
        b.step_field((math.nan, 0.0, 0.0), (0.0, 0.0, -9.8), 0.01, (0.2, 0.0, 0.4))
    assert str(err.value) == str(ref_err.value)


def _stick_reference(sp: Setpoint, cmds, mode: FlightMode, limit: float) -> None:
    """stick_setpoint as it read before its arithmetic was inlined: rc's helpers, the builtins."""
    sp.yaw_rate_rad_s = stick_to_rate_rad_s(cmds[Channel.YAW])
    sp.yaw_rad, sp.throttle_us, sp.altitude_m, sp.climb_m_s = None, cmds[Channel.THROTTLE], None, 0.0
    if mode is FlightMode.RATE:
        sp.rates_rad_s = (stick_to_rate_rad_s(cmds[Channel.ROLL]), -stick_to_rate_rad_s(cmds[Channel.PITCH]),
                          sp.yaw_rate_rad_s)
        sp.rate_mode = True
    else:
        sp.rates_rad_s = None
        sp.roll_rad = max(-limit, min(limit, stick_to_angle_rad(cmds[Channel.ROLL])))
        sp.pitch_rad = max(-limit, min(limit, -stick_to_angle_rad(cmds[Channel.PITCH])))
        sp.rate_mode = False


def test_stick_setpoint_equals_rcs_helpers_and_the_builtins_bit_for_bit():
    rng = np.random.default_rng(11)
    fields = Setpoint.__slots__
    for k in range(3000):
        cmds = [int(v) for v in rng.integers(900, 2100, 8)]
        if k % 10 == 0:
            cmds[Channel.ROLL] = cmds[Channel.PITCH] = 1500           # -0.0 and 0.0 against a 0 limit
        mode = (FlightMode.RATE, FlightMode.ATTITUDE, FlightMode.ALT_HOLD)[k % 3]
        limit = (0.0, 0.3, math.radians(45.0), math.nan, 2.0)[k % 5]
        ref, fast = Setpoint(), Setpoint()
        _stick_reference(ref, cmds, mode, limit)
        stick_setpoint(fast, cmds, mode, limit)
        for name in fields:
            a, b = getattr(ref, name), getattr(fast, name)
            assert type(a) is type(b), (k, name)
            if isinstance(a, (float, tuple)):
                assert bits(a) == bits(b), (k, name)
            else:
                assert a == b, (k, name)
