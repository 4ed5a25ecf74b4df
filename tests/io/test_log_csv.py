"""Flight-log CSV (contract v1): happy path, sidecar, units, and the bad-input lines."""

import math

import numpy as np
import pytest

from fcsim.io.csv_log import read_csv_log, write_csv_log
from fcsim.io.flight_log import LogError

HEADER = "t,cmd1,cmd2,cmd3,cmd4,gx,gy,gz,ax,ay,az,roll,pitch,yaw,vbat,mocap_marker"


def _rows(n=50):
    out = []
    for i in range(n):
        t = 0.01 * i
        s = math.sin(5 * t)
        out.append(f"{t:.2f},{1500 + i},{1501 + i},{1502 + i},{1503 + i},{0.1 * s},{0.2 * s},"
                   f"{0.3 * s},{s},{-s},{-9.81 + s},0.1,0.2,0.3,{11.1 - 0.001 * i},{i}")
    return out


def _write(tmp_path, text, name="flight.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_read_csv_log_maps_contract_columns_and_keeps_extras(tmp_path):
    p = _write(tmp_path, "\n".join([HEADER, *_rows()]) + "\n")
    log = read_csv_log(p)
    assert log.source == "csv" and len(log.t_s) == 50
    assert log.columns["cmd3"][10] == 1512.0
    assert log.columns["mocap_marker"][49] == 49.0  # extra column kept
    # Euler only -> quaternion added (ZYX, rad)
    cr, sr, cp, sp, cy, sy = (math.cos(0.05), math.sin(0.05), math.cos(0.1), math.sin(0.1),
                              math.cos(0.15), math.sin(0.15))
    assert log.columns["qw"][0] == pytest.approx(cr * cp * cy + sr * sp * sy)
    assert log.columns["qz"][0] == pytest.approx(cr * cp * sy - sr * sp * cy)
    assert log.quality.excluded == ()


def test_read_csv_log_quaternion_wins_over_euler(tmp_path):
    rows = [r + ",1,0,0,0" for r in _rows()]
    p = _write(tmp_path, "\n".join([HEADER + ",qw,qx,qy,qz", *rows]))
    log = read_csv_log(p)
    assert log.columns["qw"][3] == 1.0 and log.columns["qz"][3] == 0.0


def test_read_csv_log_empty_cells_are_no_sample(tmp_path):
    rows = _rows()
    cells = rows[3].split(",")
    cells[14] = ""  # vbat: no new sample on data row 4
    rows[3] = ",".join(cells)
    p = _write(tmp_path, "\n".join([HEADER, *rows]))
    log = read_csv_log(p)
    assert np.isnan(log.columns["vbat"][3]) and log.columns["vbat"][4] == pytest.approx(11.096)


def test_read_csv_log_reads_sidecar(tmp_path):
    p = _write(tmp_path, "\n".join([HEADER, *_rows()]))
    (tmp_path / "flight.csv.meta.toml").write_text(
        'vehicle = "daza-quad"\nnotes = "windy day"\n[sources]\nvbat = "power module"\n')
    log = read_csv_log(p)
    assert log.meta["vehicle"] == "daza-quad"
    assert log.meta["notes"] == ["windy day"]
    assert log.meta["column_source"] == {"vbat": "power module"}


def test_read_csv_log_converts_declared_units(tmp_path):
    text = "t [ms],w1 [rpm],w2,w3,w4,gx [deg/s],gy,gz,ax [g],ay,az\n" \
           "0,6000,1,1,1,180,0,0,1,0,0\n10,6000,1,1,1,90,0,0,1,0,0\n"
    log = read_csv_log(_write(tmp_path, text))
    np.testing.assert_allclose(log.t_s, [0.0, 0.01])
    assert log.columns["w1"][0] == pytest.approx(6000 * math.pi / 30)
    assert log.columns["gx"][0] == pytest.approx(math.pi)
    assert log.columns["ax"][0] == pytest.approx(9.80665)


def test_read_csv_log_refuses_unknown_units_naming_column(tmp_path):
    text = "t,cmd1,cmd2,cmd3,cmd4,gx [furlong/fortnight],gy,gz,ax,ay,az\n0,1,1,1,1,1,1,1,1,1,1\n"
    with pytest.raises(LogError, match=r"flight\.csv: column gx: unknown units 'furlong"):
        read_csv_log(_write(tmp_path, text))


def test_read_csv_log_refuses_missing_required_column(tmp_path):
    text = HEADER.replace(",gy,", ",") + "\n"
    with pytest.raises(LogError, match=r"flight\.csv: column gy: missing required column"):
        read_csv_log(_write(tmp_path, text))


def test_read_csv_log_refuses_missing_cmd_and_w(tmp_path):
    text = "t,cmd1,cmd2,gx,gy,gz,ax,ay,az\n0,1,1,1,1,1,1,1,1\n"
    with pytest.raises(LogError, match=r"column cmd3: needs cmd1\.\.cmd4 or w1\.\.w4"):
        read_csv_log(_write(tmp_path, text))


def test_read_csv_log_refuses_non_increasing_time_naming_row(tmp_path):
    rows = _rows()
    rows[7] = rows[7].replace("0.07,", "0.05,", 1)  # data row 8 = file line 9
    with pytest.raises(LogError, match=r"flight\.csv: column t, row 9: time not increasing"):
        read_csv_log(_write(tmp_path, "\n".join([HEADER, *rows])))


def test_read_csv_log_refuses_nan_only_required_column(tmp_path):
    rows = [",".join(c if j != 7 else "" for j, c in enumerate(r.split(","))) for r in _rows()]
    with pytest.raises(LogError, match=r"column gz: NaN-only required column"):
        read_csv_log(_write(tmp_path, "\n".join([HEADER, *rows])))


def test_read_csv_log_refuses_non_number_naming_column_and_row(tmp_path):
    rows = _rows()
    rows[2] = rows[2].replace(",0.1,0.2,0.3,", ",0.1,zero,0.3,")
    with pytest.raises(LogError, match=r"column pitch, row 4: not a number 'zero'"):
        read_csv_log(_write(tmp_path, "\n".join([HEADER, *rows])))


def test_read_csv_log_refuses_short_row(tmp_path):
    rows = _rows()
    rows[4] = "0.04,1,2"
    with pytest.raises(LogError, match=r"row 6: 3 cells, header has 16"):
        read_csv_log(_write(tmp_path, "\n".join([HEADER, *rows])))


def test_write_csv_log_round_trips(tmp_path):
    src = read_csv_log(_write(tmp_path, "\n".join([HEADER, *_rows()])))
    out = tmp_path / "copy.csv"
    write_csv_log(src, out)
    back = read_csv_log(out)
    np.testing.assert_array_equal(back.t_s, src.t_s)
    for k, v in src.columns.items():
        np.testing.assert_array_equal(back.columns[k], v)
    assert out.read_text().splitlines()[0].startswith("t,cmd1,cmd2,cmd3,cmd4,gx,gy,gz,ax")


def test_write_csv_log_refuses_log_without_gyro(tmp_path):
    from fcsim.io.quality import finish
    log = finish("x", "recording", np.array([0.0, 1.0]), {"ax": np.zeros(2)}, {})
    with pytest.raises(LogError, match="column gx"):
        write_csv_log(log, tmp_path / "bad.csv")


def test_read_csv_log_row_numbers_are_file_lines_despite_blank_lines(tmp_path):
    rows = _rows()
    rows[7] = rows[7].replace("0.07,", "0.05,", 1)
    text = "\n".join([HEADER, "", *rows[:3], "", *rows[3:]])  # two blank lines before it
    with pytest.raises(LogError, match=r"column t, row 11: time not increasing"):
        read_csv_log(_write(tmp_path, text))
