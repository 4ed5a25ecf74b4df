"""The busy telemetry tick frames each due stream's payload in its own loop (wire_pack's
``frame_payload`` steps written out): the datagrams it sends hold exactly ``frame_payload``'s
frames of the payloads its builders returned (seeded payloads with and without trailing zero
bytes, an all-zero one that truncates to one byte, one byte long, the longest of the dialect),
with consecutive sequence numbers across datagrams, as the readable path frames them."""
from __future__ import annotations

import random

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)
import pytest

from bridge_rig import Rig
from gcs_bridge import wire_pack
from gcs_bridge.framing import datagram_frames
from gcs_bridge.streams import STREAMS


def _payloads(seed: int) -> list[bytes]:
    rnd = random.Random(seed)
    out = [bytes(40), b"\0", b"\x01", b"\x07" + bytes(30), bytes(12) + b"\x09",
           bytes(rnd.randrange(256) for _ in range(255))]
    for _ in range(40):
        n = rnd.randrange(1, 80)
        body = bytes(rnd.randrange(256) for _ in range(n))
        out.append(body + bytes(rnd.randrange(0, 6)))
    return out


@pytest.mark.parametrize("seed", [1, 2])
def test_the_tick_frames_what_frame_payload_frames(seed):
    rig = Rig()
    for sd in STREAMS:
        rig.bridge.streams.set_interval(sd.msg_id, 10_000, 0)
    payloads = _payloads(seed)
    queue = list(payloads)
    rows = rig.bridge._wire_rows()
    fed: list[tuple[bytes, tuple]] = []

    def feeding(spec):
        def builder(_ctx):
            p = queue.pop(0) if queue else b"\x05\0\0"
            fed.append((p, spec))
            return p
        return builder

    rig.bridge._wire = tuple((feeding(r[2:]),) + r[1:] for r in rows)
    seq0 = rig.bridge._mav.seq
    sent: list[bytes] = []
    for _ in range(4):
        rig.clock.advance(10_000)
        rig.scheduler.tick()
        sent.extend(rig.gcs_end.poll())
    assert not queue and len(fed) > len(payloads)
    frames = [c[a:b] for c in sent for a, b in datagram_frames(c)]
    seqs = [f[4] for f in frames]
    assert seqs[0] == seq0 and seqs == [(seq0 + i) % 256 for i in range(len(seqs))]   # no gap
    # each fed payload went out as frame_payload's frame of it, with the frame's own sequence
    # number, in the order the builders were called (the tick's other frames, heartbeat, home,
    # the mission index, come between them)
    it = iter(frames)
    for p, (lo, hi, extra) in fed:
        for f in it:
            if f == wire_pack.frame_payload(p, lo, hi, extra, f[4], 1, 1):
                break
        else:
            raise AssertionError(f"payload {p[:8]!r} (id {lo}) was not framed as frame_payload frames it")
    assert len(frames) - len(fed) < 10
