"""The fused fast loop (firmware_model/fast_loop.py) flies what the imu, estimator and control
rows fly one by one, bit for bit.

Each flight runs twice in one process, ``Firmware.fuse_fast_loop`` True (the scheduler runs
the rows as fused runs where they are due together) and False (the rows one by one), with a
ground station on a loopback link; every frame's plant state, PWM, the IMU/DCM/control law
buffers, the drivers' rates, the published ImuSample and AttitudeEstimate, the setpoint, hover
value, motors, the rows' run counts and the MAVLink bytes sent must be equal to the last bit.
The flights cover 100 and 400 Hz, 1/3/5 passes, the boot calibration and one mid-flight,
AUTO_TAKEOFF / AUTO_LOITER, ALT_HOLD, ATTITUDE and RATE with mode changes, parameter sets
mid-flight (the estimator's and the control's), an IMU NACK fault, EST_USE_MAG on and off,
SCHED_AQ_ORDER 1, a disarm and a reboot.
"""
from __future__ import annotations

import hashlib

import numpy as np
import pytest

from fcsim.config import load_vehicle
from fcsim.plant import jit
from fcsim.scenario import load_scenario
from fcsim.sitl_app import SitlApp, SitlOptions
from firmware_model.fast_loop import FastLoop
from firmware_model.firmware import Firmware
from gcs_bridge.transport import LoopbackTransport

pytestmark = pytest.mark.skipif(not jit._enabled(), reason="FCSIM_JIT=0: no compiled laws to fuse")

SCENARIO = """
schema = "fcsim.scenario/1"
name = "chain11"
duration_s = 30.0
[[steps]]
t_s = 2.3
command = "arm"
[[steps]]
t_s = 2.4
command = "takeoff"
value = 1.0
[[steps]]
t_s = 3.6
rc = { aux1 = 2000, throttle = 1500 }
[[steps]]
t_s = 3.7
command = "mode"
value = "ALT_HOLD"
[[steps]]
t_s = 4.0
rc = { roll = 1650, yaw = 1600 }
[[steps]]
t_s = 4.3
rc = { roll = 1500, yaw = 1500, throttle = 1600 }
[[steps]]
t_s = 4.6
fault = { SIM_I2C_NACK = 2 }
[[steps]]
t_s = 4.61
fault = { SIM_I2C_NACK = 0 }
[[steps]]
t_s = 4.9
command = "mode"
value = "ATTITUDE"
[[steps]]
t_s = 5.2
command = "mode"
value = "RATE"
[[steps]]
t_s = 5.3
rc = { pitch = 1540 }
[[steps]]
t_s = 5.5
rc = { pitch = 1500 }
[[steps]]
t_s = 5.6
command = "mode"
value = "ALT_HOLD"
[[steps]]
t_s = 6.4
rc = { throttle = 1000 }
[[steps]]
t_s = 6.5
command = "disarm"
"""

#: (sim s, parameter, value) set mid-flight through the parameter registry
PARAM_SETS = ((3.9, "EST_KP_RP", 0.25), (4.2, "RATE_RLL_P", 120.0), (4.45, "EST_USE_MAG", 0),
              (5.0, "EST_USE_MAG", 1), (5.8, "ALT_RATE_M_S", 0.8))
#: a calibration mid-flight (the gesture's / MAV_CMD_PREFLIGHT_CALIBRATION's start) and a reboot
CALIBRATE_S, REBOOT_S = 6.2, 6.7


def _row(sim) -> list:
    fw = sim.firmware
    c, sp, imu, est = fw.control, fw.setpoint, fw.imu, fw.estimator
    s, att = fw.imu_topic.latest, fw.attitude_topic.latest
    st = [fw.scheduler.stats(n).runs for n in ("imu", "estimator", "control")]
    return [np.asarray(sim.plant.x).tobytes(), tuple(sim.hal.pwm.pulses_us), imu._b.tobytes(),
            est._filter._b.tobytes(), c._b.tobytes(), imu.gyro.rate_rad_s, imu.accel.accel_m_s2,
            repr(s), repr(att), fw.imu_topic.seq, fw.imu_topic.timestamp_us, fw.attitude_topic.seq,
            fw.attitude_topic.timestamp_us, est._last_us, est._last_imu_seq,
            tuple(repr(getattr(sp, n)) for n in type(sp).__slots__), repr(fw.hover.value_us),
            repr(c.hover_us), repr(c.heading_override_rad), tuple(c.motors_us), st,
            fw.commander.mode.name, fw.commander.armed, fw.params.version]


def _fly(monkeypatch, tmp_path, fuse: bool, rate: int, passes: int, params: dict, until_s: float):
    path = tmp_path / "chain11.toml"
    path.write_text(SCENARIO)
    monkeypatch.setattr(Firmware, "fuse_fast_loop", fuse)
    fused = [0, 0]                           # fused runs, of which the shortcut
    for name in ("imu_estimator", "imu_estimator_control", "_publish"):
        orig = getattr(FastLoop, name)

        def counted(self, *a, orig=orig, k=int(name == "_publish")):
            fused[k] += 1
            return orig(self, *a)
        monkeypatch.setattr(FastLoop, name, counted)
    rows, modes, reboots = fly_script(monkeypatch, path, 7, rate, passes, params, until_s, PARAM_SETS)
    return rows, fused, modes, reboots


def fly_script(monkeypatch, path, seed: int, rate: int, passes: int, params: dict, until_s: float,
               sets) -> tuple[list, set, int]:
    """The scripted flight of ``path`` with a ground station on a loopback link: the parameter
    ``sets`` ``(time_s, name, value)`` when due, a gyro calibration at CALIBRATE_S, a reboot at
    REBOOT_S; returns every frame's :func:`_row` with a digest of the bytes sent, the modes
    flown and the reboots (the monkeypatches are undone at the end)."""
    vehicle_end, gcs_end = LoopbackTransport.pair()
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end], seed=seed,
                              scenario=load_scenario(path), spins_per_frame=passes,
                              loop_rate_hz=rate, params=dict(params)))
    rows, modes = [], set()
    sets = sorted(sets)
    calibrated = rebooted = False
    try:
        sim = app.sim
        while sim.time_s < until_s:
            fw = sim.firmware
            while sets and sim.time_s >= sets[0][0]:
                _, name, value = sets.pop(0)
                assert fw.params.set(name, value).name == "OK"
            if not calibrated and sim.time_s >= CALIBRATE_S:
                fw.imu.start_calibration(gyro=True, accel=False)
                calibrated = True
            if not rebooted and sim.time_s >= REBOOT_S:
                sim.reboot()
                rebooted = True
            sim.step_frame()
            digest = hashlib.sha256()
            for chunk in gcs_end.poll():
                digest.update(chunk)
            rows.append((_row(sim), digest.hexdigest()))
            modes.add(sim.firmware.commander.mode.name)
        reboots = sim.reboots
    finally:
        app.close()
        monkeypatch.undo()
    return rows, modes, reboots


def _same(a, b) -> None:
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(a, b)):
        if x != y:
            col = next(i for i, (u, v) in enumerate(zip(x[0], y[0])) if u != v) if x[0] != y[0] else "bytes"
            raise AssertionError(f"first difference at frame {k}, column {col}")


@pytest.mark.parametrize("rate, passes, params", [
    (400, 5, {}),
    (100, 5, {}),
    (400, 1, {"SCHED_AQ_ORDER": 1}),
    (100, 3, {"SCHED_AQ_ORDER": 1, "EST_USE_MAG": 0}),
    (400, 3, {"HDG_FUSION": 1}),
], ids=["400hz-5", "100hz-5", "400hz-1-aq-order", "100hz-3-aq-order-nomag", "400hz-3-hdg-fusion"])
def test_the_fused_fast_loop_flies_the_rows_bit_for_bit(monkeypatch, tmp_path, rate, passes, params):
    fused, n_fused, modes, reboots = _fly(monkeypatch, tmp_path, True, rate, passes, params, 7.2)
    rows, n_rows, _, _ = _fly(monkeypatch, tmp_path, False, rate, passes, params, 7.2)
    assert n_rows == [0, 0]
    assert n_fused[0] == len(fused) and n_fused[1] > 0.4 * len(fused)   # every frame; the shortcut out of calibrations
    assert {"AUTO_TAKEOFF", "ALT_HOLD", "ATTITUDE", "RATE"} <= modes and reboots == 1
    _same(fused, rows)
