"""read_any: format detection by magic bytes / header, routing, vehicle defaults."""

import sys
import types
from pathlib import Path

import numpy as np
import pytest
from dataflash_writer import hover_bin_bytes
from tlog_writer import hover_tlog_bytes
from ulog_writer import hover_ulog_bytes

from fcsim.io.flight_log import LogError
from fcsim.io.read_any import detect_format, read_any
from fcsim.io.recording import write_recording

CRAZYPAD = Path(__file__).resolve().parents[1] / "data" / "crazypad" / "normal_flight_E8_log00"
CSV = "t,w1,w2,w3,w4,gx,gy,gz,ax,ay,az\n0,1,1,1,1,0,0,1,0,0,-9.8\n0.01,1,1,1,1,0,1,0,0,0,-9.8\n"


@pytest.fixture
def files(tmp_path):
    out = {}
    for name, data in (("a.tlog", hover_tlog_bytes(n=20)), ("b.ulg", hover_ulog_bytes(n=20)),
                       ("c.bin", hover_bin_bytes(n=20)), ("noext_tlog", hover_tlog_bytes(n=5)),
                       ("f.csv", CSV.encode())):
        (tmp_path / name).write_bytes(data)
        out[name] = tmp_path / name
    write_recording(tmp_path / "r.npz", np.arange(3.0), {"gx": np.arange(3.0)}, {})
    out["r.npz"] = tmp_path / "r.npz"
    return out


@pytest.mark.parametrize("name,fmt", [("a.tlog", "tlog"), ("b.ulg", "ulog"),
                                      ("c.bin", "dataflash"), ("noext_tlog", "tlog"),
                                      ("f.csv", "csv"), ("r.npz", "recording")])
def test_read_any_detects_and_reads_each_format(files, name, fmt):
    assert detect_format(files[name]) == fmt
    log = read_any(files[name])
    assert log.source == fmt and len(log.t_s) > 1


def test_read_any_reads_crazypad_by_first_byte():
    assert read_any(CRAZYPAD).source == "crazypad"


def test_read_any_routes_stand_csvs_to_stand_readers(tmp_path, monkeypatch):
    calls = []
    rc = types.ModuleType("fcsim.io.stand_rcbenchmark")
    rc.read_rcbenchmark = lambda p: calls.append(("rc", Path(p).name)) or "STAND"
    bc = types.ModuleType("fcsim.io.stand_bitcraze")
    bc.read_bitcraze_stand = lambda p: calls.append(("bc", Path(p).name)) or "STAND"
    monkeypatch.setitem(sys.modules, "fcsim.io.stand_rcbenchmark", rc)
    monkeypatch.setitem(sys.modules, "fcsim.io.stand_bitcraze", bc)
    (tmp_path / "rc.csv").write_bytes("\ufeffTime (s),ESC signal (µs),Thrust (kgf)\n0,1000,0\n"
                                      .encode("utf-8"))
    (tmp_path / "bc.csv").write_text("weight[g],pwm,vbat[V],rpm1\n0,0,4.1,0\n")
    assert read_any(tmp_path / "rc.csv") == "STAND" and read_any(tmp_path / "bc.csv") == "STAND"
    assert calls == [("rc", "rc.csv"), ("bc", "bc.csv")]


def test_read_any_fills_vehicle_and_motor_channels(files):
    vehicle = types.SimpleNamespace(name="daza-quad", channel_of_motor=[0, 1, 2, 3])
    log = read_any(files["a.tlog"], vehicle=vehicle)
    assert log.meta["vehicle"] == "daza-quad"
    np.testing.assert_allclose(log.columns["cmd3"][0], 1430.0)
    assert read_any(files["f.csv"], vehicle="other").meta["vehicle"] == "other"


def test_read_any_refuses_unknown_format_naming_file(tmp_path):
    p = tmp_path / "mystery.dat"
    p.write_bytes(b"\x7fELF\x02\x01\x01" + bytes(50))
    with pytest.raises(LogError, match=r"mystery\.dat: unsupported log format"):
        read_any(p)


def test_read_any_refuses_missing_file_naming_it(tmp_path):
    with pytest.raises(LogError, match=r"nothere\.csv: unreadable"):
        read_any(tmp_path / "nothere.csv")


def test_read_any_leaves_crazyflie_pwm_in_outputs():
    vehicle = types.SimpleNamespace(name="cf21", channel_of_motor=[0, 1, 2, 3])
    log = read_any(CRAZYPAD, vehicle=vehicle)
    assert log.meta["vehicle"] == "cf21" and "cmd1" not in log.columns and log.has("out1")
