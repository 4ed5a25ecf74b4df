"""SimI2cBus: NACK semantics, fault injection, counters; per-chip unknown-register NACK."""
import numpy as np
import pytest

from fcsim.sensors.adxl345 import Adxl345Chip
from fcsim.sensors.hmc5883l import Hmc5883lChip
from fcsim.sensors.i2c_bus import I2cDevice, SimI2cBus
from fcsim.sensors.itg3200 import Itg3200Chip
from firmware_model.hal import I2cBus


def test_sim_i2c_bus_implements_hal_protocol():
    assert isinstance(SimI2cBus(), I2cBus)
    assert isinstance(Adxl345Chip(np.random.default_rng(0)), I2cDevice)


def test_sim_i2c_bus_absent_device_nacks_without_raising():
    bus = SimI2cBus()
    assert bus.read(0x53, 0x00, 1) is None
    assert bus.write(0x53, 0x2D, b"\x08") is False
    assert bus.transactions == 2 and bus.nacks == 2
    assert bus.stats(0x53).nacks == 2


def test_sim_i2c_bus_set_nack_makes_present_device_nack_and_recover(quiet_board):
    bus, _ = quiet_board
    assert bus.read(0x53, 0x00, 1) == b"\xe5"
    bus.set_nack(0x53, True)
    assert bus.read(0x53, 0x00, 1) is None
    assert bus.write(0x53, 0x2D, b"\x08") is False
    assert bus.read(0x68, 0x00, 1) == b"\x68"  # other devices unaffected
    bus.set_nack(0x53, False)
    assert bus.read(0x53, 0x00, 1) == b"\xe5"
    assert bus.stats(0x53).transactions == 4 and bus.stats(0x53).nacks == 2


def test_sim_i2c_bus_refuses_duplicate_and_invalid_addresses():
    bus = SimI2cBus()
    bus.attach(Adxl345Chip(np.random.default_rng(0)))
    with pytest.raises(ValueError, match="0x53"):
        bus.attach(Adxl345Chip(np.random.default_rng(0)))
    with pytest.raises(ValueError, match="7-bit"):
        bus.attach(Adxl345Chip(np.random.default_rng(0), address=0x80))


def test_sim_i2c_bus_detach_turns_device_into_nack(quiet_board):
    bus, _ = quiet_board
    bus.detach(0x1E)
    assert bus.read(0x1E, 0x0A, 3) is None


@pytest.mark.parametrize("address, register", [
    (0x53, 0x01), (0x53, 0x1C), (0x53, 0x3A), (0x53, 0xFF),   # ADXL345 reserved / past the map
    (0x68, 0x01), (0x68, 0x23), (0x68, 0x3F),                 # ITG-3200 holes
    (0x1E, 0x0D), (0x1E, 0x40),                               # HMC5883L past ID C
])
def test_chips_unknown_start_register_nacks(quiet_board, address, register):
    bus, _ = quiet_board
    assert bus.read(address, register, 1) is None
    assert bus.write(address, register, b"\x00") is False


@pytest.mark.parametrize("address, register", [
    (0x53, 0x00), (0x53, 0x32), (0x53, 0x30),   # DEVID, data, INT_SOURCE are read-only
    (0x68, 0x1D), (0x68, 0x1B),                 # gyro data, temperature
    (0x1E, 0x03), (0x1E, 0x09), (0x1E, 0x0A),   # mag data, status, ID
])
def test_chips_write_to_read_only_register_nacks(quiet_board, address, register):
    bus, _ = quiet_board
    before = bus.read(address, register, 1)
    assert bus.write(address, register, b"\x55") is False
    assert bus.read(address, register, 1) == before


def test_chips_burst_past_last_register_reads_zero_or_wraps(quiet_board):
    bus, _ = quiet_board
    assert bus.read(0x53, 0x38, 4) == b"\x00\x00\x00\x00"       # FIFO_CTL, FIFO_STATUS, then 0x3A.. read 0
    assert bus.read(0x68, 0x3E, 3) == b"\x00\x00\x00"
    # HMC5883L: pointer goes 0x0C -> 0x00: ID C then CONFIG_A, CONFIG_B
    assert bus.read(0x1E, 0x0A, 5) == b"H43\x10\x20"


def test_chips_bare_pointer_write_is_acked(quiet_board):
    bus, _ = quiet_board
    assert bus.write(0x1E, 0x0A, b"") is True
    assert bus.write(0x1E, 0x0D, b"") is False
