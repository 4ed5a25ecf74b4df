"""ArduPilot DataFlash reader on a .bin written by tests/io/dataflash_writer.py."""

import math

import numpy as np
import pytest
from dataflash_writer import hover_bin_bytes
from pymavlink.DFReader import DFReader_binary

from fcsim.io.dataflash import read_dataflash
from fcsim.io.flight_log import LogError


@pytest.fixture
def bin_path(tmp_path):
    p = tmp_path / "hover.bin"
    p.write_bytes(hover_bin_bytes())
    return p


def test_dataflash_writer_output_reads_with_dfreader(bin_path):
    r = DFReader_binary(str(bin_path))
    m = r.recv_match(type="ATT")
    assert m.Roll == pytest.approx(10.0) and m.Yaw == pytest.approx(90.0)


def test_read_dataflash_converts_degrees_and_keeps_instance_zero(bin_path):
    log = read_dataflash(bin_path)
    assert log.source == "dataflash" and log.t_s[0] == pytest.approx(0.5)
    assert np.nanmean(log.columns["gx"]) == pytest.approx(0.1, abs=1e-3)  # IMU I=1 ignored
    assert np.nanmax(log.columns["gx"]) < 1.0
    assert np.nanmean(log.columns["roll"]) == pytest.approx(math.radians(10.0))
    assert np.nanmean(log.columns["yaw"]) == pytest.approx(math.radians(90.0))
    qz = math.cos(math.radians(5)) * math.sqrt(0.5)  # roll 10 deg, yaw 90 deg
    assert np.nanmean(log.columns["qz"]) == pytest.approx(qz)
    assert np.nanmean(log.columns["out3"]) == pytest.approx(1530.0)
    assert np.nanmean(log.columns["wout2"]) == pytest.approx(20200 * 2 * math.pi / 60)
    assert np.nanmean(log.columns["vbat"]) == pytest.approx(15.5)
    assert log.quality.sample_rate_hz["ax"] == pytest.approx(100.0)


def test_read_dataflash_refuses_non_dataflash_naming_file(tmp_path):
    p = tmp_path / "x.bin"
    p.write_bytes(b"\x00\x01" * 50)
    with pytest.raises(LogError, match=r"x\.bin: not a DataFlash log"):
        read_dataflash(p)


def test_read_dataflash_refuses_log_without_known_messages(tmp_path):
    p = tmp_path / "only_fmt.bin"
    p.write_bytes(hover_bin_bytes()[:89 * 3])
    with pytest.raises(LogError, match=r"only_fmt\.bin: DataFlash log has none of"):
        read_dataflash(p)
