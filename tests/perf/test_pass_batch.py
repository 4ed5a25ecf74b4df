"""The bus engine's batched passes fly bit for bit what the firmware's own per-pass reads fly.

On a burst frame whose conditions allow it, the sim's I2C bus serves the firmware's periodic IMU
bursts for every pass of the frame (``SimI2cBus.serve_periodic``) and the firmware's one ``spin``
sums them (``OversampledAxes.add_samples``), instead of a ``spin`` -> driver -> ``SimI2cBus.read``
at each pass.  Three paths fly the same seeded flight: the engine (the default), the frame burst
with the engine switched off (``burst.engine = False``: the burst's per-pass loop calling
``spin``), and the per-pass reference loop (``sim.burst = None``).  After every frame the plant
state, the clock, every chip's register bytes, the bus counters (total and per address), the
drivers' sums, counts and health, the IMU sample published, PWM and the attitude are compared
exactly -- through NACK windows of either chip, an IMU fault, calibrations started mid-run, a
reboot, and 1, 3, 5 passes at 100 and 400 Hz.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fcsim.burst.frame import compiled
from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.plant import layout as L
from fcsim.runner import Simulation
from firmware_model.params import SetResult
from fcsim.scenario import Scenario, Step, load_scenario
from tests.perf.test_frame_burst import HOVER_STEPS

pytestmark = pytest.mark.skipif(not compiled(), reason="the burst runs only with compiled kernels")

PATHS = ("engine", "burst", "reference")
NAMES = ("plant x", "plant time", "clock", "accel regs", "gyro regs", "mag regs", "bus totals",
         "bus per address", "gyro driver", "accel driver", "imu sample", "pwm", "attitude",
         "mag chip", "fault update time")


def _driver(d) -> tuple:
    return (tuple(d._sum), d._count, d.healthy, d.consecutive_failures, d.total_failures)


def _state(sim) -> tuple:
    b, bus, fw = sim.hal.board, sim.hal.i2c, sim.firmware
    att, imu = fw.attitude_topic.latest, fw.imu_topic.latest
    return (sim.plant.x.tobytes(), sim.plant.time_us, sim.clock.now_us(),
            bytes(b.accel.register_file), bytes(b.gyro.register_file), bytes(b.mag.register_file),
            (bus.transactions, bus.nacks),
            tuple((a, bus.stats(a).transactions, bus.stats(a).nacks) for a in (0x53, 0x68, 0x1E)),
            _driver(fw.imu.gyro), _driver(fw.imu.accel),
            None if imu is None else dataclasses.astuple(imu),
            tuple(sim.hal.pwm.pulses_us), None if att is None else dataclasses.astuple(att),
            (b.mag.measurements, b.mag._t_us), sim.faults._last_update_us)


def _sim(path: str, scenario: Scenario, loop_rate_hz: int, spins: int, seed: int) -> Simulation:
    sim = Simulation(load_vehicle(), seed=seed, scenario=scenario, loop_rate_hz=loop_rate_hz,
                     spins_per_frame=spins, extra_params=SIM_PARAMS)
    if path == "reference":
        sim.burst = None
    elif path == "burst":
        sim.burst.engine = False
    return sim


def _fly(path, scenario, frames, loop_rate_hz=100, spins=5, seed=7, actions=None, watch=None):
    """``frames`` frames on ``path``: ``actions[k](sim)`` before frame k, ``watch(sim, k)`` after it;
    returns the simulation and every frame's :func:`_state`."""
    sim = _sim(path, scenario, loop_rate_hz, spins, seed)
    rows = []
    for k in range(frames):
        if actions and k in actions:
            actions[k](sim)
        sim.step_frame()
        rows.append(_state(sim))
        if watch is not None:
            watch(sim, k)
    return sim, rows


def _same(rows_by_path):
    ref = rows_by_path["reference"]
    for path, rows in rows_by_path.items():
        assert len(rows) == len(ref)
        for k, (a, b) in enumerate(zip(rows, ref)):
            if a != b:
                bad = [n for n, u, v in zip(NAMES, a, b) if u != v]
                pytest.fail(f"{path} vs reference, frame {k}: {', '.join(bad)} differ")


def _faults(base: Scenario) -> Scenario:
    """After the take-off: an IMU noise fault (per-pass frames), NACK windows of the accel, the
    gyro and both (the commander's dead-sensor failsafe lands the vehicle after the first)."""
    faults = [(4.6, (("SIM_ACC_RND", 0.3),)), (4.7, (("SIM_ACC_RND", 0.0),)),
              (4.8, (("SIM_I2C_NACK", 1),)), (4.85, (("SIM_I2C_NACK", 0),)),
              (4.9, (("SIM_I2C_NACK", 2),)), (5.0, (("SIM_I2C_NACK", 0),)),
              (5.2, (("SIM_I2C_NACK", 3),)), (5.25, (("SIM_I2C_NACK", 0),))]
    steps = list(base.steps) + [Step(int(round(t * 1e6)), fault=f) for t, f in faults]
    steps.sort(key=lambda s: s.t_us)
    return Scenario("pass-batch-faults", base.duration_s, tuple(steps))


@pytest.mark.parametrize("loop_rate_hz,spins", [(100, 5), (400, 5), (100, 1), (100, 3), (400, 3)])
def test_engine_flight_with_nack_and_imu_faults_equals_the_per_pass_reads(loop_rate_hz, spins):
    frames = 540 * loop_rate_hz // 100                      # 5.4 s: calibration, take-off, faults
    scenario = _faults(load_scenario(HOVER_STEPS))
    out = {p: _fly(p, scenario, frames, loop_rate_hz, spins) for p in PATHS}
    _same({p: rows for p, (_, rows) in out.items()})
    sim = out["engine"][0]
    b = sim.burst
    # the engine served most frames after the start-up gyro calibration, the NACK windows among
    # them (served as NACKs), and stood aside for the IMU fault and the calibration
    assert b.frames_engine > 0.5 * frames
    # the IMU fault window (0.1 s; noise-block refills are extended before the frame instead)
    assert b.frames_per_pass >= frames // 54
    assert b.frames_burst - b.frames_engine > 0.1 * frames  # calibration frames: burst, passes read
    assert sim.hal.i2c.stats(0x53).nacks >= 8 * spins and sim.hal.i2c.stats(0x68).nacks >= 13 * spins
    assert max(-np.frombuffer(r[0])[L.X_PD] for r in out["engine"][1]) > 0.8   # it took off
    assert out["burst"][0].burst.frames_engine == 0


def test_calibrations_started_mid_run_and_a_reboot_equal_the_per_pass_reads():
    """Gyro + accel calibration asked at rest (the passes read raw samples: the engine stands
    aside until both finish), an accel NACK during it, then a reboot: the new firmware's drivers
    register their bursts again, replacing the old ones; a gyro NACK during its calibration, an
    accel NACK on engine frames after it."""
    def nack(v):
        def act(sim):
            assert sim.params.set("SIM_I2C_NACK", v) is SetResult.OK
        return act

    actions = {250: lambda sim: sim.firmware.imu.start_calibration(gyro=True, accel=True),
               262: nack(1), 270: nack(0), 450: lambda sim: sim.reboot(), 470: nack(2), 480: nack(0),
               672: nack(1), 676: nack(0)}
    out = {p: _fly(p, Scenario.empty(7.2), 720, seed=11, actions=actions) for p in PATHS}
    _same({p: rows for p, (_, rows) in out.items()})
    sim = out["engine"][0]
    assert sim.reboots == 1
    assert not sim.firmware.imu.calibrating and sim.firmware.imu.gyro_calibrated
    assert len(sim.hal.i2c.periodic_reads()) == 2           # the rebooted firmware's two bursts
    b = sim.burst
    assert b.frames_engine > 200 and b.frames_burst - b.frames_engine > 300
    assert sim.hal.i2c.stats(0x53).nacks == 12 * 5 and sim.hal.i2c.stats(0x68).nacks == 10 * 5
    # the accel calibration stored its bias through the parameters on every path alike
    assert sim.params.get("ACC_BIAS_Z") != 0.0


def _set(name, value):
    def act(sim):
        assert sim.params.set(name, value) is SetResult.OK
    return act


def _hook(sim):
    sim.physics_hooks.append(lambda s: None)


def _unhook(sim):
    sim.physics_hooks.clear()


def _shadow(obj_of, name):
    """An instance attribute calling the method it shadows (the flight is unchanged)."""
    def act(sim):
        obj = obj_of(sim)
        setattr(obj, name, getattr(obj, name))
    return act


def _unshadow(obj_of, name):
    return lambda sim: delattr(obj_of(sim), name)


def _reference_board(on):
    def act(sim):
        sim.hal.board.reference = on
    return act


def _nack_on_the_bus(on):
    def act(sim):
        sim.hal.i2c.set_nack(0x68, on)
    return act


def _engine(on):
    def act(sim):
        if sim.burst is not None:
            sim.burst.engine = on
    return act


#: frame -> (what is done before it, whether that frame may keep the last engine frame's stamp)
_STAMP_BREAKERS = {
    300: (_set("SIM_BATT_VOLTAGE", 12.5), False),        # the registry moved (still quiet)
    303: (_hook, False), 305: (_unhook, False),
    310: (_shadow(lambda s: s.plant, "advance"), False), 312: (_unshadow(lambda s: s.plant, "advance"), False),
    320: (_shadow(lambda s: s.hal.board.gyro, "sample"), False),
    322: (_unshadow(lambda s: s.hal.board.gyro, "sample"), False),
    330: (_reference_board(True), False), 332: (_reference_board(False), False),
    340: (_nack_on_the_bus(True), False), 343: (_nack_on_the_bus(False), False),
    350: (_engine(False), False), 352: (_engine(True), False),
    360: (lambda s: s.hal.board.accel.write_registers(0x2C, b"\x0b"), False),   # a register write
    370: (lambda s: setattr(s.hal.board.gyro, "noise_rad_s", s.hal.board.gyro.noise_rad_s * 1.5), False),
    # the gyro's burst without a word format: its driver is handed the bytes alone and unpacks
    # them (the stamp may stay: the format is read every frame)
    380: (lambda s: setattr(s.hal.i2c.periodic_reads()[0], "words", None), True),
    430: (lambda s: s.firmware.imu.start_calibration(gyro=True, accel=False), False),
    470: (lambda s: s.reboot(), False),
}


def test_the_engine_frames_stamp_is_kept_only_while_nothing_it_covers_moved():
    """After an engine frame the next frames check its stamp instead of asking ``applies``.  Each
    input of that verdict is moved once after a run of stamped frames (a parameter set, a hook, a
    method shadowed on the plant and on a chip, the board's reference mode, a NACK set on the bus
    itself, the engine switched off, a chip register write, a new noise sigma, a calibration, a
    reboot): that frame must ask ``applies`` again, and every frame must equal the per-pass
    reference exactly."""
    actions = {k: a for k, (a, _) in _STAMP_BREAKERS.items()}
    rows, asked = {}, {}
    for path in PATHS:
        sim = _sim(path, Scenario.empty(5.2), 100, 5, 13)
        seen = set()
        if sim.burst is not None:
            applies = sim.burst.applies

            def spy(s, _applies=applies, _seen=seen):
                _seen.add(s.frames)
                return _applies(s)
            sim.burst.applies = spy
        out = []
        for k in range(520):
            if k in actions:
                actions[k](sim)
            sim.step_frame()
            out.append(_state(sim))
        rows[path], asked[path] = out, seen
        if path == "engine":
            assert sim.reboots == 1 and sim.burst.frames_engine > 150
    _same(rows)
    seen = asked["engine"]
    for k, (_, may_keep) in _STAMP_BREAKERS.items():
        assert may_keep or k in seen, f"frame {k} kept the stamp after its input moved"
    # between the breakers, engine frames follow each other on the stamp alone
    stamped = [k for k in range(250, 300) if k not in seen]
    assert len(stamped) > 40
