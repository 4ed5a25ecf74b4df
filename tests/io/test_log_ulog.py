"""PX4 ULog reader on a ULog written by tests/io/ulog_writer.py (checked against pyulog)."""

import numpy as np
import pytest
from pyulog import ULog
from ulog_writer import hover_ulog_bytes

from fcsim.io.flight_log import LogError
from fcsim.io.ulog import read_ulog


@pytest.fixture
def ulg(tmp_path):
    p = tmp_path / "hover.ulg"
    p.write_bytes(hover_ulog_bytes())
    return p


def test_ulog_writer_output_parses_with_pyulog(ulg):
    u = ULog(str(ulg))
    names = {d.name: len(d.data["timestamp"]) for d in u.data_list}
    assert names == {"sensor_combined": 100, "vehicle_attitude": 100, "actuator_outputs": 50,
                     "esc_status": 50, "battery_status": 10}


def test_read_ulog_maps_topics_to_contract_columns(ulg):
    log = read_ulog(ulg)
    assert log.source == "ulog" and log.meta["vehicle"] == "PX4"
    assert log.t_s[0] == pytest.approx(1.0)
    g = log.columns["az"][np.isfinite(log.columns["az"])]
    assert len(g) == 100 and g[0] == pytest.approx(-9.81, abs=1e-5)
    assert np.nanmax(log.columns["qw"]) == 1.0
    assert np.nanmean(log.columns["out2"]) == pytest.approx(1520.0)
    assert "out5" not in log.columns  # unused channels dropped
    assert np.nanmean(log.columns["wout3"]) == pytest.approx(10300 * 2 * np.pi / 60)
    assert np.nanmax(log.columns["vbat"]) == pytest.approx(16.2)
    assert log.quality.sample_rate_hz["gx"] == pytest.approx(100.0)
    assert log.quality.sample_rate_hz["out1"] == pytest.approx(50.0)
    assert log.quality.excluded == ()


def test_read_ulog_refuses_bad_magic_naming_file(tmp_path):
    p = tmp_path / "fake.ulg"
    p.write_bytes(b"NotULog" + bytes(40))
    with pytest.raises(LogError, match=r"fake\.ulg: not a ULog file"):
        read_ulog(p)


def test_read_ulog_truncated_file_is_read_and_reported(tmp_path):
    data = hover_ulog_bytes()
    p = tmp_path / "cut.ulg"
    p.write_bytes(data[: len(data) // 2])
    log = read_ulog(p)
    assert 0.3 < log.duration_s < 0.7
    assert any("truncated inside a message" in n for n in log.quality.notes)


def test_read_ulog_intact_file_has_no_truncation_note(ulg):
    assert not any("truncated" in n for n in read_ulog(ulg).quality.notes)
