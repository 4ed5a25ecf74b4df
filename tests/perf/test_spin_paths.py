"""The per-pass shortcuts of the frame burst's firmware passes give what the long way gives.

* ``SimI2cBus.read`` serves a chip's cached burst from the chip's own slice table
  (``BurstReadChip.burst_slices``) instead of calling ``read_registers``: the same bytes, the
  same data-ready clearing, the same counters, for every kind of read a driver can make.
* The frame burst skips a later pass's ``SimFaults.update`` while ``quiet_version`` holds and
  notes the instant instead: the fault state afterwards is the one the updates leave.
"""
from __future__ import annotations

import numpy as np
import pytest

from fcsim.fault_params import SIM_PARAMS
from fcsim.faults import SimFaults
from fcsim.sensors.adxl345 import REG_INT_SOURCE, Adxl345Chip
from fcsim.sensors.i2c_bus import SimI2cBus
from fcsim.sensors.itg3200 import REG_INT_STATUS, Itg3200Chip
from firmware_model.params import ParamRegistry


class _ThroughAdxl(Adxl345Chip):
    """The same chip with ``read_registers`` replaced: the bus calls it for every read."""

    def read_registers(self, register, count):
        return super().read_registers(register, count)


class _ThroughItg(Itg3200Chip):
    def read_registers(self, register, count):
        return super().read_registers(register, count)


def _bus(accel_cls, gyro_cls):
    bus = SimI2cBus()
    a, g = accel_cls(np.random.default_rng(3), 0.05), gyro_cls(np.random.default_rng(4), 0.003)
    for chip, setup in ((a, ((0x2D, 0x08), (0x31, 0x09), (0x2C, 0x0B))), (g, ((0x3E, 0x01), (0x16, 0x1D)))):
        bus.attach(chip)
        for reg, val in setup:
            assert bus.write(chip.address, reg, bytes([val]))
    return bus, a, g


def _state(bus, a, g):
    return (bus.transactions, bus.nacks, bytes(a.register_file), bytes(g.register_file),
            tuple((s.transactions, s.nacks) for s in (bus.stats(a.address), bus.stats(g.address),
                                                       bus.stats(0x1E))))


def test_the_bus_serves_cached_bursts_as_the_chip_would():
    fast, fa, fg = _bus(Adxl345Chip, Itg3200Chip)
    slow, sa, sg = _bus(_ThroughAdxl, _ThroughItg)
    assert fast._readers[fa.address][2] is fa._fast        # the slice path is taken on one bus
    assert slow._readers[sa.address][2] == {}              # and not on the other
    rng = np.random.default_rng(11)
    reads = [(0x53, 0x32, 6), (0x53, REG_INT_SOURCE, 1), (0x53, 0x00, 1), (0x53, 0x32, 0),
             (0x53, 0x300, 2), (0x53, 0x3A, 3), (0x68, 0x1D, 6), (0x68, REG_INT_STATUS, 1),
             (0x68, 0x1B, 8), (0x68, 0x1D, -1), (0x1E, 0x03, 6)]
    t = 0
    for k in range(3000):
        t += int(rng.integers(500, 3000))
        u = [float(v) for v in rng.standard_normal(3) * 4.0]
        for chip in (fa, fg, sa, sg):
            chip.sample(u[0], u[1], u[2], t)
        for _ in range(int(rng.integers(1, 4))):
            addr, reg, count = reads[int(rng.integers(len(reads)))]
            assert fast.read(addr, reg, count) == slow.read(addr, reg, count), (k, addr, reg, count)
        if k == 1500:                    # the readable reference path from here on (cache cleared)
            for chip in (fa, fg, sa, sg):
                chip.cached_reads = False
                chip._fast.clear()
        if k == 2000:                    # a NACK-forced gyro, then released
            fast.set_nack(0x68, True), slow.set_nack(0x68, True)
        if k == 2200:
            fast.set_nack(0x68, False), slow.set_nack(0x68, False)
        assert _state(fast, fa, fg) == _state(slow, sa, sg), k
    assert fast.nacks > 100 and fast.stats(0x68).nacks > 50
    assert fa._fast == {} and fast._readers[fa.address][2] is fa._fast


def _faults():
    params = ParamRegistry(SIM_PARAMS)
    return params, SimFaults(params, np.random.default_rng(5))


def _fault_state(f: SimFaults) -> tuple:
    return (f._last_update_us, f._version, f.plant_epoch, f.nack_epoch, f._wind_out,
            f._link_until_us, f._gust.gust_ned_m_s, f.link_open())


@pytest.mark.parametrize("setting", [None, ("SIM_WIND_TURB", 1.5), ("SIM_GCS_FAIL_S", 0.004),
                                     ("SIM_ENGINE_FAIL", 1)])
def test_a_skipped_fault_update_leaves_the_state_the_update_leaves(setting):
    """Pass instants of 2.5 ms frames; each frame's first update is done, the later ones are
    skipped while ``quiet_version`` equals the registry's version (as the frame burst does)."""
    (p1, f1), (p2, f2) = _faults(), _faults()
    t = 0
    skipped = 0
    for frame in range(40):
        if frame == 10 and setting is not None:
            for p in (p1, p2):
                p.set(*setting)
        f1.update(t), f2.update(t)
        quiet, noted = f2.quiet_version(), None
        for _ in range(4):
            t += 500
            f1.update(t)
            if quiet is not None and p2.version == quiet:
                noted = t
                skipped += 1
            else:
                f2.update(t)
                quiet = noted = None
        if noted is not None:
            f2.note_update(noted)
        t += 500
        assert _fault_state(f1) == _fault_state(f2), frame
    if setting is None or setting[0] == "SIM_ENGINE_FAIL":
        assert skipped == 4 * 40                        # nothing to do: every later update skipped
    elif setting[0] == "SIM_WIND_TURB":
        assert skipped == 4 * 10 and f2._gust.gust_ned_m_s != (0.0, 0.0, 0.0)
    else:
        # the outage set at frame 10 blocks the skip until the update that ends it
        assert 4 * 10 < skipped < 4 * 40 and f2.link_open()
