"""The firmware's compiled per-frame laws fly the readable reference classes' flight bit for bit.

``Firmware(..., compile=None)`` flies the readable classes (DcmEstimator, FlightControl's
cascade with update_pid and motor_outputs, ImuModule's evaluate and AccelFilter);
``compile=njit_law`` flies their pure laws (firmware_model/lib/*_law.py) compiled by
numba.  A seeded flight -- arm, take-off, altitude hold with roll, pitch and yaw steps,
then rate and attitude mode, with parameter changes mid-flight -- must give the same plant state, PWM, DCM and PID integrals in every
frame, to the last bit.
"""
from __future__ import annotations

import numpy as np
import pytest

import fcsim.runner as runner
from fcsim import firmware_jit
from fcsim.config import load_vehicle
from fcsim.firmware_jit import njit_law
from fcsim.plant import jit
from fcsim.plant.jit_marker import cache_key
from fcsim.scenario import load_scenario

pytestmark = pytest.mark.skipif(not jit._enabled(), reason="FCSIM_JIT=0: no compiled laws to compare")

SCENARIO = """
schema = "fcsim.scenario/1"
name = "fw-laws"
duration_s = 15.0
[[steps]]
t_s = 2.5
command = "arm"
[[steps]]
t_s = 2.6
command = "takeoff"
value = 1.0
[[steps]]
t_s = 5.0
rc = { aux1 = 2000, throttle = 1500 }
[[steps]]
t_s = 5.1
command = "mode"
value = "ALT_HOLD"
[[steps]]
t_s = 6.0
rc = { roll = 1650, yaw = 1600 }
[[steps]]
t_s = 7.0
rc = { roll = 1500, pitch = 1350, yaw = 1500 }
[[steps]]
t_s = 8.0
rc = { pitch = 1500, yaw = 1380 }
[[steps]]
t_s = 9.0
rc = { yaw = 1500 }
[[steps]]
t_s = 10.0
command = "mode"
value = "RATE"
[[steps]]
t_s = 10.5
rc = { roll = 1560, throttle = 1400 }
[[steps]]
t_s = 11.0
rc = { roll = 1440 }
[[steps]]
t_s = 11.5
rc = { roll = 1500, pitch = 1550 }
[[steps]]
t_s = 12.0
rc = { pitch = 1500 }
[[steps]]
t_s = 12.5
command = "mode"
value = "ATTITUDE"
[[steps]]
t_s = 13.0
rc = { roll = 1620, throttle = 1450 }
[[steps]]
t_s = 13.6
rc = { roll = 1500, pitch = 1400 }
"""

#: parameter changes mid-flight (sim time s, name, value): the laws' settings follow each set
PARAM_SETS = ((6.5, "ALT_RATE_M_S", 0.9), (7.5, "RATE_RLL_P", 130.0), (8.5, "ATT_MAX_DEG", 20.0),
              (9.0, "ALT_HOVER_LEARN", 0), (9.6, "ALT_HOVER_LEARN", 1), (13.3, "HDG_HOLD", 0))


def _fly(tmp_path, compile_hook, monkeypatch, params=()):
    path = tmp_path / "fw-laws.toml"
    path.write_text(SCENARIO)
    monkeypatch.setattr(runner, "firmware_compiler", lambda: compile_hook)
    sim = runner.Simulation(load_vehicle(), seed=7, scenario=load_scenario(path))
    fw = sim.firmware
    for name, value in params:
        assert fw.params.set(name, value).name == "OK"
    rows = []
    sets = list(PARAM_SETS)
    while sim.time_s < 14.5:
        while sets and sim.time_s >= sets[0][0]:
            _, name, value = sets.pop(0)
            assert fw.params.set(name, value).name == "OK"
        sim.step_frame()
        att = fw.attitude_topic.latest
        imu = fw.imu_topic.latest
        rows.append(np.concatenate([
            [*imu.gyro_rad_s, *imu.accel_m_s2, *imu.accel_filtered_m_s2, *imu.gyro_raw, *imu.accel_raw]
            if imu else [0.0] * 15,
            sim.plant.x, sim.hal.pwm.pulses_us, fw.control.motors_us, fw.control.axis_cmd,
            [fw.control.in_flight, fw.control.throttle_us, fw.hover.value_us],
            [v for name in fw.control.pid for v in (fw.control.pid[name].integrated_error,
                                                    fw.control.pid[name].last_measurement,
                                                    fw.control.pid[name].previous_time_us)],
            fw.estimator._filter.R, fw.estimator._filter.omega_i,
            att.q_ned_frd if att else [0.0] * 4, att.euler_rad if att else [0.0] * 3]))
    return np.array(rows), sim


def test_compiled_laws_fly_the_reference_flight_bit_for_bit(tmp_path, monkeypatch):
    fast, sim_fast = _fly(tmp_path, njit_law, monkeypatch)
    ref, sim_ref = _fly(tmp_path, None, monkeypatch)
    assert type(sim_fast.firmware.estimator._filter).__name__ == "DcmLaw"
    assert type(sim_ref.firmware.estimator._filter).__name__ == "DcmEstimator"
    assert sim_fast.firmware.imu._law is not None and sim_ref.firmware.imu._law is None
    assert sim_fast.plant.x[2] < -0.5                       # it flew (NED down < 0)
    assert sim_fast.firmware.commander.mode.name == "ATTITUDE" and sim_fast.firmware.commander.armed
    assert np.ptp(fast[:, 15 + 3:15 + 6]) > 0.01                       # and moved
    assert fast.shape == ref.shape
    bad = np.argwhere(fast.view(np.int64) != ref.view(np.int64))     # bits: -0.0 is not 0.0
    assert bad.size == 0, f"first difference at frame {bad[0][0]}, column {bad[0][1]}"


def test_compiled_laws_fly_aeroquads_timed_heading_capture_bit_for_bit(tmp_path, monkeypatch):
    """HDG_CAPTURE_MS > 0: the throttle and heading hold in Python, the cascade in the law."""
    params = (("HDG_CAPTURE_MS", 500.0), ("PID_STALE_DT", 1))
    fast, _ = _fly(tmp_path, njit_law, monkeypatch, params)
    ref, _ = _fly(tmp_path, None, monkeypatch, params)
    assert fast.shape == ref.shape
    bad = np.argwhere(fast.view(np.int64) != ref.view(np.int64))
    assert bad.size == 0, f"first difference at frame {bad[0][0]}, column {bad[0][1]}"


def test_the_firmware_flies_its_laws_compiled_only_where_the_plant_runs_compiled(monkeypatch):
    monkeypatch.setattr(jit, "_selected", False)          # FCSIM_JIT=0, or a cold cache's real-time start
    assert firmware_jit.firmware_compiler() is None
    fw = runner.Simulation(load_vehicle()).firmware
    assert fw.compile is None and fw.control._law is None and fw.imu._law is None
    assert type(fw.estimator._filter).__name__ == "DcmEstimator"
    monkeypatch.setattr(jit, "_selected", True)
    assert firmware_jit.firmware_compiler() is njit_law
    sim = runner.Simulation(load_vehicle())
    sim.reboot()                                          # a reboot keeps the builder's choice
    assert sim.firmware.compile is njit_law and sim.firmware.control._law is not None


def test_the_warm_marker_and_the_stale_stamp_cover_the_firmware_laws():
    laws = {f"{m.rsplit('.', 1)[1]}.py" for m, _ in firmware_jit.LAWS}
    assert laws <= {f.name for f in jit.FIRMWARE_LAW_DIR.glob("*.py")}
    assert cache_key()["firmware_laws_sha256"] == jit.sources_hash(jit.FIRMWARE_LAW_DIR)
    assert firmware_jit.LAW_DIRS == (jit.FIRMWARE_LAW_DIR,)
