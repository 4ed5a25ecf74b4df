"""SIM_ parameters: in the shared registry, set over MAVLink, from scenarios, by INJECT_FAILURE,
and every one documented in docs/faults.md."""
from __future__ import annotations

import re
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

from fcsim.config_schema import ConfigError
from fcsim.fault_params import SIM_PARAMS
from fcsim.runner import Simulation
from fcsim.config import load_vehicle
from fcsim.scenario import load_scenario

DOC = Path(__file__).resolve().parents[2] / "docs" / "faults.md"
INJECT = mavlink.MAV_CMD_INJECT_FAILURE


def test_fault_params_every_sim_parameter_is_documented_with_its_range():
    text = DOC.read_text()
    for d in SIM_PARAMS:
        row = re.search(rf"^\| `{d.name}` \|(.*)$", text, re.M)
        assert row, f"{d.name} missing from docs/faults.md"
        assert f"{d.min:g}" in row.group(1) and f"{d.max:g}" in row.group(1), d.name


def test_fault_params_param_set_over_mavlink_reaches_the_plant(rig):
    g = rig.gcs[0]
    g.param_set("SIM_ENGINE_FAIL", 2)
    g.param_set("SIM_ENGINE_MUL", 0.5)
    rig.step(2)
    echoed = {m.param_id: m.param_value for m in g.of("PARAM_VALUE")}
    assert echoed == {"SIM_ENGINE_FAIL": 2.0, "SIM_ENGINE_MUL": 0.5}
    assert list(rig.sim.plant.e[3:7]) == [1.0, 0.5, 1.0, 1.0]
    g.param_set("SIM_ENGINE_MUL", 1.5)                    # out of range: refused, echoed unchanged
    rig.step(2)
    assert g.of("PARAM_VALUE")[-1].param_value == 0.5
    assert any("SIM_ENGINE_MUL" in m.text for m in g.of("STATUSTEXT"))


@pytest.mark.parametrize("unit, ftype, instance, result, name, value", [
    (0, 1, 0, 0, "SIM_GYR_FAIL", 2),       # gyro off → dead
    (1, 2, 1, 0, "SIM_ACC_FAIL", 1),       # accel stuck
    (4, 1, 0, 0, "SIM_GPS_FAIL", 2),
    (7, 1, 0, 0, "SIM_RNGF_FAIL", 2),      # distance sensor
    (104, 1, 0, 0, "SIM_RC_FAIL", 1),      # RC signal off
    (101, 1, 3, 0, "SIM_ENGINE_FAIL", 4),  # motor 3 off
    (3, 1, 0, 3, None, None),              # baro: not modelled → UNSUPPORTED
    (0, 3, 0, 3, None, None),              # gyro garbage: not modelled
    (0, 1, 2, 3, None, None),              # a second gyro: there is one
    (105, 1, 0, 3, None, None),            # MAVLink signal
])
def test_fault_params_inject_failure_maps_supported_units_and_refuses_the_rest(rig, unit, ftype, instance,
                                                                             result, name, value):
    g = rig.gcs[0]
    before = {d.name: rig.sim.params.get(d.name) for d in SIM_PARAMS}
    g.command(INJECT, unit, ftype, instance)
    rig.step(2)
    ack = [m for m in g.of("COMMAND_ACK") if m.command == INJECT]
    assert len(ack) == 1 and ack[0].result == result
    after = {d.name: rig.sim.params.get(d.name) for d in SIM_PARAMS}
    changed = {k: v for k, v in after.items() if before[k] != v}
    if name is None:
        assert changed == {}
    else:
        assert changed[name] == value
    if unit == 101:
        assert after["SIM_ENGINE_MUL"] == 0.0
        g.command(INJECT, 101, 0, 3)                      # motor 3 ok again
        rig.step(2)
        assert rig.sim.params.get("SIM_ENGINE_FAIL") == 0


def _scenario(tmp_path, steps: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text('schema = "fcsim.scenario/1"\nduration_s = 2.0\n' + steps)
    return p


def test_fault_params_scenario_fault_step_sets_parameters_at_its_time(tmp_path):
    sc = load_scenario(_scenario(tmp_path, "[[steps]]\nt_s = 0.5\nfault = { SIM_GPS_FAIL = 2, SIM_WIND_SPD = 3 }\n"))
    sim = Simulation(load_vehicle(), scenario=sc)        # the SIM_ set is added for fault steps
    sim.run(0.4)
    assert sim.params.get("SIM_GPS_FAIL") == 0
    sim.run(0.2)
    assert sim.params.get("SIM_GPS_FAIL") == 2 and sim.params.get("SIM_WIND_SPD") == 3.0
    assert sim.hal.gps.latest() is None


@pytest.mark.parametrize("steps, needle", [
    ("fault = { SIM_NOPE = 1 }", "'steps[0].fault.SIM_NOPE'"),
    ("fault = { SIM_ENGINE_MUL = 2.0 }", "'steps[0].fault.SIM_ENGINE_MUL' = 2.0"),
    ("fault = { SIM_GYR_FAIL = 1.5 }", "'steps[0].fault.SIM_GYR_FAIL'"),
    ("fault = 3", "'steps[0].fault' must be a table"),
])
def test_fault_params_bad_scenario_fault_step_is_one_line_naming_the_key(tmp_path, steps, needle):
    path = _scenario(tmp_path, f"[[steps]]\nt_s = 0.5\n{steps}\n")
    with pytest.raises(ConfigError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert needle in msg and str(path) in msg and "\n" not in msg


@pytest.mark.parametrize("msg_id", [1e9, -1.0, 65536.0])
def test_fault_params_get_message_interval_with_an_id_beyond_uint16_is_denied(rig, msg_id):
    # found by the 1e6-frame fuzz: the MESSAGE_INTERVAL reply could not be packed
    g = rig.gcs[0]
    g.command(mavlink.MAV_CMD_GET_MESSAGE_INTERVAL, msg_id)
    rig.step(2)
    ack = [m for m in g.of("COMMAND_ACK") if m.command == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL]
    assert [a.result for a in ack] == [mavlink.MAV_RESULT_DENIED]
    assert rig.bridge.stats().handler_errors == 0
