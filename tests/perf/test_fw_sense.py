"""The IMU and estimator rows on their compiled laws equal the readable classes bit for bit.

``Firmware(compile=None)`` evaluates the IMU with the drivers' ``evaluate`` and ``AccelFilter``
and estimates with ``DcmEstimator`` and ``heading_vector``; with ``compile=njit_law`` the IMU
law returns the sample's tuples and the DCM law computes the tilt-compensated heading from the
magnetometer field itself.  A seeded flight through everything that changes what these rows
see -- a magnetometer bias, the compass switched off and on (EST_USE_MAG), a dead compass (the
stale-field rule), an IMU noise fault (the per-pass reads), new DCM gains, HDG_FUSION on, a
reboot and a gyro + accel calibration after it -- must publish the same IMU samples and
attitude estimates (values to the bit, and their types), and fly the same plant.
"""
from __future__ import annotations

import dataclasses
import struct

import pytest

import fcsim.runner as runner
from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.firmware_jit import njit_law
from fcsim.plant import jit
from fcsim.scenario import load_scenario
from firmware_model.params import SetResult
from tests.perf.test_frame_burst import HOVER_STEPS

pytestmark = pytest.mark.skipif(not jit._enabled(), reason="FCSIM_JIT=0: no compiled laws to compare")

#: (sim time s, parameter, value), or (sim time s, action)
EVENTS = ((3.2, "SIM_MAG_BIAS_X", 0.3), (3.6, "EST_USE_MAG", 0), (4.0, "EST_USE_MAG", 1),
          (4.3, "SIM_MAG_FAIL", 2), (5.0, "SIM_MAG_FAIL", 0), (5.2, "SIM_GYR_RND", 0.3),
          (5.4, "SIM_GYR_RND", 0.0), (5.5, "EST_KP_YAW", -0.3), (6.5, "HDG_FUSION", 1),
          (9.5, "reboot"), (9.7, "calibrate"))


def _bits(v):
    """Floats as their bit patterns (-0.0 is not 0.0, NaNs compare), with every value's type."""
    if isinstance(v, tuple):
        return tuple(_bits(x) for x in v)
    if type(v) is float:
        return ("f", struct.pack("<d", v))
    return (type(v).__name__, v)


def _fly(compile_hook, monkeypatch, loop_rate_hz, until_s, events=EVENTS):
    monkeypatch.setattr(runner, "firmware_compiler", lambda: compile_hook)
    sim = runner.Simulation(load_vehicle(), seed=5, scenario=load_scenario(HOVER_STEPS),
                            loop_rate_hz=loop_rate_hz, extra_params=SIM_PARAMS)
    todo = list(events)
    rows = []
    sim.sense_aux = aux = []                                 # (time s, altitude m, mag topic seq)
    while sim.time_s < until_s:
        while todo and sim.time_s >= todo[0][0]:
            ev = todo.pop(0)
            if ev[1] == "reboot":
                sim.reboot()
            elif ev[1] == "calibrate":
                sim.firmware.imu.start_calibration(gyro=True, accel=True)
            else:
                assert sim.params.set(ev[1], ev[2]) is SetResult.OK
        sim.step_frame()
        fw = sim.firmware
        imu, att, f = fw.imu_topic.latest, fw.attitude_topic.latest, fw.estimator._filter
        rows.append((
            None if imu is None else (type(imu).__name__, _bits(dataclasses.astuple(imu))),
            None if att is None else (type(att).__name__, _bits(dataclasses.astuple(att))),
            fw.imu_topic.seq, fw.attitude_topic.seq,
            _bits(tuple(f.R)), _bits(tuple(f.omega_p)), _bits(tuple(f.omega_i)),
            _bits(fw.imu.gyro.rate_rad_s), _bits(fw.imu.accel.accel_m_s2),
            sim.plant.x.tobytes(), tuple(sim.hal.pwm.pulses_us)))
        aux.append((sim.time_s, -float(sim.plant.position_ned_m[2]), fw.mag_topic.seq))
    return sim, rows


def _same(fast, ref):
    names = ("imu sample", "attitude", "imu seq", "attitude seq", "R", "omega_p", "omega_i",
             "gyro driver rate", "accel driver value", "plant x", "pwm")
    assert len(fast) == len(ref)
    for k, (a, b) in enumerate(zip(fast, ref)):
        if a != b:
            pytest.fail(f"frame {k}: {', '.join(n for n, u, v in zip(names, a, b) if u != v)} differ")


def test_the_sense_rows_fly_the_readable_classes_flight_bit_for_bit(monkeypatch):
    fast_sim, fast = _fly(njit_law, monkeypatch, 100, 11.5)
    ref_sim, ref = _fly(None, monkeypatch, 100, 11.5)
    assert type(fast_sim.firmware.estimator._filter).__name__ == "DcmLaw"
    assert type(ref_sim.firmware.estimator._filter).__name__ == "DcmEstimator"
    _same(fast, ref)
    assert fast_sim.reboots == 1 and not fast_sim.firmware.imu.calibrating
    assert fast_sim.params.get("ACC_BIAS_Z") != 0.0                   # the calibration ended
    aux = fast_sim.sense_aux
    assert max(alt for _, alt, _ in aux) > 0.5                        # it took off
    # the compass was dead long enough for the estimator to drop its stale field
    dead = [seq for t, _, seq in aux if 4.3 < t < 5.0]
    assert len(dead) > 50 and dead[0] == dead[-1]
    assert fast_sim.firmware.estimator._use_mag


def test_the_sense_rows_at_400_hz_equal_the_readable_classes(monkeypatch):
    events = ((2.8, "SIM_MAG_BIAS_Y", -0.2), (3.4, "SIM_MAG_FAIL", 2), (3.9, "SIM_MAG_FAIL", 0))
    _, fast = _fly(njit_law, monkeypatch, 400, 4.5, events)
    _, ref = _fly(None, monkeypatch, 400, 4.5, events)
    _same(fast, ref)
