"""The frame burst (fcsim/burst/frame.py) flies bit for bit what the per-pass loop flies.

Every comparison is exact: plant state, every chip's register bytes, PWM and the firmware's
attitude after every frame, for a seeded flight on the burst path against the same flight with
the burst switched off (``sim.burst = None``: the per-pass reference loop on every frame).
"""
from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from fcsim.config import load_vehicle
from fcsim.plant import layout as L
from fcsim.runner import Simulation
from fcsim.scenario import Scenario, Step, load_scenario
from fcsim.burst import kernel as BK
from fcsim.sensors.adxl345 import (REG_BW_RATE, REG_DATA_FORMAT, REG_DATAX0, REG_INT_SOURCE,
                                   REG_OFSX, REG_POWER_CTL, Adxl345Chip)
from fcsim.burst.frame import FrameBurst, compiled
from fcsim.sensors.itg3200 import (REG_DLPF_FS, REG_GYRO_XOUT_H, REG_INT_STATUS, REG_PWR_MGM,
                                   REG_SMPLRT_DIV, Itg3200Chip)

ROOT = Path(__file__).resolve().parents[2]
HOVER_STEPS = ROOT / "benchmarks" / "hover_steps.toml"      # take-off, altitude hold, roll steps

pytestmark = pytest.mark.skipif(not compiled(), reason="the burst runs only with compiled kernels")


def _frame_state(sim) -> tuple:
    b = sim.hal.board
    att = sim.firmware.attitude_topic.latest
    return (sim.plant.x.tobytes(), sim.plant.time_us, sim.clock.now_us(),
            bytes(b.accel.register_file), bytes(b.gyro.register_file), bytes(b.mag.register_file),
            tuple(sim.hal.pwm.pulses_us), None if att is None else dataclasses.astuple(att),
            sim.hal.i2c.transactions, sim.hal.i2c.nacks, b.mag.measurements)


def _fly(scenario: Scenario, burst: bool, loop_rate_hz: int = 100, seed: int = 7):
    sim = Simulation(load_vehicle(), seed=seed, scenario=scenario, loop_rate_hz=loop_rate_hz)
    if not burst:
        sim.burst = None
    rows = []
    while sim.time_s < scenario.duration_s - 1e-9:
        sim.step_frame()
        rows.append(_frame_state(sim))
    return sim, rows


def _assert_same_flight(a_rows, b_rows):
    assert len(a_rows) == len(b_rows)
    for k, (a, b) in enumerate(zip(a_rows, b_rows)):
        if a != b:
            names = ("plant x", "plant time", "clock", "accel regs", "gyro regs", "mag regs", "pwm",
                     "attitude", "bus transactions", "bus nacks", "mag measurements")
            bad = [n for n, u, v in zip(names, a, b) if u != v]
            pytest.fail(f"frame {k}: {', '.join(bad)} differ")


@pytest.mark.parametrize("loop_rate_hz", [100, 400])
def test_seeded_flight_on_the_burst_equals_the_per_pass_loop_bit_for_bit(loop_rate_hz):
    scenario = load_scenario(HOVER_STEPS)
    fast, fast_rows = _fly(scenario, True, loop_rate_hz)
    ref, ref_rows = _fly(scenario, False, loop_rate_hz)
    _assert_same_flight(fast_rows, ref_rows)
    assert -fast.plant.position_ned_m[2] > 0.5                  # it took off
    assert max(abs(r[7][2][0]) for r in fast_rows if r[7]) > 0.1  # and rolled (> 6 deg)
    assert fast.hal.board.mag.measurements > 50
    # nearly every frame ran on the burst (a noise block about to run out is extended by its
    # next block before the frame: FrameBurst._extend_noise; none falls on the per-pass loop)
    assert fast.burst.frames_burst > 0.97 * fast.frames
    assert fast.burst.frames_per_pass == 0


def _with_faults(base: Scenario) -> Scenario:
    faults = [(3.0, (("SIM_ACC_RND", 0.4),)),          # the IMU filter: per-pass frames
              (3.4, (("SIM_ACC_RND", 0.0),)),
              (3.8, (("SIM_I2C_NACK", 2),)),           # the gyro NACKs: bursts, the bus says no
              (4.1, (("SIM_I2C_NACK", 0),)),
              (4.5, (("SIM_ENGINE_FAIL", 1), ("SIM_ENGINE_MUL", 0.93))),   # plant epoch moves
              (4.9, (("SIM_ENGINE_FAIL", 0),)),
              (5.2, (("SIM_WIND_TURB", 1.5), ("SIM_WIND_SPD", 2.0))),      # turbulence: per-pass
              (5.6, (("SIM_WIND_TURB", 0.0),)),
              (6.4, (("SIM_GYR_BIAS_X", 0.02),)),      # IMU bias to the end
              ]
    steps = list(base.steps) + [Step(int(round(t * 1e6)), fault=f) for t, f in faults]
    steps.sort(key=lambda s: s.t_us)
    return Scenario("faults-mid-flight", 8.0, tuple(steps))


def test_mid_flight_faults_switch_paths_and_the_flight_stays_bit_identical():
    scenario = _with_faults(load_scenario(HOVER_STEPS))
    fast, fast_rows = _fly(scenario, True)
    ref, ref_rows = _fly(scenario, False)
    _assert_same_flight(fast_rows, ref_rows)
    b = fast.burst
    # the IMU-fault, turbulence and bias windows (about 0.4 + 0.4 + 1.6 s) ran per pass
    assert 200 <= b.frames_per_pass <= 300
    assert b.frames_burst >= 500
    assert fast.hal.i2c.nacks > 20                             # the NACK window was flown


@pytest.mark.parametrize("spins_per_frame", [1, 3])
def test_other_pass_counts_and_a_reboot_mid_flight_stay_bit_identical(spins_per_frame):
    """A reboot builds a new firmware on the same HAL and puts the plant back at home: the burst
    binds to the new firmware and reloads the chips' state."""
    rows = []
    for burst in (True, False):
        sim = Simulation(load_vehicle(), seed=5, scenario=load_scenario(HOVER_STEPS),
                         spins_per_frame=spins_per_frame)
        if not burst:
            sim.burst = None
        states = []
        for k in range(520):
            if k == 420:
                sim.reboot()
            sim.step_frame()
            states.append(_frame_state(sim))
        rows.append(states)
        if burst:
            assert sim.reboots == 1 and sim.burst.frames_burst > 480
    _assert_same_flight(*rows)
    assert max(-np.frombuffer(r[0])[L.X_PD] for r in rows[0][:420]) > 0.3    # it flew before the reboot


def test_a_nan_plant_raises_at_the_same_pass_on_both_paths():
    outcomes = []
    for burst in (True, False):
        sim = Simulation(load_vehicle(), seed=3)
        if not burst:
            sim.burst = None
        sim.run(2.7)
        frames_burst = sim.burst.frames_burst if sim.burst else 0
        sim.plant.x[L.X_WX] = math.nan
        with pytest.raises(ValueError, match="NaN"):
            sim.step_frame()
        outcomes.append((sim.clock.now_us(), sim.plant.time_us, bytes(sim.hal.board.accel.register_file),
                         sim.hal.i2c.transactions))
        if burst:
            assert frames_burst > 200
    assert outcomes[0] == outcomes[1]


def _chip_pair(kind: int, setup, sigma: float):
    make = (lambda r: Adxl345Chip(r, sigma)) if kind == BK.KIND_ADXL345 else (lambda r: Itg3200Chip(r, sigma))
    a, b = make(np.random.default_rng(4)), make(np.random.default_rng(4))
    for reg, val in setup:
        assert a.write_registers(reg, bytes([val])) and b.write_registers(reg, bytes([val]))
    return a, b


@pytest.mark.parametrize("kind, setup, sigma", [
    (BK.KIND_ADXL345, [(REG_POWER_CTL, 0x08), (REG_DATA_FORMAT, 0x0B), (REG_BW_RATE, 0x0C)], 0.05),
    (BK.KIND_ADXL345, [(REG_POWER_CTL, 0x08), (REG_DATA_FORMAT, 0x0D), (REG_OFSX, 0xF3)], 0.05),  # justified
    (BK.KIND_ADXL345, [(REG_POWER_CTL, 0x08)], 0.0),                                            # no noise
    (BK.KIND_ADXL345, [], 0.05),                                                                # standby
    (BK.KIND_ITG3200, [(REG_DLPF_FS, 0x1B), (REG_SMPLRT_DIV, 0x03)], 0.003),
    (BK.KIND_ITG3200, [(REG_DLPF_FS, 0x1B)], 0.0),                                              # no noise
    (BK.KIND_ITG3200, [(REG_DLPF_FS, 0x03)], 0.003),                                            # wrong FS
    (BK.KIND_ITG3200, [(REG_DLPF_FS, 0x18), (REG_PWR_MGM, 0x40)], 0.003),                       # asleep
])
def test_compiled_chip_sample_writes_the_bytes_of_the_chips_sample(kind, setup, sigma):
    """Irregular steps (the low-pass α recomputed), saturating inputs, every chip mode."""
    fast, ref = _chip_pair(kind, setup, sigma)
    c = 0 if kind == BK.KIND_ADXL345 else 1
    data, status, bit = (REG_DATAX0, REG_INT_SOURCE, 0x80) if c == 0 else (REG_GYRO_XOUT_H, REG_INT_STATUS, 0x01)
    fb = FrameBurst(1)
    fast._noise._buf = np.random.default_rng(99).standard_normal(3 * 4000).tolist()
    ref._noise._buf = list(fast._noise._buf)
    fb._load_chip(c, fast, kind)
    noise = fb._noise
    out = np.zeros((1, BK.OUT_COLS), dtype=np.uint8)
    rng = np.random.default_rng(9)
    t = 0
    for k in range(3000):
        t += int(rng.integers(200, 3000))
        u = [float(v) for v in rng.standard_normal(3) * (40.0 if k % 97 == 0 else 5.0)]   # saturates too
        if k % 13 == 0:                          # exact halves of a count: floor(x + 0.5) at ties
            u[0] = (round(u[0] * 10) + 0.5) / 10
        ref.sample(u[0], u[1], u[2], t)
        col = 7 * c
        assert BK._chip_sample(fb._ist, fb._fst, c, noise, u[0], u[1], u[2], t, out, 0, col) == BK.STOP_NONE
        regs = ref.register_file
        assert bool(out[0, col]) == bool(regs[status] & bit), k
        if out[0, col]:
            assert bytes(out[0, col + 1:col + 7]) == bytes(regs[data:data + 6]), k
        regs[status] &= ~bit & 0xFF
        assert fb._ist[c, BK.I_NOISE_I] == ref._noise._i
        assert fb._fst[c, BK.F_Y0] == ref._lpf._y0 and fb._fst[c, BK.F_Y2] == ref._lpf._y2


def test_numba_integer_and_floor_semantics_match_python():
    """What the kernel relies on: ``//`` floors (negative numerators too), ``math.floor`` of
    ties and negatives, ``&`` and ``>>`` on negative int64 as two's complement."""
    # (the kernel compiles with numba's "numpy" error model, as the plant kernel: it differs from
    # the default only for a zero divisor, which the pass schedule never has)
    for opts in ({}, {"error_model": "numpy"}):
        floordiv = numba.njit(**opts)(lambda a, b: a // b)
        floor = numba.njit(**opts)(lambda x: math.floor(x))
        low16 = numba.njit(**opts)(lambda v, s: ((v << s) & 0xFFFF, (v & 0xFFFF) >> 8))
        for a in (-2001, -1000, -999, -1, 0, 1, 999, 1000, 2500, 12_345_678_901):
            assert floordiv(a, 1000) == a // 1000 and floordiv(a, 3) == a // 3
        for x in (-2.5, -1.5, -0.5, -0.0, 0.5, 1.5, 2.5, -1e-300, 1e15 + 0.5, -32768.5):
            assert floor(x) == math.floor(x)
        for v, s in ((-1, 0), (-512, 6), (511, 6), (-32768, 0), (32767, 0), (-3, 3)):
            assert low16(v, s) == (((v << s) & 0xFFFF), ((v & 0xFFFF) >> 8))


@pytest.mark.skipif(not compiled(), reason="FCSIM_JIT=0: nothing is compiled")
def test_the_burst_kernel_is_runtime_free_with_the_plant_helpers_inlined():
    """The burst kernel and its helpers compile as the plant kernel does (fcsim/plant/jit_kernel.py:
    no reference counting, helpers inlined), the plant's two buffer helpers recompiled from their
    own source for it (the flights above prove the bytes); a numba without the options keeps
    the plant's compiled helpers."""
    from fcsim.plant import jit_kernel, vehicle
    if not jit_kernel._supported():
        assert BK._advance_buf is vehicle._advance_buf and BK._imu_view_buf is vehicle._imu_view_buf
        return
    assert BK.frame_burst.targetoptions["_nrt"] is False
    assert BK.frame_burst.targetoptions["forceinline"] is False          # the entry point
    for helper in (BK._chip_sample, BK._lay_registers, BK._advance_buf, BK._imu_view_buf):
        assert helper.targetoptions["_nrt"] is False and helper.targetoptions["forceinline"] is True
    assert BK._advance_buf.py_func is vehicle._advance_buf.py_func
    assert BK._imu_view_buf.py_func is vehicle._imu_view_buf.py_func
    assert BK._advance_buf is not vehicle._advance_buf


def test_python_reference_kernels_run_the_per_pass_loop():
    code = ("from fcsim.config import load_vehicle; from fcsim.runner import Simulation; "
            "sim = Simulation(load_vehicle()); sim.run(0.05); "
            "from fcsim.burst.frame import compiled; print(sim.burst is None, compiled(), sim.frames)")
    env = {**os.environ, "FCSIM_JIT": "0", "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env,
                         cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["True", "False", "5"]
