"""RCbenchmark and Bitcraze stand readers: units, rows, quality, one-line errors."""
import math

import numpy as np
import pytest

from fcsim.errors import InputError
from fcsim.io.stand_bitcraze import read_bitcraze_stand
from fcsim.io.stand_log import GF_TO_N, RPM_TO_RAD_S, StandLogError
from fcsim.io.stand_rcbenchmark import meta_from_name, read_rcbenchmark


def test_rcbenchmark_reads_units_and_rows(rcb_dir):
    log = read_rcbenchmark(rcb_dir / "a1_7.csv")
    assert log.source == "rcbenchmark" and log.command_units == "us"
    assert len(log) == 11
    assert log.command[0] == 1050 and log.command[-1] == 2000
    assert log.thrust_n[-1] == pytest.approx(287.8976349569503 * 9.80665e-3)
    assert log.speed_rad_s[-1] == pytest.approx(15065 * 2 * math.pi / 60)
    assert log.voltage_v[0] == pytest.approx(7.386415564017301)
    assert log.current_a[-1] == pytest.approx(8.734435328601224)
    assert log.t_s[-1] == pytest.approx(17.740730721499965)
    assert log.torque_nm is None
    assert log.quality.zero_speed_rows == (1,)
    assert not log.speed_mask()[0] and log.speed_mask()[1:].all()


def test_rcbenchmark_bom_header_and_meta(rcb_dir):
    assert (rcb_dir / "a1_11.csv").read_bytes()[:3] == b"\xef\xbb\xbf"
    log = read_rcbenchmark(rcb_dir / "a1_11.csv")
    assert log.meta["motor"] == "EMAX RS2205S" and log.meta["kv_rpm_v"] == 2600
    assert log.meta["cells"] == 3 and log.meta["pair"] == "a1"
    assert meta_from_name("b6_7.csv")["cells"] == 2
    assert meta_from_name("x.csv") == {}


def test_rcbenchmark_speed_is_mechanical_rpm(rcb_dir):
    # max rpm / (kv·V) between 0.6 and 0.85 for a loaded 5-inch prop: already mechanical
    for name in ("a1_7.csv", "a1_11.csv", "b6_7.csv", "e1_11.csv"):
        assert 0.6 < read_rcbenchmark(rcb_dir / name).meta["speed_over_kv_v"] < 0.85


def test_rcbenchmark_pole_pairs_divides_speed(rcb_dir):
    one = read_rcbenchmark(rcb_dir / "a1_7.csv")
    seven = read_rcbenchmark(rcb_dir / "a1_7.csv", pole_pairs=7)
    np.testing.assert_allclose(seven.speed_rad_s * 7, one.speed_rad_s)
    assert any("pole_pairs" in n for n in seven.quality.notes)


def test_rcbenchmark_flags_rebound_at_current_limit(rcb_dir):
    log = read_rcbenchmark(rcb_dir / "a1_11.csv")
    assert log.quality.rebound_rows == (10, 11)          # 1905 and 2000 µs roll over at ~11 A
    assert log.current_a[9] == pytest.approx(10.97, abs=0.01)
    assert not log.command_mask()[9:].any() and log.command_mask()[:9].all()
    assert read_rcbenchmark(rcb_dir / "a1_7.csv").quality.rebound_rows == ()


def test_rcbenchmark_negative_thrust_is_flipped_and_noted(rcb_dir):
    log = read_rcbenchmark(rcb_dir / "m7_11.csv")
    assert log.thrust_n[-1] == pytest.approx(214.0993602195092 * GF_TO_N)
    assert any("negative" in n for n in log.quality.notes)


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


RCB_HEADER = ("Time (s),ESC signal (µs),Servo 1 (µs),Servo 2 (µs),Servo 3 (µs),Thrust (gf),"
              "Voltage (V),Current (A),Motor Electrical Speed (RPM),Motor Optical Speed (RPM),"
              "Electrical Power (W),Overall Efficiency (gf/W),App message\n")


def test_rcbenchmark_missing_column_one_line(tmp_path):
    p = _write(tmp_path, "bad.csv", "Time (s),ESC signal (µs),Voltage (V)\n0,1000,7.4\n")
    with pytest.raises(StandLogError) as e:
        read_rcbenchmark(p)
    msg = str(e.value)
    assert "\n" not in msg and "bad.csv" in msg and "Thrust (gf)" in msg
    assert isinstance(e.value, InputError)


def test_rcbenchmark_garbage_cell_names_column_and_row(tmp_path):
    p = _write(tmp_path, "g.csv", RCB_HEADER + "0,1000,,,,1.0,7.4,0.1,0,0,0,0,\n"
               "1,1100,,,,abc,7.4,0.2,3000,0,0,0,\n")
    with pytest.raises(StandLogError, match=r"g\.csv: column 'Thrust \(gf\)' row 2: 'abc'"):
        read_rcbenchmark(p)


def test_rcbenchmark_blank_cell_drops_row_with_reason(tmp_path):
    p = _write(tmp_path, "b.csv", RCB_HEADER + "0,1000,,,,1.0,7.4,0.1,0,0,0,0,\n"
               "1,1100,,,,,7.4,0.2,3000,0,0,0,\n2,1200,,,,20,7.3,0.5,5000,0,0,0,\n")
    log = read_rcbenchmark(p)
    assert len(log) == 2 and list(log.row) == [1, 3]
    assert log.quality.dropped == ((2, "Thrust (gf) is empty or not a number"),)


def test_reader_errors_on_binary_and_empty(tmp_path):
    b = tmp_path / "x.csv"
    b.write_bytes(b"\xff\xfe\x00garbage\x80\x81")
    with pytest.raises(StandLogError):
        read_rcbenchmark(b)
    with pytest.raises(StandLogError, match="empty"):
        read_bitcraze_stand(_write(tmp_path, "e.csv", ""))
    with pytest.raises(StandLogError, match="no such file"):
        read_rcbenchmark(tmp_path / "nope.csv")


def test_bitcraze_reads_per_motor_units(bitcraze_dir):
    log = read_bitcraze_stand(bitcraze_dir / "cf2.1-stock-prop.csv")
    assert log.source == "bitcraze" and log.command_units == "pwm16"
    assert len(log) == 2573 and log.quality.rows_read == 2573
    assert log.thrust_n[0] == pytest.approx(-1.0586018562316895 * 9.80665e-3 / 4)
    assert log.voltage_v.max() == pytest.approx(3.9, abs=0.01)
    assert log.voltage_v.min() < 3.0                      # drains to ~2.96 V
    i = int(np.argmax(log.command))
    assert log.command[i] <= 65535
    assert log.speed_rad_s.max() > 20000 * RPM_TO_RAD_S
    assert len(log.quality.transient_rows) > 200
    assert any("untared" in n for n in log.quality.notes)


def test_bitcraze_missing_column_and_out_of_range(tmp_path):
    p = _write(tmp_path, "bc.csv", "weight[g],pwm,vbat[V],rpm1,rpm2,rpm3\n1,2,3,4,5,6\n")
    with pytest.raises(StandLogError, match=r"bc\.csv: column 'rpm4' missing"):
        read_bitcraze_stand(p)
    p = _write(tmp_path, "bc2.csv", "weight[g],pwm,vbat[V],rpm1,rpm2,rpm3,rpm4,v[V],i[A],p[W]\n"
               "1,70000,3.9,0,0,0,0,3.9,0.2,0.7\n")
    with pytest.raises(StandLogError, match=r"column 'pwm' row 1"):
        read_bitcraze_stand(p)
