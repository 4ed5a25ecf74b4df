"""fcsim's own .npz recording: atomic write, read back, bad input."""

import json

import numpy as np
import pytest

from fcsim.io.flight_log import LogError
from fcsim.io.recording import read_recording, write_recording


def _cols(n=200):
    t = np.arange(n) * 0.005
    s = np.sin(3 * t)
    return t, {"gx": s, "gy": 0.5 * s, "gz": -s, "ax": s, "ay": -s, "az": -9.81 + s,
               **{f"w{i}": 1500 + i + s for i in range(1, 5)}, "truth_x": t, "fw_roll": s}


def test_recording_round_trip_keeps_columns_and_meta(tmp_path):
    t, cols = _cols()
    p = tmp_path / "run.npz"
    write_recording(p, t, cols, {"vehicle": "daza-quad", "seed": 7, "notes": ["sitl"]})
    assert not (tmp_path / "run.npz.tmp").exists()
    log = read_recording(p)
    assert log.source == "recording" and log.meta["schema"] == "fcsim.recording/1"
    assert log.meta["vehicle"] == "daza-quad" and log.meta["seed"] == 7
    np.testing.assert_array_equal(log.t_s, t)
    np.testing.assert_array_equal(log.columns["truth_x"], t)
    assert log.quality.sample_rate_hz["gx"] == pytest.approx(200.0)


def test_write_recording_refuses_length_mismatch_naming_column(tmp_path):
    t, cols = _cols()
    cols["gy"] = cols["gy"][:-1]
    with pytest.raises(LogError, match=r"column gy"):
        write_recording(tmp_path / "bad.npz", t, cols, {})


def test_read_recording_refuses_non_increasing_time_naming_row(tmp_path):
    t, cols = _cols()
    t = t.copy()
    t[50] = t[49]
    p = tmp_path / "dup.npz"
    np.savez(p, t=t, meta=np.array(json.dumps({"schema": "fcsim.recording/1"})), **cols)
    with pytest.raises(LogError, match=r"dup\.npz: column t, row 50: time not increasing"):
        read_recording(p)


def test_read_recording_refuses_corrupt_file_naming_it(tmp_path):
    p = tmp_path / "corrupt.npz"
    p.write_bytes(b"PK\x03\x04" + bytes(100))
    with pytest.raises(LogError, match=r"corrupt\.npz: unreadable or corrupt recording"):
        read_recording(p)


def test_read_recording_refuses_wrong_schema(tmp_path):
    p = tmp_path / "other.npz"
    np.savez(p, t=np.arange(3.0), meta=np.array(json.dumps({"schema": "x/9"})))
    with pytest.raises(LogError, match=r"other\.npz: column meta: schema"):
        read_recording(p)
