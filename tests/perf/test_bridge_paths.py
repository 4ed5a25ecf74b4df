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
        fw.commander.texts.append(StatusText(api.now_us(), 6, "one"))
        fw.navigator.mark_reached(0)
        now, home, texts, reached, current = api.outbox()
        assert (now, home, current) == (api.now_us(), api.home(), api.mission_current())
        assert home is not None                       # the first fix became home
        assert (texts, reached) == (1, 1)
        assert [t.text for t in api.drain_status_text()] == ["one"]
        assert api.drain_mission_reached() == [0]
        assert api.outbox()[2:4] == (0, 0)             # drained: nothing waits
    finally:
        app.close()
