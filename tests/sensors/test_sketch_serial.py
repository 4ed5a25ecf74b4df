"""The thesis IMU sketch as a 9600-baud text stream, and SerialImuBus feeding the AeroQuad drivers."""
import numpy as np
import pytest
import serial

from fcsim.sensors.serial_imu_bus import SerialImuBus
from fcsim.sensors.sketch_stream import ThesisImuSketch, unpack_lsb_first, unpack_msb_first
from firmware_model.drivers.adxl345 import Adxl345
from firmware_model.drivers.hmc5883l import Hmc5883l
from firmware_model.drivers.itg3200 import RAD_S_PER_LSB, Itg3200
from firmware_model.hal import I2cBus

F_FRD = (1.0, -2.0, -9.0)
W_FRD = (0.5, -0.3, 0.2)
B_FRD = (0.27, -0.03, 0.14)
BYTE_US = 1e6 / 960


def _loop_port():
    return serial.serial_for_url("loop://", timeout=0)


def _run(board, sketch, t_end_us, sink=None, step_us=1000):
    for t in range(0, t_end_us, step_us):
        board.update(t, F_FRD, W_FRD, B_FRD)
        sketch.step(t)
        if sink is not None:
            sink(t)


def test_sketch_unpacking_wraps_like_avr_int():
    assert unpack_lsb_first(bytes((0xFF, 0xFF, 0x00, 0x80, 0x34, 0x12))) == (-1, -32768, 0x1234)
    assert unpack_msb_first(bytes((0xFF, 0xFE, 0x7F, 0xFF, 0x12, 0x34))) == (-2, 32767, 0x1234)


def test_sketch_text_is_exactly_what_the_sketch_prints(quiet_board):
    bus, board = quiet_board
    port = _loop_port()
    sketch = ThesisImuSketch(bus, port)
    _run(board, sketch, 300_000)
    text = port.read(port.in_waiting).decode("ascii")
    boot = "8\r\n0\r\n27\r\n"
    # first loop at power-on: accel not yet measuring, gyro FS_SEL was 0 at that sample, mag not converted
    first = "ACCEL: 0\t0\t0\nGYRO: 0\t0\t0\nMAG: 0,0,0\n"
    # chip axes: accel/gyro (body y, body x, -body z); mag registers X, Z, Y of (-bx, by, -bz)
    steady = "ACCEL: -52\t26\t235\nGYRO: -247\t412\t-165\nMAG: -294,-153,-33\n"
    assert text == boot + first + steady + steady
    assert sketch.loop_start_us == [0, 100_000, 200_000]


def test_sketch_two_value_mag_variant(quiet_board):
    bus, board = quiet_board
    port = _loop_port()
    _run(board, ThesisImuSketch(bus, port, mag_values=2), 190_000)
    assert port.read(port.in_waiting).decode().endswith("MAG: -294,-153,\n")


def test_sketch_paces_bytes_at_9600_baud_in_sim_time(quiet_board):
    bus, board = quiet_board
    port = _loop_port()
    sketch = ThesisImuSketch(bus, port)
    seen = []
    _run(board, sketch, 100_000, sink=lambda t: seen.append((t, sketch.bytes_sent)))
    total = sketch.bytes_sent + sketch.pending_bytes
    assert total == len("8\r\n0\r\n27\r\nACCEL: 0\t0\t0\nGYRO: 0\t0\t0\nMAG: 0,0,0\n")  # until t = 100 ms
    for t, sent in seen:
        assert sent == min(total, int(t / BYTE_US + 1e-9))
    assert seen[-1][1] == total          # 46 bytes take 48 ms: all out before the next loop


def test_sketch_blocking_serial_stretches_the_loop(quiet_board):
    bus, board = quiet_board
    port = _loop_port()
    sketch = ThesisImuSketch(bus, port, tx_buffer_bytes=0)   # pre-1.0 Arduino: print blocks
    _run(board, sketch, 700_000, step_us=100)
    starts = sketch.loop_start_us
    steady_bytes = len("ACCEL: -52\t26\t235\nGYRO: -247\t412\t-165\nMAG: -294,-153,-33\n")
    assert starts[3] - starts[2] == pytest.approx(100_000 + steady_bytes * BYTE_US, abs=2)
    assert 6.0 < 1e6 / (starts[3] - starts[2]) < 6.5   # about 6.2 Hz, not 10 Hz


def test_sketch_prints_zeros_for_a_dead_chip(quiet_board):
    bus, board = quiet_board
    bus.detach(0x68)
    port = _loop_port()
    _run(board, ThesisImuSketch(bus, port), 150_000)
    text = port.read(port.in_waiting).decode()
    assert text.startswith("8\r\n0\r\n0\r\n")       # DLPF read-back NACKed: data stays 0
    assert "GYRO: 0\t0\t0\n" in text.split("ACCEL")[2]


def test_serial_imu_bus_end_to_end_through_loop_port(quiet_board):
    bus, board = quiet_board
    port = _loop_port()
    sketch = ThesisImuSketch(bus, port)
    sib = SerialImuBus(port)
    assert isinstance(sib, I2cBus)
    gyro, accel, mag = Itg3200(sib), Adxl345(sib), Hmc5883l(sib)
    assert gyro.initialize() and accel.initialize() and mag.initialize()  # ID read-backs
    assert not gyro.measure() and not gyro.healthy                       # no data line yet

    def inject(t):
        if t == 170_000:  # line idle: a garbage line, a line cut by a reconnect, an out-of-range value
            port.write(b"\x00#%&garbage\nCCEL: 3\t4\nACCEL: 99999\t0\t0\n")
        sib.poll()

    _run(board, sketch, 480_000, sink=inject)
    assert sib.boot_readbacks == [8, 0, 27]
    assert sib.rejected_lines == 3
    assert sib.lines == {"accel": 5, "gyro": 5, "mag": 5}
    assert gyro.measure() and accel.measure() and mag.measure()
    rate, acc = gyro.evaluate(), accel.evaluate()
    np.testing.assert_allclose(rate, W_FRD, atol=RAD_S_PER_LSB)
    np.testing.assert_allclose(acc, F_FRD, atol=1.0 * 9.81 / 256 + 0.01)
    np.testing.assert_allclose(mag.field_gauss, B_FRD, atol=0.6 / 1090)
    # config writes are ACKed and read back, but counted as not reaching the stick
    assert sib.read(0x68, 0x16, 1) == b"\x1d" and sib.ignored_writes >= 7
    assert sib.read(0x68, 0x1B, 2) is None    # temperature is not streamed
    assert sib.read(0x1E, 0x0A, 3) == b"H43"


def test_serial_imu_bus_accepts_hal_serial_port_and_two_value_mag():
    class FakePort:
        def __init__(self, chunks):
            self.chunks = list(chunks)

        def write(self, data):
            return len(data)

        def read_available(self):
            return self.chunks.pop(0) if self.chunks else b""

    sib = SerialImuBus(FakePort([b"MAG: 1,2,3\nMA", b"G: 10,20,\r\nGYRO: 1\t2\t3\r\n"]))
    assert sib.read(0x1E, 0x03, 6) == bytes((0, 1, 0, 2, 0, 3))
    assert sib.read(0x1E, 0x03, 6) == bytes((0, 10, 0, 20, 0, 3))   # third register kept
    assert sib.partial_mag_lines == 1 and sib.rejected_lines == 0
    assert sib.read(0x68, 0x1D, 6) == bytes((0, 1, 0, 2, 0, 3))
    assert sib.read(0x53, 0x32, 6) is None                          # no ACCEL line yet
