"""``fcsim mission``: the scripted GCS flies mission files against the in-process SITL in
lockstep (sim time over real loopback UDP), and once against a SITL process (--connect)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from pymavlink import mavutil

from fcsim.cli import main
from fcsim.mission.client import euler_deg_to_q
from fcsim.mission.spec import load_mission
from sitl_rig import ROOT, SitlProcess, free_udp_port

MISSIONS = ROOT / "configs" / "missions"


def _fly(tmp_path: Path, mission: Path, *extra: str) -> tuple[int, dict]:
    out = tmp_path / "summary.json"
    rc = main(["mission", str(mission), "--json", str(out), *extra])
    return rc, json.loads(out.read_text())


def _step(summary: dict, name: str) -> dict:
    return next(s for s in summary["steps"] if s["name"] == name)


@pytest.mark.udp
def test_mission_attitude_step_flies_and_passes(tmp_path):
    tlog = tmp_path / "gcs.tlog"
    rc, s = _fly(tmp_path, MISSIONS / "attitude-step.toml", "--tlog", str(tlog))
    assert rc == 0 and s["passed"] and s["error"] is None, s["error"]
    assert s["mode"] == "lockstep" and s["assertions"]["total"] == s["assertions"]["passed"] >= 6
    step = _step(s, "roll within 2 deg of 10 deg by t+1 s")
    assert step["measured"]["value"] == pytest.approx(10.0, abs=2.0)
    assert step["t_end_s"] - step["t_start_s"] <= 1.0
    hold = _step(s, "roll holds for 0.8 s")
    assert hold["measured"]["min"] > 7.5 and hold["measured"]["max"] < 12.5
    assert s["final"]["armed"] is False and s["final"]["landed_state"] == "ON_GROUND"
    # message rates the GCS saw (sim time), and what it streamed
    assert s["rates_hz"]["ATTITUDE"] == pytest.approx(10.0, rel=0.1)
    assert s["rates_hz"]["GLOBAL_POSITION_INT"] == pytest.approx(5.0, rel=0.1)
    assert 1.0 <= s["rates_hz"]["HEARTBEAT"] <= 2.5
    assert s["sent"]["SET_ATTITUDE_TARGET"] >= 20 and s["sent"]["HEARTBEAT"] >= 8
    assert s["vehicle_bridge"] == {"bad_packets": 0, "handler_errors": 0, "unknown": {}}
    # the tlog holds both directions and pymavlink reads it
    conn = mavutil.mavlink_connection(str(tlog))
    types = {(m.get_type(), m.get_srcSystem()) for m in iter(conn.recv_match, None)}
    conn.close()
    assert {("SET_ATTITUDE_TARGET", 255), ("COMMAND_LONG", 255), ("ATTITUDE", 1),
            ("COMMAND_ACK", 1)} <= types


@pytest.mark.udp
def test_mission_same_seed_gives_the_same_flight(tmp_path):
    a = _fly(tmp_path, MISSIONS / "params.toml", "--seed", "3")[1]
    b = _fly(tmp_path, MISSIONS / "params.toml", "--seed", "3")[1]
    assert a["steps"] == b["steps"] and a["received"] == b["received"]


@pytest.mark.udp
def test_mission_impossible_assertion_exits_1_and_the_run_goes_on(tmp_path):
    f = tmp_path / "impossible.toml"
    f.write_text('name = "impossible"\n'
                 '[[steps]]\nwait = 0.5\n'
                 '[[steps]]\nassert = "roll_deg"\nnear = 45.0\ntol = 1.0\nwithin_s = 1.0\n'
                 '[[steps]]\nassert = "armed"\nequals = false\n')
    rc, s = _fly(tmp_path, f)
    assert rc == 1 and not s["passed"]
    bad = s["steps"][1]
    assert not bad["passed"] and abs(bad["measured"]["value"]) < 2.0   # level on the ground
    assert bad["t_end_s"] - bad["t_start_s"] == pytest.approx(1.0, abs=0.02)
    assert s["steps"][2]["passed"] and s["assertions"] == {"total": 2, "passed": 1}


@pytest.mark.udp
def test_mission_refused_action_stops_the_run(tmp_path):
    f = tmp_path / "refused.toml"
    f.write_text('[[steps]]\nmode = "OFFBOARD"\n'      # no setpoint stream: denied
                 '[[steps]]\nwait = 1.0\n')
    rc, s = _fly(tmp_path, f)
    assert rc == 1 and s["steps"][0]["result"] == "DENIED" and s["steps"][1]["skipped"]
    assert any("Offboard denied" in t["text"] for t in s["statustext"])


@pytest.mark.udp
@pytest.mark.parametrize("mission", ["params.toml", "auto-mission.toml"])
def test_mission_examples_pass(tmp_path, mission):
    rc, s = _fly(tmp_path, MISSIONS / mission)
    assert rc == 0 and s["passed"], s["error"]


BAD = [
    ('[[steps]]\narm = true\nforse = true\n', "steps[0].forse"),
    ('[[steps]]\nassert = "rol_deg"\nnear = 1\ntol = 1\n', "steps[0].assert"),
    ('[[steps]]\nassert = "roll_deg"\nnear = 1\n', "steps[0].tol"),
    ('[[steps]]\nassert = "armed"\nabove = 1\n', "steps[0].above"),
    ('[[steps]]\nwait = 1\n[[steps]]\nattitude = { roll_deg = 10 }\n', "steps[1].attitude"),
    ('[[steps]]\nattitude = { roll_deg = 10, thrust = 1.5 }\n', "steps[0].attitude.thrust"),
    ('[[steps]]\nmode = "LOITER"\n', "steps[0].mode"),
    ('[[steps]]\ntakeoff = -1\n', "steps[0].takeoff"),
    ('[[steps]]\nwait = 1\nland = true\n', "steps[0]"),
    ('[[steps]]\nparam_set = "ATT_RLL_P"\n', "steps[0]"),
    ('[[steps]]\nmission_upload = [{ command = "NAV_FLIP" }]\n', "steps[0].mission_upload[0].command"),
    ('[[steps]]\nwait_until = "mode"\nequals = "OFFBOARD"\ntimeout_s = 0\n', "steps[0].timeout_s"),
    ('stepz = []\n', "stepz"),
    ('[[steps]\n', "not valid TOML"),
]


@pytest.mark.parametrize("text,key", BAD)
def test_mission_bad_file_exits_2_with_one_line_naming_file_and_key(tmp_path, capsys, text, key):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    assert main(["mission", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(f) in err and key in err, err


def test_mission_example_files_parse():
    for f in sorted(MISSIONS.glob("*.toml")):
        spec = load_mission(f)
        assert spec.steps and spec.name


def test_mission_euler_to_quaternion_matches_zyx():
    w, x, y, z = euler_deg_to_q(10.0, 0.0, 0.0)
    assert (w, x, y, z) == pytest.approx((0.9961947, 0.0871557, 0.0, 0.0), abs=1e-6)
    q = euler_deg_to_q(10.0, -5.0, 90.0)
    assert sum(c * c for c in q) == pytest.approx(1.0)


CONNECT_MISSION = """
name = "connect"
[[steps]]
wait_until = "armable"
equals = true
timeout_s = 10
[[steps]]
arm = true
[[steps]]
assert = "armed"
equals = true
within_s = 1.5
[[steps]]
wait = 0.5
[[steps]]
disarm = true
[[steps]]
param_set = "ATT_RLL_P"
value = 7.5
[[steps]]
param_check = "ATT_RLL_P"
value = 7.5
"""


@pytest.mark.udp
def test_mission_connect_mode_against_the_sitl_process(tmp_path):
    f = tmp_path / "connect.toml"
    f.write_text(CONNECT_MISSION)
    port = free_udp_port()
    with SitlProcess(tmp_path, port, duration_s=30) as sitl:
        rc, s = _fly(tmp_path, f, "--connect", f"udpin:127.0.0.1:{port}")
    assert rc == 0 and s["passed"] and s["mode"] == "connect", (s["error"], sitl.output())
    # vehicle time (time_boot_ms): past the ~1.6 s boot calibration, plus the 0.5 s wait
    assert s["sim_time_s"] >= 1.9
    wait = s["steps"][3]
    assert wait["t_end_s"] - wait["t_start_s"] == pytest.approx(0.5, abs=0.15)
    assert s["rates_hz"]["ATTITUDE"] == pytest.approx(10.0, rel=0.5)
