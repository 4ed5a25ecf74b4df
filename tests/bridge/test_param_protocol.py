from pymavlink.dialects.v20 import common as mavlink

from gcs_bridge.codec import decode_param_value

from bridge_rig import GCS_COMPID


def _value(reg, m):
    h = reg.handle(m.param_id)
    return decode_param_value(h.definition.type, m.param_value)


def test_param_full_download_qgc_style_matches_registry(rig):
    reg = rig.vehicle.params
    rig.send(rig.gcs.param_request_list_encode(1, 0))   # QGC: MAV_COMP_ID_ALL
    first = rig.of("PARAM_VALUE", rig.step(2))
    assert 0 < len(first) < reg.count or reg.count <= 5   # paced, not one burst
    got = rig.of("PARAM_VALUE", rig.step(50))
    values = first + got
    assert len(values) == reg.count
    # QGC builds its wait list from the first param_count and removes indices
    missing = set(range(values[0].param_count))
    for m in values:
        assert m.get_srcComponent() == 1
        assert m.param_count == reg.count
        missing.discard(m.param_index)
        h = reg.by_index(m.param_index)
        assert h.definition.name == m.param_id
        assert m.param_type == int(h.definition.type)
        assert _value(reg, m) == h.value
    assert missing == set()


def test_param_list_is_paced_per_tick(rig):
    from gcs_bridge.param_protocol import PARAMS_PER_TICK
    rig.send(rig.gcs.param_request_list_encode(1, 1))
    counts = [len(rig.of("PARAM_VALUE", rig.step(1))) for _ in range(6)]
    assert max(counts) <= PARAMS_PER_TICK
    assert sum(counts) == rig.vehicle.params.count


def test_param_read_by_name_and_by_index(rig):
    reg = rig.vehicle.params
    rig.send(rig.gcs.param_request_read_encode(1, 1, b"MOT_PWM_MIN", -1))
    m = rig.of("PARAM_VALUE", rig.step(1))[0]
    assert m.param_id == "MOT_PWM_MIN" and m.param_value == 1000.0
    assert m.param_index == reg.index_of("MOT_PWM_MIN")
    rig.send(rig.gcs.param_request_read_encode(1, 0, b"", 0))
    m = rig.of("PARAM_VALUE", rig.step(1))[0]
    assert m.param_index == 0 and m.param_id == reg.by_index(0).definition.name
    rig.send(rig.gcs.param_request_read_encode(1, 1, b"NOPE_NOPE", -1))
    rig.send(rig.gcs.param_request_read_encode(1, 1, b"", 999))
    assert rig.of("PARAM_VALUE", rig.step(1)) == []


def test_param_set_in_range_echoes_new_value_and_persists(rig):
    reg = rig.vehicle.params
    rig.send(rig.gcs.param_set_encode(1, 1, b"RATE_RLL_P", 0.25, mavlink.MAV_PARAM_TYPE_REAL32))
    m = rig.of("PARAM_VALUE", rig.step(1))[0]
    assert m.param_id == "RATE_RLL_P" and m.param_value == reg.get("RATE_RLL_P")
    assert abs(reg.get("RATE_RLL_P") - 0.25) < 1e-7
    assert m.param_index == reg.index_of("RATE_RLL_P")
    assert rig.persisted == 1
    rig.send(rig.gcs.param_set_encode(1, 0, b"SYS_OFFSET", -7.0, mavlink.MAV_PARAM_TYPE_INT8))
    m = rig.of("PARAM_VALUE", rig.step(1))[0]
    assert reg.get("SYS_OFFSET") == -7 and m.param_value == -7.0
    assert rig.persisted == 2


def test_param_set_out_of_range_echoes_unchanged_with_reason(rig):
    reg = rig.vehicle.params
    before = reg.get("MOT_PWM_MIN")
    rig.send(rig.gcs.param_set_encode(1, 1, b"MOT_PWM_MIN", 5000.0, mavlink.MAV_PARAM_TYPE_UINT16))
    got = rig.step(1)
    m = rig.of("PARAM_VALUE", got)[0]
    assert m.param_value == before and reg.get("MOT_PWM_MIN") == before
    assert any("MOT_PWM_MIN" in t.text and "range" in t.text for t in rig.of("STATUSTEXT", got))
    assert rig.persisted == 0


def test_param_set_unknown_name_answers_statustext_only(rig):
    rig.send(rig.gcs.param_set_encode(1, 1, b"NOPE_X", 1.0, mavlink.MAV_PARAM_TYPE_REAL32))
    got = rig.step(1)
    assert rig.of("PARAM_VALUE", got) == []
    assert any("NOPE_X" in t.text for t in rig.of("STATUSTEXT", got))


def test_param_request_to_other_component_ignored(rig):
    rig.send(rig.gcs.param_request_list_encode(1, GCS_COMPID))
    assert rig.of("PARAM_VALUE", rig.step(10)) == []
