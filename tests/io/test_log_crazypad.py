"""Crazyflie uSD (cfusdlog) reader on two real CrazyPAD logs (tests/data/crazypad, MIT)."""

from pathlib import Path

import numpy as np
import pytest

from fcsim.io.crazypad import parse_cfusdlog, read_crazypad
from fcsim.io.flight_log import LogError

DATA = Path(__file__).resolve().parents[1] / "data" / "crazypad"
NORMAL = DATA / "normal_flight_E8_log00"
CUT3 = DATA / "cut_propeller_M3_3mm_E8_log01"


def _m3_share(log):
    """Mean over flight samples of out3 / mean(out1, out2, out4)."""
    c = log.columns
    outs = np.column_stack([c[f"out{i}"] for i in range(1, 5)])
    fly = outs.min(axis=1) > 10000
    others = outs[fly][:, [0, 1, 3]].mean(axis=1)
    return float(np.mean(outs[fly, 2] / others))


def test_read_crazypad_normal_flight_duration_rate_and_units():
    log = read_crazypad(NORMAL)
    assert log.source == "crazypad" and log.meta["cmd_units"] == "cf_pwm_0_65535"
    assert 20.0 < log.duration_s < 30.0
    assert log.quality.sample_rate_hz["out1"] == pytest.approx(100.0, rel=0.02)
    assert 3.3 < np.nanmin(log.columns["vbat"]) < np.nanmax(log.columns["vbat"]) < 4.3
    assert np.nanmax(log.columns["out3"]) <= 65535
    # flight climbs: NED z goes negative (Crazyflie z up flipped)
    assert np.nanmin(log.columns["z"]) < -0.4
    assert "no gyro in this Crazyflie log" in log.quality.notes
    assert "no rotor speed (RPM) in this Crazyflie log" in log.quality.notes
    assert not log.has("gx") and not log.has("w1") and "qw" not in log.columns


def test_read_crazypad_motor3_pwm_share_rises_with_cut_propeller():
    normal = _m3_share(read_crazypad(NORMAL))
    cut = _m3_share(read_crazypad(CUT3))
    assert normal == pytest.approx(1.10, abs=0.03)  # PROVENANCE: ~1.10 intact
    assert cut == pytest.approx(1.19, abs=0.03)     # ~1.19 with a 3 mm cut
    assert cut > normal + 0.05


def test_read_crazypad_frames_flip_y_z_and_yaw():
    raw = parse_cfusdlog(str(NORMAL))["fixedFrequency"][1]
    log = read_crazypad(NORMAL)
    np.testing.assert_allclose(log.columns["y"], -raw["stateEstimate.y"])
    np.testing.assert_allclose(log.columns["vz"], -raw["stateEstimate.vz"])
    np.testing.assert_allclose(log.columns["yaw"], -np.radians(raw["stateEstimate.yaw"]))
    np.testing.assert_allclose(log.columns["roll"], np.radians(raw["stateEstimate.roll"]))
    np.testing.assert_allclose(log.columns["acc_ned_z"], -9.81 * raw["stateEstimate.az"])


def test_read_crazypad_flipped_byte_is_crc_error(tmp_path):
    data = bytearray(NORMAL.read_bytes())
    data[len(data) // 2] ^= 0x01
    p = tmp_path / "flipped"
    p.write_bytes(bytes(data))
    with pytest.raises(LogError, match=r"flipped: corrupt or truncated cfusdlog \(CRC32"):
        read_crazypad(p)


def test_read_crazypad_truncated_file_is_crc_error(tmp_path):
    p = tmp_path / "short"
    p.write_bytes(NORMAL.read_bytes()[:5000])
    with pytest.raises(LogError, match=r"short: corrupt or truncated"):
        read_crazypad(p)
