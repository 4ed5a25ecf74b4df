"""The bridge's readable paths (``MavlinkBridge.reference = True``: every outgoing message a Frame
through ``send``, every per-tick check made each tick) send the bytes pinned in
tests/perf/test_bridge_bytes.py too: the fast paths the flight there takes by default and the
readable ones are proven equal on the same seeded lockstep flight (and tick by tick, with every
event a tick can meet, in tests/bridge/test_tick_paths.py)."""
from __future__ import annotations

from tests.perf.test_bridge_bytes import PINNED_FRAMES, PINNED_SHA256, _fly


def test_the_readable_bridge_paths_send_the_pinned_bytes():
    sha, frames, _, _ = _fly(reference=True)
    assert (sha, frames) == (PINNED_SHA256, PINNED_FRAMES)


def test_the_firmware_outbox_is_what_its_getters_say():
    from fcsim.config import load_vehicle
    from fcsim.sitl_app import SitlApp, SitlOptions
    from firmware_model.messages import StatusText
    from gcs_bridge.transport import LoopbackTransport

    vehicle_end, _ = LoopbackTransport.pair()
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end]))
    try:
        api = app.sim.api
        app.sim.run(1.5)
        fw = api._fw
        now, home, current = api.now_us(), api.home(), api.mission_current()
        assert api.outbox_quiet(now + 1, home, current)          # nothing waits
        assert not api.outbox_quiet(now, home, current)          # a stream due now
        assert not api.outbox_quiet(now + 1, None, current)      # another home
        assert not api.outbox_quiet(now + 1, home, current + 1)  # the mission index moved
        fw.commander.texts.append(StatusText(api.now_us(), 6, "one"))
        assert not api.outbox_quiet(now + 1, home, current)      # a text waits
        fw.navigator.mark_reached(0)
        now, home, texts, reached, current = api.outbox()
        assert (now, home, current) == (api.now_us(), api.home(), api.mission_current())
        assert home is not None                       # the first fix became home
        assert (texts, reached) == (1, 1)
        assert [t.text for t in api.drain_status_text()] == ["one"]
        assert not api.outbox_quiet(now + 1, home, current)      # a reached item waits
        assert api.drain_mission_reached() == [0]
        assert api.outbox()[2:4] == (0, 0)             # drained: nothing waits
        assert api.outbox_quiet(now + 1, home, current)
    finally:
        app.close()


def _fly_digest(loop_rate_hz: int, reference: bool, seconds: float) -> tuple[str, int]:
    """SHA-256 and frame count of what the vehicle sends in the scripted flight of
    test_bridge_bytes at ``loop_rate_hz`` (the script keyed by sim frame)."""
    import hashlib

    from pymavlink.dialects.v20 import common as mavlink

    from fcsim.config import load_vehicle
    from fcsim.scenario import load_scenario
    from fcsim.sitl_app import SitlApp, SitlOptions
    from gcs_bridge.framing import datagram_frames
    from gcs_bridge.transport import LoopbackTransport
    from tests.perf.test_bridge_bytes import SCENARIO, _gcs_script

    vehicle_end, gcs_end = LoopbackTransport.pair()
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end],
                              scenario=load_scenario(SCENARIO), spins_per_frame=5,
                              loop_rate_hz=loop_rate_hz))
    app.bridge.reference = reference
    script = _gcs_script(mavlink.MAVLink(None, srcSystem=255, srcComponent=190))
    digest, counts = hashlib.sha256(), [0, 0]

    def after_frame(_sim) -> bool:
        for chunk in gcs_end.poll():
            digest.update(chunk)
            counts[1] += len(datagram_frames(chunk))
        for d in script.get(counts[0], ()):
            gcs_end.send(d)
        counts[0] += 1
        return False

    try:
        app.sim.run(seconds, until=after_frame)
    finally:
        app.close()
    return digest.hexdigest(), counts[1]


def test_at_400_hz_the_fast_bridge_paths_send_the_readable_paths_bytes():
    fast = _fly_digest(400, False, 3.0)
    assert fast[1] > 250                     # streams, heartbeats, the replies of the script
    assert fast == _fly_digest(400, True, 3.0)
