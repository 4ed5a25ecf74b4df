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
