import gcs_bridge  # noqa: F401

from pymavlink import mavutil

from gcs_bridge.tlog import TlogWriter

from bridge_rig import Rig

EPOCH_US = 1_700_000_000_000_000


def test_tlog_round_trip_in_and_out(tmp_path):
    path = tmp_path / "run.tlog"
    rig = Rig(tlog=TlogWriter(path, epoch_us=EPOCH_US))
    rig.send(rig.gcs.heartbeat_encode(6, 8, 0, 0, 0))
    rig.send(rig.gcs.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    rig.step(150)
    sent = rig.bridge.stats().tx
    rig.bridge.close()
    log = mavutil.mavlink_connection(str(path))
    seen: dict[str, int] = {}
    stamps = []
    while (m := log.recv_match()) is not None:
        seen[m.get_type()] = seen.get(m.get_type(), 0) + 1
        stamps.append(m._timestamp)
    for t, n in sent.items():
        assert seen.get(t, 0) >= n, t
    assert seen["COMMAND_LONG"] == 1                       # incoming traffic too
    assert seen["HEARTBEAT"] == sent["HEARTBEAT"] + 1
    assert sum(seen.values()) == sum(sent.values()) + 2
    assert min(stamps) >= EPOCH_US / 1e6 and max(stamps) <= EPOCH_US / 1e6 + 1.6
    assert stamps == sorted(stamps)


def test_tlog_flushed_every_tick(tmp_path):
    path = tmp_path / "live.tlog"
    rig = Rig(tlog=TlogWriter(path, flush_every=10_000))
    rig.step(1)
    size = path.stat().st_size                            # readable without close()
    assert size > 0
    rig.step(20)
    assert path.stat().st_size > size


def test_write_many_writes_the_bytes_of_one_write_each(tmp_path):
    import io
    from gcs_bridge.tlog import TlogWriter
    packets = [b"\xfd\x01\x00\x00\x07\x01\x01\x1e\x00\x00\x05\xaa\xbb", b"\xfd" + bytes(range(40))]
    a, b = io.BytesIO(), io.BytesIO()
    one, many = TlogWriter(a, epoch_us=1_000), TlogWriter(b, epoch_us=1_000, flush_every=1)
    for p in packets:
        one.write(123_456, p)
    many.write_many(123_456, packets)
    many.write_many(123_457, [])                   # nothing to log: nothing written
    one.flush()
    assert b.getvalue() == a.getvalue() and len(a.getvalue()) == 2 * 8 + sum(map(len, packets))
    assert many.records == one.records == 2 and many.pending == 0     # flushed at flush_every
