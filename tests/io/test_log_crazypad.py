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


def _cfusdlog(variables, rows, version=2):
    """A minimal cfusdlog with one fixedFrequency event type (id 0xFFFF), float vars."""
    import struct
    import zlib
    head = bytes([0xBC]) + struct.pack("<HH", version, 1) + struct.pack("<H", 0xFFFF)
    head += b"fixedFrequency\x00" + struct.pack("<H", len(variables))
    head += b"".join(f"{v}(f)".encode() + b"\x00" for v in variables)
    body = b"".join(struct.pack("<HQ", 0xFFFF, t_us) + struct.pack(f"<{len(vals)}f", *vals)
                    for t_us, vals in rows)
    data = head + body
    return data + struct.pack("<I", zlib.crc32(data) & 0xFFFFFFFF)


def test_read_crazypad_full_attitude_gives_frd_specific_force_and_gyro(tmp_path):
    names = ["stateEstimate.roll", "stateEstimate.pitch", "stateEstimate.yaw",
             "stateEstimate.ax", "stateEstimate.ay", "stateEstimate.az",
             "controller.r_roll", "controller.r_pitch", "controller.r_yaw"]
    # hovering still, nose up 10 deg (legacy CF pitch, positive nose up), yaw 30 deg left
    rows = [(10_000 * i, (0.0, 10.0, 30.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3)) for i in range(50)]
    p = tmp_path / "synthetic"
    p.write_bytes(_cfusdlog(names, rows))
    log = read_crazypad(p)
    assert log.columns["pitch"][0] == pytest.approx(np.radians(10.0), rel=1e-6)
    assert log.columns["yaw"][0] == pytest.approx(np.radians(-30.0), rel=1e-6)
    # specific force (reaction to gravity, "up") seen by a nose-up body: +x component
    assert log.columns["ax"][0] == pytest.approx(9.81 * np.sin(np.radians(10.0)), rel=1e-5)
    assert log.columns["ay"][0] == pytest.approx(0.0, abs=1e-6)
    assert log.columns["az"][0] == pytest.approx(-9.81 * np.cos(np.radians(10.0)), rel=1e-5)
    np.testing.assert_allclose([log.columns[c][0] for c in ("gx", "gy", "gz")],
                               [0.1, 0.2, -0.3], rtol=1e-6)
    assert log.quality.sample_rate_hz["gx"] == pytest.approx(100.0)
