"""``fcsim bench run`` / ``fcsim bench fit`` through ``fcsim.cli.main``."""
import csv
import json

import pytest

from fcsim.cli import main


def test_bench_run_json_plots_csv(tmp_path, capsys):
    out = tmp_path / "run.json"
    rc = main(["bench", "run", "--seed", "1", "--propellers", "2", "--speeds", "8",
               "--json", str(out), "--plots", str(tmp_path / "p"), "--csv", str(tmp_path / "r.csv")])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["schema"] == "fcsim.bench/1" and d["mode"] == "run" and d["points"] == 16
    assert d["fit"]["kf_n_s2_rad2"] == pytest.approx(7.58e-7, rel=0.03)
    assert d["command_range"]["dead_commands"] == [0, 257]
    assert (tmp_path / "p" / "bench_run.png").stat().st_size > 1000
    rows = list(csv.DictReader(open(tmp_path / "r.csv")))
    assert len(rows) == 16 and float(rows[-1]["force_n"]) > 1.0
    assert "Kf =" in capsys.readouterr().out


def test_bench_fit_json(tmp_path, rcb_dir, bitcraze_dir):
    out = tmp_path / "fit.json"
    rc = main(["bench", "fit", str(rcb_dir / "a1_7.csv"), str(rcb_dir / "a1_11.csv"),
               str(bitcraze_dir / "cf21_stock2.csv"), "--json", str(out),
               "--plots", str(tmp_path / "p")])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["mode"] == "fit" and len(d["files"]) == 3 and "a1" in d["groups"]
    assert (tmp_path / "p" / "a1_11.png").exists()


def test_bench_fit_bad_path_returns_2(tmp_path, capsys):
    assert main(["bench", "fit", str(tmp_path / "missing.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "missing.csv" in err


def test_bench_fit_unknown_format_returns_2(tmp_path, capsys):
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    assert main(["bench", "fit", str(p)]) == 2
    assert "neither RCbenchmark" in capsys.readouterr().err


def test_bench_run_bad_values_return_2(tmp_path, capsys):
    assert main(["bench", "run", "--propellers", "0"]) == 2
    assert main(["bench", "run", "--vehicle", str(tmp_path / "nope.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "--propellers" in err[0]
