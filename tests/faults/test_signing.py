"""MAVLink 2 signing with pymavlink on both sides (LoopbackTransport, lockstep)."""
from __future__ import annotations

import hashlib

import pytest

from gcs_bridge.signing import MavSigning, exposure_warning, load_key
from tests.faults.rig import SitlRig

KEY = bytes(range(32))


@pytest.fixture
def signed():
    r = SitlRig(n_gcs=3, signing_key=KEY, gcs_keys=[KEY, None, hashlib.sha256(b"wrong").digest()])
    r.run_s(1.0)
    yield r
    r.close()


def test_signing_key_file_forms(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    hexed = tmp_path / "hex.key"
    hexed.write_text(KEY.hex() + "\n")
    phrase = tmp_path / "phrase.key"
    phrase.write_text("correct horse battery staple\n")
    assert load_key(raw) == KEY and load_key(hexed) == KEY
    assert load_key(phrase) == hashlib.sha256(b"correct horse battery staple").digest()
    empty = tmp_path / "empty.key"
    empty.write_text("  \n")
    for bad in (empty, tmp_path / "missing.key"):
        with pytest.raises(ValueError, match=str(bad.name)):
            load_key(bad)


def test_signing_signed_param_set_is_applied_and_replies_are_signed(signed):
    g = signed.gcs[0]
    g.param_set("SIM_WIND_SPD", 4.0)
    signed.step(2)
    assert signed.sim.params.get("SIM_WIND_SPD") == 4.0
    assert g.of("PARAM_VALUE")[-1].param_id == "SIM_WIND_SPD"
    assert g.parser.signing.goodsig_count > 10 and g.parser.signing.badsig_count == 0
    assert all(m.get_signed() for m in g.inbox)


@pytest.mark.parametrize("who", [1, 2], ids=["unsigned", "wrong-key"])
def test_signing_unsigned_or_badly_signed_commands_are_refused_and_counted(signed, who):
    g = signed.gcs[who]
    g.param_set("SIM_WIND_SPD", 4.0)
    g.command(400, 1.0)                                   # arm
    g.send(g.mav.manual_control_encode(1, 0, 0, 800, 0, 0))
    g.heartbeat()                                         # not a command: accepted unsigned
    hb_before = signed.bridge.stats().rx.get("HEARTBEAT", 0)
    signed.step(2)
    assert signed.sim.params.get("SIM_WIND_SPD") == 0.0 and not signed.sim.api.status().armed
    assert signed.bridge.signing.refused == {"PARAM_SET": 1, "COMMAND_LONG": 1, "MANUAL_CONTROL": 1}
    assert signed.bridge.stats().refused_unsigned == 3
    assert signed.bridge.stats().rx.get("HEARTBEAT", 0) == hb_before + 1
    assert not [m for m in signed.gcs[0].of("COMMAND_ACK") if m.command == 400]   # never handled
    assert not signed.gcs[0].of("PARAM_VALUE")


def test_signing_replayed_signed_frame_is_refused(signed):
    g = signed.gcs[0]
    msg = g.mav.param_set_encode(1, 1, b"SIM_WIND_SPD", 2.0, 9)
    frame = msg.pack(g.mav)
    g.end.send(frame)
    signed.step(1)
    assert signed.sim.params.get("SIM_WIND_SPD") == 2.0
    signed.sim.params.set("SIM_WIND_SPD", 0.0)
    g.end.send(frame)                                     # the captured bytes again
    signed.step(1)
    assert signed.sim.params.get("SIM_WIND_SPD") == 0.0
    assert signed.bridge.signing.refused == {"PARAM_SET": 1}


def test_signing_setup_signing_turns_it_on_and_all_zero_turns_it_off():
    rig = SitlRig(n_gcs=1)
    try:
        g = rig.gcs[0]
        g.send(g.mav.setup_signing_encode(1, 1, list(KEY), 1))
        rig.step(1)
        assert rig.bridge.signing.enabled
        g.param_set("SIM_WIND_SPD", 1.0)                  # unsigned now: refused
        rig.step(1)
        assert rig.sim.params.get("SIM_WIND_SPD") == 0.0
        g.send(g.mav.setup_signing_encode(1, 1, [0] * 32, 0))   # unsigned: refused too
        rig.step(1)
        assert rig.bridge.signing.enabled
        for m in (g.mav, g.parser):
            m.signing.secret_key, m.signing.sign_outgoing = KEY, True
        g.send(g.mav.setup_signing_encode(1, 1, [0] * 32, 0))
        rig.step(1)
        assert not rig.bridge.signing.enabled
    finally:
        rig.close()


def test_signing_exposure_warning_only_for_listeners_beyond_loopback():
    assert exposure_warning(["udpin:0.0.0.0:14550"], False).startswith("warning: udpin:0.0.0.0:14550")
    assert exposure_warning(["tcpin:192.168.1.5:5760"], False) is not None
    for safe in (["udpin:127.0.0.1:14550"], ["tcpin:localhost:5760"], ["udpout:10.0.0.1:14550"]):
        assert exposure_warning(safe, False) is None
    assert exposure_warning(["udpin:0.0.0.0:14550"], True) is None


def test_signing_off_by_default_accepts_unsigned_commands():
    s = MavSigning()
    assert not s.enabled
    with pytest.raises(ValueError):
        MavSigning(b"short")
