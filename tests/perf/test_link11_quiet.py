"""The firmware API's quiet test as a closure over the firmware's parts (``FirmwareApi.outbox_quiet``
on the instance, firmware_model/api.py ``_quiet_probe``) answers as the readable method over a
seeded run of everything it looks at, follows a reboot's new firmware, and a flight through a
reboot sends the same bytes with it as with the method."""
from __future__ import annotations

import hashlib
import random
import types
from dataclasses import replace

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)
from pymavlink.dialects.v20 import common as mavlink

from fcsim.config import load_vehicle
from fcsim.sitl_app import SitlApp, SitlOptions
from firmware_model.api import FirmwareApi
from firmware_model.messages import StatusText
from gcs_bridge.transport import LoopbackTransport


def _app():
    vehicle_end, gcs_end = LoopbackTransport.pair()
    return SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end])), gcs_end


def _both(api, before_us, home, current):
    fast = api.outbox_quiet(before_us, home, current)
    ref = FirmwareApi.outbox_quiet(api, before_us, home, current)
    assert fast == ref, (before_us, home, current)
    return ref


def _shake(api, rng: random.Random, steps: int) -> list[bool]:
    """Seeded changes of everything the quiet test reads; both answers compared after each."""
    fw = api._fw
    homes = [fw.home, None, replace(fw.home, latitude_deg=fw.home.latitude_deg + 1e-4)]
    answers = []
    for _ in range(steps):
        op = rng.randrange(7)
        if op == 0:
            fw.commander.texts.append(StatusText(api.now_us(), 6, "x"))
        elif op == 1:
            api.drain_status_text()
        elif op == 2:
            fw.navigator.mark_reached(rng.randrange(3))
        elif op == 3:
            api.drain_mission_reached()
        elif op == 4:
            fw.home = rng.choice(homes)
        elif op == 5:
            fw.navigator.current = rng.randrange(3)
        else:
            fw.hal.clock.advance(rng.choice((0, 1, 2500, 10_000)))
        now = api.now_us()
        for before in (now - 1, now, now + 1, now + 10_000):
            for home in homes:
                for current in range(3):
                    answers.append(_both(api, before, home, current))
    return answers


def test_the_bound_quiet_test_answers_as_the_method_over_seeded_changes():
    app, _ = _app()
    try:
        app.sim.run(1.5)
        assert app.sim.api._fw.home is not None
        answers = _shake(app.sim.api, random.Random(11), 600)
        assert any(answers) and not all(answers)       # both answers were met, many times
        assert sum(answers) > 200
    finally:
        app.close()


def test_the_bound_quiet_test_follows_a_reboot_to_the_new_firmware():
    app, _ = _app()
    try:
        sim = app.sim
        api = sim.api
        sim.run(1.5)
        old = api._fw
        probe = api.outbox_quiet                        # what the bridge holds
        assert api.reboot().accepted
        sim.run(0.05)
        new = api._fw
        assert new is not old and api.outbox_quiet is probe
        sim.run(1.5)
        now, home, current = api.now_us(), new.home, new.navigator.current
        assert probe(now + 1, home, current) and _both(api, now + 1, home, current)
        old.commander.texts.append(StatusText(now, 6, "the dead firmware's text"))
        old.navigator.mark_reached(0)
        assert probe(now + 1, home, current)            # the old parts are not looked at
        new.commander.texts.append(StatusText(now, 6, "the new firmware's text"))
        assert not probe(now + 1, home, current) and not _both(api, now + 1, home, current)
        api.drain_status_text()
        sim.hal.clock.advance(1)                        # the new firmware's clock is read
        assert not probe(now + 1, home, current)
        _shake(api, random.Random(12), 150)
    finally:
        app.close()


def _fly(method: bool) -> tuple[str, list[int]]:
    """SHA-256 and byte counts (before, after frame 300) of what the vehicle sends over 5 s with a reboot at 2 s and a
    ground station asking for texts (a calibration), with the closure or (``method``) the
    readable method as the bridge's quiet test."""
    app, gcs_end = _app()
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    bridge, api = app.bridge, app.sim.api
    if method:
        bridge._api_quiet = bridge._quiet = types.MethodType(FirmwareApi.outbox_quiet, api)
    digest, n, frame = hashlib.sha256(), [0, 0], [0]

    def after(_sim) -> bool:
        frame[0] += 1
        for chunk in gcs_end.poll():
            digest.update(chunk)
            n[frame[0] > 300] += len(chunk)
        if frame[0] % 100 == 0:
            gcs_end.send(gcs.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                              0, 0, mavlink.MAV_STATE_ACTIVE).pack(gcs))
        if frame[0] in (200, 330):
            cmd = (mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) if frame[0] == 200 else \
                (mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, 1)
            gcs_end.send(gcs.command_long_encode(1, 1, cmd[0], 0, cmd[1], 0, 0, 0, 0, 0, 0)
                         .pack(gcs))
        return False

    try:
        fw0 = api._fw
        app.sim.run(5.0, until=after)
        assert api._fw is not fw0                       # the reboot happened
        return digest.hexdigest(), n
    finally:
        app.close()


def test_a_flight_through_a_reboot_sends_the_same_bytes_with_the_bound_quiet_test():
    fast, ref = _fly(False), _fly(True)
    assert fast == ref and min(ref[1]) > 3000         # streams before and after the reboot
