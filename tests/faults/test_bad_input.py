"""Bad configuration and arguments: ONE clear line naming the file, key or flag, and exit code 2."""
from __future__ import annotations

from pathlib import Path

import pytest

from fcsim.cli import main

ROOT = Path(__file__).resolve().parents[2]
VEHICLE = (ROOT / "configs" / "vehicles" / "daza-quad.toml").read_text()
SAFE = ["--duration", "0.05", "--state-dir", "none"]     # if a case wrongly passes, it ends quickly


def _files(tmp: Path) -> dict[str, Path]:
    def w(name: str, text: str) -> Path:
        p = tmp / name
        p.write_text(text)
        return p
    return {
        "vehicle_syntax": w("syntax.toml", "name = \n"),
        "vehicle_key": w("key.toml", VEHICLE + "\nbogus_key = 1\n"),
        "vehicle_value": w("value.toml", VEHICLE.replace("cells = 2 ", "cells = -3 ", 1)),
        "scenario_schema": w("sc1.toml", 'schema = "nope"\nduration_s = 1\n'),
        "scenario_t": w("sc2.toml", 'schema = "fcsim.scenario/1"\nduration_s = 1\n[[steps]]\nt_s = -1\n'),
        "scenario_rc": w("sc3.toml", 'schema = "fcsim.scenario/1"\nduration_s = 1\n[[steps]]\nt_s = 0\n'
                                     'rc = { wing = 1500 }\n'),
        "scenario_fault": w("sc4.toml", 'schema = "fcsim.scenario/1"\nduration_s = 1\n[[steps]]\nt_s = 0\n'
                                        'fault = { SIM_RC_FAIL = 7 }\n'),
        "params_nested": w("p1.toml", "[ALT_P]\nx = 1\n"),
        "params_unknown": w("p2.toml", "NOPE_X = 1\n"),
        "params_range": w("p3.toml", "ALT_P = 1e9\n"),
        "key_empty": w("empty.key", "\n"),
        "mission_key": w("m1.toml", 'schema = "fcsim.mission/1"\nname = "x"\nbogus = 1\n'),
        "mission_schema": w("m2.toml", 'schema = "nope"\n'),
        "sweep_schema": w("sw1.toml", 'schema = "nope"\n'),
        "sweep_key": w("sw2.toml", 'schema = "fcsim.sweep/1"\nname = "x"\nkind = "flight"\nbogus = 1\n'),
    }


# (argv built from the files, text the one line must contain)
CASES = [
    (lambda f: ["sitl", "--speedup", "fast", *SAFE], "--speedup"),
    (lambda f: ["sitl", "--speedup", "0", *SAFE], "--speedup"),
    (lambda f: ["sitl", "--speedup", "inf", *SAFE], "--speedup"),
    (lambda f: ["sitl", "--duration", "0", "--state-dir", "none"], "--duration"),
    (lambda f: ["sitl", "--duration", "nan", "--state-dir", "none"], "--duration"),
    (lambda f: ["sitl", "--duration", "long", "--state-dir", "none"], "--duration"),
    (lambda f: ["sitl", "-I", "-1", *SAFE], "-I"),
    (lambda f: ["sitl", "-I", "99", *SAFE], "-I"),
    (lambda f: ["sitl", "-I", "two", *SAFE], "-I"),
    (lambda f: ["sitl", "--mavlink", "carrier-pigeon:1", *SAFE], "--mavlink"),
    (lambda f: ["sitl", "--mavlink", "udpout:127.0.0.1:99999", *SAFE], "--mavlink"),
    (lambda f: ["sitl", "--mavlink", "udpout:127.0.0.1:port", *SAFE], "--mavlink"),
    (lambda f: ["sitl", "--loop-rate", "123", *SAFE], "--loop-rate"),
    (lambda f: ["sitl", "--loop-rate", "fast", *SAFE], "--loop-rate"),
    (lambda f: ["sitl", "--seed", "abc", *SAFE], "--seed"),
    (lambda f: ["sitl", "--seed", "1.5", *SAFE], "--seed"),
    (lambda f: ["sitl", "--vehicle", "missing.toml", *SAFE], "missing.toml"),
    (lambda f: ["sitl", "--scenario", "missing.toml", *SAFE], "missing.toml"),
    (lambda f: ["sitl", "--params", "missing.toml", *SAFE], "missing.toml"),
    (lambda f: ["sitl", "--signing-key", "missing.key", *SAFE], "missing.key"),
    (lambda f: ["sitl", "--signing-key", str(f["key_empty"]), *SAFE], "empty.key"),
    (lambda f: ["sitl", "--vehicle", str(f["vehicle_syntax"]), *SAFE], "syntax.toml"),
    (lambda f: ["sitl", "--vehicle", str(f["vehicle_key"]), *SAFE], "bogus_key"),
    (lambda f: ["sitl", "--vehicle", str(f["vehicle_value"]), *SAFE], "cells"),
    (lambda f: ["sitl", "--scenario", str(f["scenario_schema"]), *SAFE], "schema"),
    (lambda f: ["sitl", "--scenario", str(f["scenario_t"]), *SAFE], "steps[0].t_s"),
    (lambda f: ["sitl", "--scenario", str(f["scenario_rc"]), *SAFE], "steps[0].rc.wing"),
    (lambda f: ["sitl", "--scenario", str(f["scenario_fault"]), *SAFE], "steps[0].fault.SIM_RC_FAIL"),
    (lambda f: ["sitl", "--params", str(f["params_nested"]), *SAFE], "ALT_P"),
    (lambda f: ["sitl", "--params", str(f["params_unknown"]), *SAFE], "NOPE_X"),
    (lambda f: ["sitl", "--params", str(f["params_range"]), *SAFE], "ALT_P"),
    (lambda f: ["mission", "missing.toml"], "missing.toml"),
    (lambda f: ["mission", str(f["mission_key"])], "bogus"),
    (lambda f: ["mission", str(f["mission_schema"])], "schema"),
    (lambda f: ["sweep", "missing.toml"], "missing.toml"),
    (lambda f: ["sweep", str(f["sweep_schema"])], "schema"),
    (lambda f: ["sweep", str(f["sweep_key"])], "bogus"),
]


@pytest.mark.parametrize("argv, needle", CASES, ids=[f"case{i}" for i in range(len(CASES))])
def test_bad_input_is_one_line_naming_what_and_exit_2(tmp_path, capsys, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    args = argv(_files(tmp_path))
    try:
        code = main(args)
    except SystemExit as exc:            # argparse refusals
        code = exc.code
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, (args, err)
    assert len(lines) == 1, (args, err)
    assert needle in lines[0], (args, lines[0])
