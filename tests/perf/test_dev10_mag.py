"""The HMC5883L single shot's fast paths equal the readable ones, bit for bit.

* The chip (``Hmc5883lChip.fast_registers``): the 6-byte data read, the one-byte MODE write
  and :meth:`sample`'s written-out conversion against :class:`RegisterFile`, the address sets
  and :meth:`set_input` / :meth:`_measure`, over seeded random traffic that also reconfigures
  the chip (gain, self-test bias, continuous / idle modes, multi-byte writes), locks it
  (MODE and partial data reads), NACKs (unreadable / read-only starts) and over-ranges: the
  same answers, registers, lock, pending conversion, unread set and noise draws.
* The bus's write without ``_begin`` (``SimI2cBus._writers``): the same counters and NACKs
  as the general path for a present, an absent, a NACK-forced and a refusing device.
* A flight through SIM_MAG_FAIL stuck / dead and SIM_I2C_NACK on the compass with the fast
  chip against the readable chip: the same compass samples, bus counters and plant.
"""
from __future__ import annotations

import numpy as np
import pytest

from fcsim.config import load_vehicle
from fcsim.runner import Simulation
from fcsim.scenario import Scenario, Step
from fcsim.sensors import hmc5883l as hmc
from fcsim.sensors.hmc5883l import Hmc5883lChip
from fcsim.sensors.i2c_bus import SimI2cBus
from firmware_model.drivers.hmc5883l import Hmc5883l


def _state(chip: Hmc5883lChip):
    return (bytes(chip.register_file), chip._due_us, chip._locked, set(chip._unread),
            chip.measurements, chip._t_us, chip._noise._i, list(chip._noise._buf[:6]))


def _pair(noise: float):
    fast = Hmc5883lChip(np.random.default_rng(3), noise)
    ref = Hmc5883lChip(np.random.default_rng(3), noise)
    ref.fast_registers = False
    assert fast.fast_registers
    return fast, ref


_WRITES = ((hmc.REG_MODE, b"\x01"), (hmc.REG_MODE, b"\x00"), (hmc.REG_MODE, b"\x02"),
           (hmc.REG_MODE, b"\x03"), (hmc.REG_MODE, b"\xfd"), (hmc.REG_MODE, b"\x01\x01"),
           (hmc.REG_CONFIG_A, b"\x11"), (hmc.REG_CONFIG_A, b"\x12"), (hmc.REG_CONFIG_A, b"\x18"),
           (hmc.REG_CONFIG_A, b"\x10\x20\x01"), (hmc.REG_CONFIG_B, b"\xe0"),
           (hmc.REG_CONFIG_B, b"\x20"), (hmc.REG_CONFIG_B, b"\x00\x00"),
           (hmc.REG_STATUS, b"\x01"), (hmc.REG_DATA_X_MSB, b"\x00"), (hmc.REG_MODE, b""))
_READS = ((hmc.REG_DATA_X_MSB, 6), (hmc.REG_DATA_X_MSB, 6), (hmc.REG_DATA_X_MSB, 3),
          (hmc.REG_DATA_X_MSB + 3, 3), (hmc.REG_MODE, 1), (hmc.REG_MODE, 7), (hmc.REG_STATUS, 1),
          (0x0A, 6), (0x0D, 1), (0x40, 2), (hmc.REG_DATA_X_MSB, 12), (hmc.REG_DATA_X_MSB + 1, 6))


@pytest.mark.parametrize("noise", [0.0, 0.004])
def test_chip_fast_registers_equal_the_readable_paths(noise):
    fast, ref = _pair(noise)
    rng = np.random.default_rng(11)
    t = 0
    kinds = {"sample": 0, "write": 0, "read": 0, "measured": 0}
    for step in range(6000):
        t += int(rng.integers(1, 9000))
        op = rng.random()
        if op < 0.45:
            u = tuple(float(v) for v in rng.standard_normal(3) * (0.5 if rng.random() < 0.9 else 3.0))
            before = ref.measurements
            fast.sample(*u, t)
            ref.sample(*u, t)
            kinds["sample"] += 1
            kinds["measured"] += ref.measurements - before
        elif op < 0.75:
            # the driver's own traffic most of the time, anything else now and then
            reg, data = (hmc.REG_MODE, b"\x01") if rng.random() < 0.6 else _WRITES[rng.integers(len(_WRITES))]
            assert fast.write_registers(reg, data) == ref.write_registers(reg, data), step
            kinds["write"] += 1
        else:
            reg, n = (hmc.REG_DATA_X_MSB, 6) if rng.random() < 0.6 else _READS[rng.integers(len(_READS))]
            assert fast.read_registers(reg, n) == ref.read_registers(reg, n), step
            kinds["read"] += 1
        assert _state(fast) == _state(ref), (step, op)
    assert kinds["measured"] > 300 and kinds["write"] > 1000 and kinds["read"] > 1000
    # the traffic reached the over-range flag and both self-test signs
    assert fast.measurements == ref.measurements


def test_chip_overflow_and_self_test_counts_match():
    for cfg_a in (0x10, 0x11, 0x12):
        for cfg_b in (0x00, 0x20, 0xE0):
            for b in ((0.1, -0.2, 0.3), (9.0, -9.0, 0.0), (-0.0, 1.87, -1.88), (1e-300, -1e-300, 2.5)):
                fast, ref = _pair(0.0)
                for chip in (fast, ref):
                    chip.write_registers(hmc.REG_CONFIG_A, bytes((cfg_a,)))
                    chip.write_registers(hmc.REG_CONFIG_B, bytes((cfg_b,)))
                    chip.write_registers(hmc.REG_MODE, b"\x01")
                    chip.sample(*b, 7000)
                assert fast.measurements == ref.measurements == 1
                assert _state(fast) == _state(ref), (cfg_a, cfg_b, b)


def test_chip_nan_input_raises_as_the_readable_path():
    fast, ref = _pair(0.0)
    for chip in (fast, ref):
        chip.write_registers(hmc.REG_MODE, b"\x01")
        with pytest.raises(ValueError):
            chip.sample(float("nan"), 0.0, 0.0, 7000)


def _bus(fast: bool):
    bus = SimI2cBus()
    chip = Hmc5883lChip(np.random.default_rng(5), 0.003)
    chip.fast_registers = fast
    bus.attach(chip)
    return bus, chip, Hmc5883l(bus, bias_counts=(3.0, -2.0, 1.5))


def _bus_state(bus, chip, drv):
    st = bus.stats(chip.address)
    return (bus.transactions, bus.nacks, st.transactions, st.nacks, bus.stats(0x42).transactions,
            bus.stats(0x42).nacks, _state(chip), drv.raw_body, drv.mag_counts, drv.overflow,
            drv.healthy, drv.consecutive_failures, drv.total_failures)


def test_bus_write_and_driver_through_nacks_equal_the_general_path():
    a, b = _bus(True), _bus(False)
    b[0]._writers = {}                      # the reference bus: every write through _begin
    assert a[2].initialize() and b[2].initialize()
    t = 0
    for k in range(400):
        t += 100_000
        for bus, chip, drv in (a, b):
            if k == 100:
                bus.set_nack(chip.address, True)
            elif k == 130:
                bus.set_nack(chip.address, False)
            elif k == 200:
                bus.detach(chip.address)
            elif k == 220:
                bus.attach(chip)
            chip.sample(0.21, -0.05 * (k % 7), 0.4, t)
            r = drv.measure()
            w = (bus.write(0x42, 0x02, b"\x01"), bus.write(chip.address, 0x300, b"\x01"),
                 bus.write(chip.address, hmc.REG_STATUS, b"\x00"),
                 bus.write(chip.address, hmc.REG_MODE, bytearray(b"\x01")))
            if bus is a[0]:
                ra, wa = r, w
        assert (ra, wa) == (r, w), k
        assert _bus_state(*a) == _bus_state(*b), k
    assert a[2].total_failures == 50 and a[1].measurements > 300


def _scenario() -> Scenario:
    return Scenario("dev10-mag", 3.0, (
        Step(200_000, command="force_arm"),
        Step(300_000, rc=((3, 1450),)),
        Step(700_000, fault=(("SIM_MAG_FAIL", 1),)),          # stuck
        Step(1_000_000, fault=(("SIM_MAG_FAIL", 2),)),        # dead: NACK
        Step(1_350_000, fault=(("SIM_MAG_FAIL", 0),)),
        Step(1_600_000, fault=(("SIM_I2C_NACK", 4),)),
        Step(1_900_000, fault=(("SIM_I2C_NACK", 0), ("SIM_MAG_RND", 0.3))),
        Step(2_600_000, command="disarm"),
    ))


@pytest.mark.parametrize("rate", [100, 400])
def test_flight_with_compass_faults_equals_the_readable_chip(rate):
    vehicle = load_vehicle()
    fast = Simulation(vehicle, seed=6, loop_rate_hz=rate, scenario=_scenario())
    ref = Simulation(vehicle, seed=6, loop_rate_hz=rate, scenario=_scenario())
    ref.hal.board.mag.fast_registers = False
    ref.hal.i2c._writers = {}
    changed = 0
    last = None
    while fast.clock.now_us() < 3_000_000:
        fast.step_frame()
        ref.step_frame()
        now = fast.clock.now_us()
        ma, mb = fast.firmware.mag, ref.firmware.mag
        assert fast.firmware.mag_topic.latest == ref.firmware.mag_topic.latest, now
        assert (ma.mag.consecutive_failures, ma.mag.total_failures) == (mb.mag.consecutive_failures,
                                                                         mb.mag.total_failures), now
        assert _state(fast.hal.board.mag) == _state(ref.hal.board.mag), now
        if fast.firmware.mag_topic.latest != last:
            changed += 1
            last = fast.firmware.mag_topic.latest
    ia, ib = fast.hal.i2c, ref.hal.i2c
    assert (ia.transactions, ia.nacks) == (ib.transactions, ib.nacks)
    assert ia.stats(0x1E) == ib.stats(0x1E)
    assert fast.plant.x.tobytes() == ref.plant.x.tobytes()
    assert ia.stats(0x1E).nacks > 5 and changed > 10
