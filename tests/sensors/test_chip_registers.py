"""Register defaults, ID reads, byte order, scale, saturation and quantisation of the three chips."""
import math
import struct

import numpy as np
import pytest

from fcsim.sensors.adxl345 import STANDARD_GRAVITY_M_S2 as G
from fcsim.sensors.adxl345 import Adxl345Chip
from fcsim.sensors.hmc5883l import Hmc5883lChip
from fcsim.sensors.itg3200 import LSB_PER_RAD_S, Itg3200Chip


def test_adxl345_reset_values_and_devid():
    chip = Adxl345Chip(np.random.default_rng(0))
    assert chip.read_registers(0x00, 1) == b"\xe5"
    assert chip.read_registers(0x2C, 2) == b"\x0a\x00"   # BW_RATE, POWER_CTL
    assert chip.read_registers(0x30, 2) == b"\x02\x00"   # INT_SOURCE, DATA_FORMAT
    assert chip.read_registers(0x32, 6) == bytes(6)


def test_itg3200_reset_values_and_who_am_i():
    chip = Itg3200Chip(np.random.default_rng(0), temperature_c=25.0)
    who = chip.read_registers(0x00, 1)[0]
    assert who & 0x7E == 0x68
    assert chip.read_registers(0x15, 3) == b"\x00\x00\x00"
    assert chip.read_registers(0x3E, 1) == b"\x00"
    # 25 °C: -13200 - 10 * 280 = -16000 counts, big-endian
    assert struct.unpack(">h", chip.read_registers(0x1B, 2))[0] == -16000


def test_hmc5883l_reset_values_and_id():
    chip = Hmc5883lChip(np.random.default_rng(0))
    assert chip.read_registers(0x09, 1) == b"\x00"
    assert chip.read_registers(0x00, 3) == b"\x10\x20\x01"
    assert chip.read_registers(0x0A, 3) == b"H43"
    assert chip.read_registers(0x09, 1) == b"\x02"   # reading MODE sets LOCK (datasheet table 17)


def test_adxl345_reads_zeros_until_measure_bit():
    chip = Adxl345Chip(np.random.default_rng(0))
    chip.set_input((0.0, 0.0, G), 0)
    assert chip.read_registers(0x32, 6) == bytes(6)
    assert chip.write_registers(0x2D, b"\x08")
    chip.set_input((0.0, 0.0, G), 10_000)
    assert struct.unpack("<hhh", chip.read_registers(0x32, 6)) == (0, 0, 256)


def _adxl(data_format):
    chip = Adxl345Chip(np.random.default_rng(0))
    chip.write_registers(0x2D, b"\x08")
    chip.write_registers(0x31, bytes((data_format,)))
    return chip


def test_adxl345_little_endian_xyz_full_res_4g():
    chip = _adxl(0x09)
    chip.set_input((1.0 * G, -0.5 * G, 0.25 * G), 0)
    raw = chip.read_registers(0x32, 6)
    assert raw == bytes((0x00, 0x01, 0x80, 0xFF, 0x40, 0x00))  # 256, -128, 64 LSB first
    assert struct.unpack("<hhh", raw) == (256, -128, 64)


def test_adxl345_full_res_4g_resolution_and_saturation():
    chip = _adxl(0x09)
    lsb_m_s2 = G / 256.0
    assert lsb_m_s2 == pytest.approx(0.0383, abs=1e-4)  # 3.9 mg/LSB
    chip.set_input((3.4 * lsb_m_s2, -3.6 * lsb_m_s2, 0.0), 0)
    assert struct.unpack("<hhh", chip.read_registers(0x32, 6)) == (3, -4, 0)
    for t in range(10_000, 200_000, 10_000):  # let the ODR/2 low-pass settle
        chip.set_input((5.0 * G, -5.0 * G, 3.9 * G), t)  # ±4 g full-res: 11 bits
    assert struct.unpack("<hhh", chip.read_registers(0x32, 6)) == (1023, -1024, 998)


@pytest.mark.parametrize("data_format, lsb_per_g, hi", [
    (0x00, 256, 511), (0x01, 128, 511), (0x02, 64, 511), (0x03, 32, 511),   # 10-bit
    (0x08, 256, 511), (0x0A, 256, 2047), (0x0B, 256, 4095),                 # full resolution
])
def test_adxl345_range_table(data_format, lsb_per_g, hi):
    chip = _adxl(data_format)
    chip.set_input((1.0 * G, 100.0 * G, -100.0 * G), 0)
    x, y, z = struct.unpack("<hhh", chip.read_registers(0x32, 6))
    assert (x, y, z) == (lsb_per_g, hi, -hi - 1)


def test_adxl345_justify_bit_left_aligns():
    chip = _adxl(0x09 | 0x04)  # full res ±4 g, 11 bits, left justified: << 5
    chip.set_input((1.0 * G, 0.0, 0.0), 0)
    assert struct.unpack("<hhh", chip.read_registers(0x32, 6))[0] == 256 << 5


def test_adxl345_data_ready_set_per_sample_cleared_by_data_read():
    chip = _adxl(0x09)
    chip.set_input((0.0, 0.0, G), 0)
    assert chip.read_registers(0x30, 1)[0] & 0x80
    chip.read_registers(0x32, 6)
    assert not chip.read_registers(0x30, 1)[0] & 0x80


def _itg(dlpf_fs=0x18):
    chip = Itg3200Chip(np.random.default_rng(0))
    chip.write_registers(0x16, bytes((dlpf_fs,)))
    return chip


def test_itg3200_big_endian_xyz_and_scale():
    chip = _itg()
    chip.set_input((0x1234 / LSB_PER_RAD_S, -1.0 / LSB_PER_RAD_S, math.radians(100.0)), 0)
    raw = chip.read_registers(0x1D, 6)
    assert raw[:4] == bytes((0x12, 0x34, 0xFF, 0xFF))
    assert struct.unpack(">hhh", raw)[2] == round(100.0 * 14.375)


def test_itg3200_saturates_at_2000_deg_s():
    chip = _itg()
    chip.set_input((40.0, -40.0, 34.0), 0)  # 34 rad/s = 1948 °/s is inside  # 40 rad/s = 2292 °/s
    assert struct.unpack(">hhh", chip.read_registers(0x1D, 6)) == (32767, -32768, round(34.0 * LSB_PER_RAD_S))


def test_itg3200_fs_sel_other_than_3_reads_zero():
    chip = _itg(0x00)
    chip.set_input((1.0, 1.0, 1.0), 0)
    assert chip.read_registers(0x1D, 6) == bytes(6)


def test_itg3200_h_reset_restores_defaults():
    chip = _itg(0x1D)
    chip.set_input((1.0, 1.0, 1.0), 0)
    assert chip.read_registers(0x1D, 2) != b"\x00\x00"
    assert chip.write_registers(0x3E, b"\x80")
    assert chip.read_registers(0x16, 1) == b"\x00"
    assert chip.read_registers(0x3E, 1) == b"\x00"   # H_RESET self-clears
    assert chip.read_registers(0x1D, 6) == bytes(6)


def test_itg3200_sleep_bit_freezes_data():
    chip = _itg()
    chip.set_input((1.0, 0.0, 0.0), 0)
    frozen = chip.read_registers(0x1D, 6)
    chip.write_registers(0x3E, b"\x40")
    chip.set_input((2.0, 0.0, 0.0), 1000)
    assert chip.read_registers(0x1D, 6) == frozen


def _hmc_counts(chip):
    return struct.unpack(">hhh", chip.read_registers(0x03, 6))


def test_hmc5883l_data_order_x_z_y_big_endian_and_gain():
    chip = Hmc5883lChip(np.random.default_rng(0))
    chip.set_input((0.1, 0.2, 0.3), 0)
    chip.write_registers(0x02, b"\x01")
    chip.set_input((0.1, 0.2, 0.3), 6000)
    raw = chip.read_registers(0x03, 6)
    assert struct.unpack(">hhh", raw) == (109, 327, 218)   # X, Z, Y at 1090 LSB/Ga
    assert raw[:2] == bytes((0x00, 109))
    for code, gain in enumerate((1370, 1090, 820, 660, 440, 390, 330, 230)):
        chip.write_registers(0x01, bytes((code << 5,)))
        chip.write_registers(0x02, b"\x01")
        chip.set_input((1.0, 0.0, 0.0), 20_000 * (code + 1))
        if gain <= 2047:
            assert _hmc_counts(chip)[0] == gain


def test_hmc5883l_overflow_axis_reads_minus_4096():
    chip = Hmc5883lChip(np.random.default_rng(0))
    chip.write_registers(0x02, b"\x01")
    chip.set_input((2.0, -0.1, 0.5), 10_000)   # 2 Ga at gain 1090 = 2180 counts > 2047
    assert _hmc_counts(chip) == (-4096, 545, -109)


def test_hmc5883l_single_shot_then_idle():
    chip = Hmc5883lChip(np.random.default_rng(0))
    chip.set_input((0.1, 0.0, 0.0), 0)
    chip.write_registers(0x02, b"\x01")
    chip.set_input((0.2, 0.0, 0.0), 5_999)
    assert chip.read_registers(0x09, 1)[0] & 0x01 == 0 and chip.measurements == 0
    chip.set_input((0.2, 0.0, 0.0), 6_000)
    assert chip.read_registers(0x09, 1)[0] & 0x01 == 1
    assert _hmc_counts(chip)[0] == 218
    assert chip.read_registers(0x02, 1)[0] & 0x03 == 0x03   # idle
    chip.set_input((0.3, 0.0, 0.0), 100_000)
    assert chip.measurements == 1
    chip.read_registers(0x03, 6)  # release the lock set by reading MODE
    assert _hmc_counts(chip)[0] == 218


def test_hmc5883l_continuous_mode_keeps_updating_at_output_rate():
    chip = Hmc5883lChip(np.random.default_rng(0))
    chip.set_input((0.0, 0.0, 0.0), 0)
    chip.write_registers(0x02, b"\x00")
    for t in range(1000, 2_001_001, 1000):
        chip.set_input((t * 1e-7, 0.0, 0.0), t)
        chip.read_registers(0x03, 6)
    assert chip.measurements == 30   # Config A 0x10: 15 Hz for 2 s
    assert _hmc_counts(chip)[0] == pytest.approx(2_000_010 * 1e-7 * 1090, abs=1.5)


def test_hmc5883l_partial_data_read_locks_until_all_six_read():
    chip = Hmc5883lChip(np.random.default_rng(0))
    chip.write_registers(0x02, b"\x00")
    chip.set_input((0.1, 0.0, 0.0), 70_000)
    chip.read_registers(0x03, 2)               # X only: lock
    chip.set_input((0.5, 0.0, 0.0), 140_000)
    assert chip.read_registers(0x09, 1)[0] & 0x02
    assert _hmc_counts(chip)[0] == 109          # the held result; all six read -> unlock
    chip.set_input((0.5, 0.0, 0.0), 210_000)
    assert _hmc_counts(chip)[0] == 545
