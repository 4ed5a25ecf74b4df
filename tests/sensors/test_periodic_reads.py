"""The bus engine's periodic bursts (``SimI2cBus.register_periodic`` / ``serve_periodic``) and the
drivers' ``add_samples``: the same counters, NACKs, data-ready clears and sums as one
``SimI2cBus.read`` + ``measure`` per pass."""
import struct

import numpy as np
import pytest

from fcsim.sensors.adxl345 import DATA_READY_BIT, REG_DATAX0, REG_INT_SOURCE
from fcsim.sensors.i2c_bus import SimI2cBus
from fcsim.sensors.itg3200 import RAW_DATA_RDY_BIT, REG_INT_STATUS
from firmware_model.drivers.adxl345 import Adxl345
from firmware_model.drivers.itg3200 import Itg3200
from firmware_model.hal import PeriodicI2c, PeriodicRead


def _driver_state(d) -> tuple:
    return (tuple(d._sum), d._count, d.healthy, d.consecutive_failures, d.total_failures)


def test_the_sim_bus_offers_the_periodic_capability_and_a_second_registration_replaces_the_first():
    bus = SimI2cBus()
    assert isinstance(bus, PeriodicI2c)
    a = bus.register_periodic(0x53, 0x32, 6)
    g = bus.register_periodic(0x68, 0x1D, 6)
    assert isinstance(a, PeriodicRead) and a.active and a.take() == []
    v = bus.periodic_version
    a2 = bus.register_periodic(0x53, 0x32, 6)              # a rebooted firmware's driver
    assert bus.periodic_version == v + 1
    assert bus.periodic_reads() == (g, a2)


def test_periodic_slice_says_nack_slice_or_passes_must_read(quiet_board):
    bus, board = quiet_board
    h = bus.register_periodic(0x53, REG_DATAX0, 6)
    assert bus.periodic_slice(h) is False                   # never read: not a cached slice yet
    bus.read(0x53, REG_DATAX0, 6)
    regs, status, mask, clears = bus.periodic_slice(h)
    assert regs is board.accel._regs and status == REG_INT_SOURCE and clears
    assert mask & DATA_READY_BIT == 0
    v = bus.readers_version
    bus.set_nack(0x53, True)
    assert bus.readers_version == v + 1 and bus.periodic_slice(h) is None
    assert bus.periodic_slice(bus.register_periodic(0x40, 0x00, 6)) is None   # nobody there


def test_serving_n_passes_counts_and_clears_as_n_reads(quiet_board):
    """Two buses with the same board state: one read per pass against one serve of n passes."""
    out = []
    for engine in (False, True):
        bus, board = quiet_board if not engine else _fresh_board()
        board.accel._regs[REG_DATAX0:REG_DATAX0 + 6] = bytes(range(1, 7))
        bus.read(0x53, REG_DATAX0, 6)                       # the burst is a cached slice now
        board.accel._regs[REG_INT_SOURCE] |= DATA_READY_BIT
        h = bus.register_periodic(0x53, REG_DATAX0, 6)
        if engine:
            data = bytes(board.accel._regs[REG_DATAX0:REG_DATAX0 + 6]) * 4
            bus.serve_periodic(h, data, 4, bus.periodic_slice(h))
            got = h.take()
            assert len(got) == 1 and h.take() == []
            got = [got[0][i:i + 6] for i in range(0, 24, 6)]
        else:
            got = [bus.read(0x53, REG_DATAX0, 6) for _ in range(4)]
        out.append((got, bus.transactions, bus.nacks, bus.stats(0x53).transactions,
                    bytes(board.accel._regs)))
        bus.set_nack(0x53, True)
        if engine:
            bus.serve_periodic(h, b"\0" * 18, 3, bus.periodic_slice(h))
            got = h.take()
        else:
            got = [bus.read(0x53, REG_DATAX0, 6) for _ in range(3)]
        out.append((got, bus.transactions, bus.nacks, bus.stats(0x53).nacks))
    assert out[0] == out[2] and out[1] == out[3]
    assert out[1][0] == [None] * 3 and out[0][4][REG_INT_SOURCE] & DATA_READY_BIT == 0


def _fresh_board():
    from fcsim.sensors.imu_board import SparkfunImuBoard
    from tests.sensors.conftest import vehicle_with_noise
    bus = SimI2cBus()
    return bus, SparkfunImuBoard(bus, vehicle_with_noise(), np.random.default_rng(7))


class _ScriptedBus:
    """Answers each read with the next scripted result (bytes or None for a NACK)."""

    def __init__(self, script):
        self._script = list(script)

    def read(self, address, register, count):
        return self._script.pop(0)

    def write(self, address, register, data):
        return True


def test_add_samples_equals_one_measure_per_pass_with_nacks_and_short_bursts():
    rng = np.random.default_rng(3)
    for cls, fmt in ((Itg3200, ">hhh"), (Adxl345, "<hhh")):
        for script in ([struct.pack(fmt, *rng.integers(-32768, 32768, 3)) for _ in range(5)],
                       [struct.pack(fmt, -1, 2, -3), None, None, struct.pack(fmt, 7, -8, 9)],
                       [None] * 12, [b"\x01\x02\x03", struct.pack(fmt, 4, 5, 6)],
                       [b"\x01\x02\x03", b"\x04\x05\x06"], []):
            ref = cls(_ScriptedBus(script))
            for _ in script:
                ref.measure()
            batched = cls(_ScriptedBus([]))
            batched.add_samples(script)
            assert _driver_state(batched) == _driver_state(ref), (cls.__name__, script)
            # consecutive good bursts handed over as one chunk, as the engine does
            chunked, run = [], b""
            for d in script:
                if d is not None and len(d) == 6:
                    run += d
                    continue
                chunked += [run] if run else []
                chunked.append(d)
                run = b""
            chunked += [run] if run else []
            batched = cls(_ScriptedBus([]))
            batched.add_samples(chunked)
            assert _driver_state(batched) == _driver_state(ref), (cls.__name__, chunked)
            assert ref.sample_count == sum(1 for d in script if d is not None and len(d) == 6)


def test_a_driver_registers_a_delivering_burst_and_delivery_equals_take_and_add_samples():
    """The driver hands the bus its ``add_passes`` and its word format; the engine's delivered
    result (bytes, or bytes with the words' totals, or NACKs) leaves the driver as ``take`` +
    ``add_samples`` of the same result does, and marks it served."""
    rng = np.random.default_rng(5)
    for cls, fmt, address, register in ((Itg3200, ">hhh", 0x68, 0x1D), (Adxl345, "<hhh", 0x53, 0x32)):
        bus = SimI2cBus()
        d = cls(bus)
        h = d.register_periodic()
        assert h is bus.periodic_reads()[0] and (h.address, h.register, h.count) == (address, register, 6)
        assert h.deliver == d.add_passes and h.words == fmt
        for passes in (1, 3, 5):
            words = rng.integers(-32768, 32768, (passes, 3))
            data = b"".join(struct.pack(fmt, *w) for w in words)
            totals = [int(v) for v in words.sum(axis=0)]
            for result, sums in ((data, None), (data, totals), (None, None), (data[:5], None)):
                ref = cls(_ScriptedBus([]))
                ref.add_samples([None] * passes if result is None else [result])
                got = cls(_ScriptedBus([]))
                got.add_passes(result, passes, sums)
                assert _driver_state(got) == _driver_state(ref), (cls.__name__, passes, result, sums)
                assert got.served
        # served through the bus: the delivery replaces the handle's results
        d.served = False
        bus.serve_periodic(h, data, 5, None)                    # nobody there: five NACKs
        assert h.take() == [] and d.served and d.consecutive_failures == 5


def test_the_frame_serve_counts_clears_and_delivers_as_one_serve_per_handle(quiet_board):
    out = []
    for frame in (False, True):
        bus, board = _fresh_board()
        for reg in (0x32, 0x1D):
            bus.read(0x53 if reg == 0x32 else 0x68, reg, 6)    # cached slices now
        board.accel._regs[REG_INT_SOURCE] |= DATA_READY_BIT
        g, a = Itg3200(bus), Adxl345(bus)
        hg, ha = g.register_periodic(), a.register_periodic()
        bus.set_nack(0x68, True)                                # the gyro NACKs: None slice
        dg, da = bytes(range(18)), bytes(range(40, 58))
        if frame:
            plan = bus.periodic_frame_plan((hg, ha), 3)
            w = struct.unpack("<9h", da)                        # the accel's words' totals
            bus.periodic_frame_server(plan)(dg, da, None, [sum(w[j::3]) for j in range(3)])
        else:
            bus.serve_periodic(hg, dg, 3, bus.periodic_slice(hg))
            bus.serve_periodic(ha, da, 3, bus.periodic_slice(ha))
        out.append((bus.transactions, bus.nacks, bus.stats(0x53).transactions, bus.stats(0x68).nacks,
                    bytes(board.accel._regs), _driver_state(g), _driver_state(a)))
    assert out[0] == out[1]
    assert out[1][3] == 3 and out[1][4][REG_INT_SOURCE] & DATA_READY_BIT == 0
    bus, board = _fresh_board()
    assert bus.periodic_frame_plan((bus.register_periodic(0x53, 0x32, 6),), 5) is None   # not read yet


@pytest.mark.parametrize("nack,accel_first", [(False, False), (True, False), (False, True)])
def test_the_bound_frame_server_is_the_frame_serve(quiet_board, nack, accel_first):
    """periodic_frame_server's function (rows bound once) leaves what a serve_periodic per
    handle leaves: the counters, NACKs, both chips' data-ready clears, both drivers' sums and health,
    a handle without a deliver keeping its result -- over two frames (the clear of a bit set
    again between them)."""
    out = []
    for bound in (False, True):
        bus, board = _fresh_board()
        for reg in (0x32, 0x1D):
            bus.read(0x53 if reg == 0x32 else 0x68, reg, 6)    # cached slices now
        g, a = Itg3200(bus), Adxl345(bus)
        hg, ha = g.register_periodic(), a.register_periodic()
        ha.deliver = None                                       # the accel's results wait for take()
        if nack:
            bus.set_nack(0x68, True)
        plan = bus.periodic_frame_plan((ha, hg) if accel_first else (hg, ha), 3)
        serve = bus.periodic_frame_server(plan) if bound else None
        taken = []
        for frame in range(2):
            board.accel._regs[REG_INT_SOURCE] |= DATA_READY_BIT
            board.gyro._regs[REG_INT_STATUS] |= RAW_DATA_RDY_BIT
            dg, da = bytes(range(frame, 18 + frame)), bytes(range(40 + frame, 58 + frame))
            w = struct.unpack(">9h", dg)
            sg = [sum(w[j::3]) for j in range(3)]
            chunks, sums = ((da, dg), (None, sg)) if accel_first else ((dg, da), (sg, None))
            if bound:
                serve(*chunks, *sums)
            else:
                for h, data, total in zip(plan[2], chunks, sums):
                    bus.serve_periodic(h[0], data, 3, bus.periodic_slice(h[0]), total)
            taken.append(ha.take())
        out.append((bus.transactions, bus.nacks, bus.stats(0x53).transactions, bus.stats(0x68).transactions,
                    bus.stats(0x68).nacks, bytes(board.accel._regs), bytes(board.gyro._regs),
                    _driver_state(g), g.served, taken))
    assert out[0] == out[1]
    assert out[1][0] == 2 + 12 and out[1][2] == out[1][3] == 1 + 6 and out[1][9][1] == [bytes(range(41, 59))]
    assert out[1][5][REG_INT_SOURCE] & DATA_READY_BIT == 0
    assert (out[1][4] == 6) == nack       # (the gyro's data read leaves INT_STATUS: no clear)
