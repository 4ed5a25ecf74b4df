"""The stamped frames serve the IMU bursts into the drivers' FIFO accumulators inside the kernel.

A driver that registers its periodic burst with ``SimI2cBus`` adopts the burst's FIFO slots in the
bus's block (``SimPeriodicRead.fifo``, ``fifo_axes``): its body-axis sums and count live there.  On
a stamped frame (``FrameBurst.run``'s fast check) the burst kernel then adds the passes' word totals
and count into those slots and clears the data-ready flags as the last pass's read would, and the
frame counts the bus's transactions itself: no ``serve``, ``deliver``/``add_passes`` or ``spin``.
These tests fly seeded flights on that path, on the engine with the FIFO withdrawn and on the
per-pass reference, and compare the full state of every frame (tests/perf/test_pass_batch.py's
``_state``: plant, clock, register files, bus counters, drivers' sums/count/health, IMU sample,
PWM, attitude); and they check the cases that must not take the FIFO (a NACK, an unhealthy
driver, a replaced ``deliver``, a calibration, a reboot's old handles) do not.
"""
from __future__ import annotations

import copy

import pytest

from fcsim.burst.frame import compiled
from fcsim.scenario import Scenario, load_scenario
from fcsim.sensors.i2c_bus import FIFO_SLOTS, DeviceStats, FrameTally, SimI2cBus
from firmware_model.drivers.itg3200 import Itg3200
from firmware_model.params import SetResult
from tests.perf.test_frame_burst import HOVER_STEPS
from tests.perf.test_pass_batch import PATHS, _faults, _fly, _same, _sim, _state

pytestmark = pytest.mark.skipif(not compiled(), reason="the burst runs only with compiled kernels")


def _count_spins(sim) -> list:
    """Spy on the IMU module's spin (an instance attribute delegating to it): the FIFO frames
    are the stamped frames that do not call it."""
    calls = [0]
    imu = sim.firmware.imu
    spin = imu.spin

    def spy():
        calls[0] += 1
        spin()
    imu.spin = spy
    return calls


def _no_fifo(sim):
    """The drivers keep their FIFO slots but the engine may not add into them (deliver set again)."""
    for h in sim.hal.i2c.periodic_reads():
        h.deliver = h.deliver


@pytest.mark.parametrize("rate,spins", [(100, 5), (400, 5), (100, 3), (400, 1)])
def test_fifo_frames_equal_the_engines_deliveries_and_the_per_pass_reads(rate, spins):
    frames = 540 * rate // 100                  # calibration, take-off, IMU fault, NACK windows
    scenario = _faults(load_scenario(HOVER_STEPS))
    out = {p: _fly(p, scenario, frames, rate, spins) for p in PATHS}
    out["delivered"] = _fly("engine", scenario, frames, rate, spins,
                            actions={0: _no_fifo, 300 * rate // 100: _no_fifo})
    _same({p: rows for p, (_, rows) in out.items()})
    sim = out["engine"][0]
    assert sim.burst._tally.frames > 0.5 * frames       # frames served into the FIFOs
    for h in sim.hal.i2c.periodic_reads():
        assert h.fifo_axes is not None
    assert out["delivered"][0].hal.i2c.periodic_reads()[0].fifo_axes is None


def test_stamped_frames_take_the_fifo_and_call_no_spin():
    sim = _sim("engine", Scenario.empty(4.0), 100, 5, 3)
    calls = None
    for k in range(400):
        if k == 300:
            calls = _count_spins(sim)
            s0 = sim.burst._tally.frames
        sim.step_frame()
    stamped = sim.burst._tally.frames - s0
    assert stamped > 95                         # the calibration is long over: all stamped
    assert 100 - stamped <= calls[0] <= 5 * (100 - stamped)   # only non-stamped frames spin
    g = sim.firmware.imu.gyro
    assert g._acc is g.periodic.fifo and g._sum.obj is sim.hal.i2c.fifo_block
    # without the FIFO the stamped frames deliver and spin again
    _no_fifo(sim)
    calls[0] = 0
    for _ in range(50):
        sim.step_frame()
    assert calls[0] >= 50                       # (a per-pass frame spins at each pass)


def _nack(v):
    def act(sim):
        assert sim.params.set("SIM_I2C_NACK", v) is SetResult.OK
    return act


def _unhealthy(sim):
    sim.firmware.imu.accel.healthy = False      # (a poke: the next good burst heals it)


def _spy_deliver(seen):
    def act(sim):
        h = sim.hal.i2c.periodic_reads()[0]
        f = h.deliver

        def spy(data, passes, sums, _f=f):
            seen.append(sim.frames)
            _f(data, passes, sums)
        h.deliver = spy                         # another receiver: the FIFO is withdrawn
    return act


def test_what_must_not_take_the_fifo_equals_the_reference():
    """A NACK window, an unhealthy driver, a replaced deliver (a reader other than the driver),
    a calibration, reads of the chips by another bus user, a hook and a reboot (the new drivers
    adopt fresh slots) among stamped frames."""
    seen = []
    actions = {260: _nack(1), 265: _nack(0), 280: _unhealthy, 300: _spy_deliver(seen),
               330: lambda s: s.firmware.imu.start_calibration(gyro=True, accel=False),
               420: lambda s: s.hal.i2c.read(0x68, 0x1A, 8),   # another reader: status + data
               421: lambda s: s.hal.i2c.read(0x53, 0x30, 1),   # (clears, counts: the FIFO stays)
               450: lambda s: s.physics_hooks.append(lambda _s: None),
               455: lambda s: s.physics_hooks.clear(), 470: lambda s: s.reboot()}
    out = {p: _fly(p, Scenario.empty(7.0), 700, seed=5, actions=actions) for p in PATHS}
    _same({p: rows for p, (_, rows) in out.items()})
    sim = out["engine"][0]
    assert sim.reboots == 1
    # the spy saw every engine frame of the old firmware after it was set (none went to the FIFO)
    assert len(seen) > 20 and seen == sorted(set(seen))
    hs = sim.hal.i2c.periodic_reads()
    assert [h.fifo_at for h in hs] == [2 * FIFO_SLOTS, 3 * FIFO_SLOTS]   # fresh slots after the reboot
    assert sim.firmware.imu.gyro._acc is hs[0].fifo


def test_a_driver_adopts_the_fifo_with_what_it_summed():
    bus = SimI2cBus()
    d = Itg3200(bus)
    d._acc[0], d._acc[1], d._acc[2], d._acc[3] = 5, -6, 7, 2
    h = d.register_periodic()
    assert h.fifo_axes == d._pair and tuple(h.fifo[4:7]) == d._pair
    assert tuple(d._sum) == (5, -6, 7) and d._count == 2 and d._acc is h.fifo
    d._count = 0
    assert h.fifo[3] == 0
    with pytest.raises(ValueError, match="fifo_axes"):
        h.fifo_axes = (0, 0, 1)
    h.deliver = d.add_passes
    assert h.fifo_axes is None                  # a new deliver withdraws the adoption
    # a full block is followed by a new one; the earlier handles keep theirs
    first = bus.fifo_block
    hs = [bus.register_periodic(0x10, k, 6) for k in range(40)]
    assert bus.fifo_block is not first and hs[30].fifo.obj is first and hs[31].fifo.obj is bus.fifo_block
    assert hs[31].fifo_at == 0 and h.fifo.obj is first


def _counters(sim) -> tuple:
    bus = sim.hal.i2c
    return (bus.transactions, bus.nacks) + tuple((bus.stats(a).transactions, bus.stats(a).nacks)
                                                 for a in (0x53, 0x68, 0x1E))


def test_the_bus_counts_tallied_frames_when_read_and_not_before():
    """Flown without reading a counter in between, then read: the same counters as the per-pass
    reference; a counter set while frames are tallied keeps the frames before the set."""
    sims = {p: _sim(p, Scenario.empty(4.0), 100, 5, 9) for p in ("engine", "reference")}
    for k in range(400):
        for sim in sims.values():
            sim.step_frame()
    e, r = sims["engine"], sims["reference"]
    assert e.burst._tally.frames > 100
    assert e.hal.i2c._lazy[1] < e.burst._tally.frames    # frames not folded in yet
    assert _counters(e) == _counters(r)
    assert e.hal.i2c._lazy[1] == e.burst._tally.frames   # folded once read
    st = e.hal.i2c.stats(0x68)
    for sim in sims.values():
        sim.step_frame()
        sim.hal.i2c.stats(0x68).transactions = 0       # (a set folds what came before it)
        sim.hal.i2c.transactions -= 5
        for _ in range(20):
            sim.step_frame()
    assert _counters(e) == _counters(r) and st == r.hal.i2c.stats(0x68)
    assert repr(st) == repr(r.hal.i2c.stats(0x68)) and st.transactions == 20 * 5   # (a read per pass)


def test_count_frames_folds_per_frame_counts_on_read():
    bus = SimI2cBus()
    t = FrameTally()
    bus.stats(0x10).transactions = 3
    bus.count_frames(t, 7, ((0x10, 2), (0x11, 5)))
    t.frames += 4
    assert bus.stats(0x11).transactions == 20 and bus.transactions == 28
    assert bus.stats(0x10) == DeviceStats(3 + 8, 0)
    t.frames += 1
    bus.count_frames(None)                      # folded, detached: later frames are not the bus's
    t.frames += 10
    assert (bus.transactions, bus.stats(0x10).transactions, bus.stats(0x11).transactions) == (35, 13, 25)
    bus.count_frames(t, 1)                      # a new tally starts from the tally's count now
    t.frames += 2
    assert bus.transactions == 37


@pytest.mark.parametrize("block", [3 * 7, 3 * 7 + 2, 3 * 1024])
def test_a_noise_block_running_out_is_extended_before_the_frame(block):
    """Small noise blocks (one refill every few frames; a size that is no multiple of three, whose
    tail a refill drops) on the burst: the frame extends the block by the next one instead of
    flying its passes one by one, and every frame equals the per-pass reference."""
    def small_blocks(sim):
        for chip in (sim.hal.board.accel, sim.hal.board.gyro):
            chip._noise._block = block

    sims = {p: _sim(p, Scenario.empty(3.0), 100, 5, 21) for p in PATHS}
    rows = {p: [] for p in PATHS}
    for p, sim in sims.items():
        small_blocks(sim)
        for k in range(300):
            sim.step_frame()
            rows[p].append(_state(sim))
    _same(rows)
    b = sims["engine"].burst
    assert b.frames_per_pass == 0               # no refill fell on the per-pass path
    assert b.frames_burst == 300
    assert b._tally.frames > (10 if block < 100 else 100)
    b._release()                                # (the held chips' cursors back in the chips)
    for chip in ("accel", "gyro"):             # the deviates to come are the same too
        g, r = (copy.deepcopy(getattr(sims[p].hal.board, chip)._noise) for p in ("engine", "reference"))
        assert [g.next3() for _ in range(40)] == [r.next3() for _ in range(40)]


def test_reboots_beyond_a_block_keep_the_fifo(monkeypatch):
    """More reboots than a FIFO block has slots for: the drivers after the block filled adopt slots
    of the next block and the stamped frames keep serving into them, equal to the reference."""
    import fcsim.sensors.i2c_bus as bus_mod
    monkeypatch.setattr(bus_mod, "FIFO_HANDLES", 3)   # (the next block: after one and a half boots)
    acts = {k: (lambda s: s.reboot()) for k in (250, 260, 270)}
    out = {p: _fly(p, Scenario.empty(5.6), 560, seed=4, actions=acts) for p in PATHS}
    _same({p: rows for p, (_, rows) in out.items()})
    sim = out["engine"][0]
    hg, ha = sim.hal.i2c.periodic_reads()
    assert sim.reboots == 3 and hg.fifo.obj is ha.fifo.obj is sim.hal.i2c.fifo_block
    calls = _count_spins(sim)
    t0 = sim.burst._tally.frames
    for _ in range(30):
        sim.step_frame()
    assert sim.burst._tally.frames - t0 >= 28 and calls[0] <= 2 * 5
