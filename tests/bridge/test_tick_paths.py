"""The bridge's fast telemetry tick (payloads framed in the tick, no message objects) sends the
same bytes as its readable path (``bridge.reference = True``: every builder's message through
``send``), tick by tick, with everything a tick can meet: every stream due at once (more than one
datagram), a message class of our own streamed, a builder that raises, sources that vanish, an
arm and mode change, home moving, operator texts, the mission index moving, a tlog."""
from __future__ import annotations

import io
from dataclasses import replace

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)
import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge_rig import Rig
from fake_vehicle import FakeVehicle
from firmware_model.messages import AttitudeTarget, FlightMode, StatusText, SystemState
from firmware_model.scheduler import Scheduler
from gcs_bridge.bridge import MAX_DATAGRAM_BYTES, MavlinkBridge
from gcs_bridge.framing import datagram_frames
from gcs_bridge.streams import STREAMS
from gcs_bridge.tlog import TlogWriter

TICKS = 420


class ReachingVehicle(FakeVehicle):
    """A FakeVehicle that logs the mission items it reached (as the firmware does)."""

    def __init__(self, clock=None) -> None:
        super().__init__(clock)
        self.reached: list[int] = []

    def drain_mission_reached(self) -> list[int]:
        out, self.reached = self.reached, []
        return out

    def outbox(self):
        return (self.clock.now_us(), self.home_value, len(self.texts), len(self.reached),
                self.current)

    def outbox_quiet(self, before_us: int, home, current: int) -> bool:
        return (self.clock.now_us() < before_us and self.home_value is home and not self.texts
                and not self.reached and self.current == current)


class OutboxOnlyVehicle(ReachingVehicle):
    """A vehicle with ``outbox`` but without ``outbox_quiet``: the quiet tick is the outbox's."""

    outbox_quiet = None


class NoOutboxVehicle(FakeVehicle):
    """A vehicle without ``outbox``: the bridge makes every check each tick."""

    outbox = None


def _script(rig: Rig, k: int) -> None:
    """What happens to the vehicle before tick ``k`` (the same for both rigs)."""
    v = rig.vehicle
    if k == 5:                                     # every stream at 100 Hz, from now on
        for sd in STREAMS:
            rig.bridge.streams.set_interval(sd.msg_id, 10_000, v.now_us())
    if k == 40:
        v.texts.append(StatusText(v.now_us(), 4, "Pre-arm: something to say"))
        v.texts.append(StatusText(v.now_us(), 6, "x" * 120))   # three chunks
    if k in (70, 71):                              # the streams overflow the first datagram
        v.texts.extend(StatusText(v.now_us(), 6, f"text {k} {i}") for i in range(25))
    if k == 60:
        v.set_status(armed=True, system_state=SystemState.ACTIVE)
    if k == 90:
        v.home_value = replace(v.home_value, latitude_deg=47.5)
    if k == 120:
        v.battery_value = None                     # BATTERY_STATUS and SYS_STATUS raise
    if k == 150:
        v.battery_value = replace(rig_battery, voltage_v=11.1)
    if k == 180:
        v.imu_value = None                         # the IMU messages have nothing to say
        v.gps_value = None
    if k == 200:
        v.set_status(mode=FlightMode.OFFBOARD)
        v.target = AttitudeTarget(v.now_us(), (0.9, 0.1, 0.0, 0.0), None, 0.6)
    if k == 230:
        v.current = 2
    if k in (300, 301) and isinstance(v, ReachingVehicle):
        v.reached.extend((k - 299, k - 298))
    if k == 260:
        rig.bridge.streams.set_interval(300, -1, v.now_us())   # PROTOCOL_VERSION off again
        rig.bridge.streams.set_interval(30, 0, v.now_us())     # ATTITUDE back to its default


rig_battery = Rig().vehicle.battery_value


def _run(reference: bool, vehicle=ReachingVehicle):
    tlog_file = io.BytesIO()
    rig = Rig(tlog=TlogWriter(tlog_file))
    rig.vehicle = vehicle(rig.clock)
    rig.bridge = MavlinkBridge(rig.vehicle, [rig.vehicle_end], loop_rate_hz=100,
                               tlog=rig.bridge._tlog)
    rig.scheduler = Scheduler(100, rig.bridge.tasks())
    rig.bridge.reference = reference
    sent: list[bytes] = []
    for k in range(TICKS):
        _script(rig, k)
        rig.clock.advance(10_000)
        rig.scheduler.tick()
        sent.append(b"".join(rig.gcs_end.poll()))
    stats = rig.bridge.stats()
    fast_used = bool(rig.bridge._wire)
    rig.bridge.close()
    return sent, tlog_file.getvalue(), stats, fast_used


@pytest.mark.parametrize("vehicle", [ReachingVehicle, OutboxOnlyVehicle, NoOutboxVehicle])
def test_fast_tick_sends_the_bytes_of_the_readable_path_tick_by_tick(vehicle):
    fast, fast_tlog, fast_stats, used = _run(False, vehicle)
    ref, ref_tlog, ref_stats, ref_used = _run(True, vehicle)
    assert used and not ref_used                  # the fast path ran, the reference did not
    assert sum(map(len, ref)) > 100_000           # every stream, most ticks
    for k, (a, b) in enumerate(zip(fast, ref)):
        assert a == b, f"tick {k} differs"
    assert fast_tlog == ref_tlog and len(ref_tlog) > 100_000
    assert fast_stats == ref_stats
    assert ref_stats.handler_errors > 0           # the raising builders were met (and counted)
    assert ref_stats.tx["PROTOCOL_VERSION"] > 0   # and the message class of our own
    assert ref_stats.tx["STATUSTEXT"] == 54
    if issubclass(vehicle, ReachingVehicle):
        assert ref_stats.tx["MISSION_ITEM_REACHED"] == 4


@pytest.mark.parametrize("reference", [False, True])
def test_a_busy_tick_leaves_in_whole_frames_of_at_most_one_datagram_size(reference):
    rig = Rig()
    rig.bridge.reference = reference
    for sd in STREAMS:
        rig.bridge.streams.set_interval(sd.msg_id, 10_000, 0)
    rig.vehicle.texts.extend(StatusText(0, 6, f"operator text {i}") for i in range(20))
    rig.clock.advance(10_000)
    rig.scheduler.tick()
    chunks = rig.gcs_end.poll()
    assert len(chunks) >= 2
    for c in chunks:
        assert len(c) <= MAX_DATAGRAM_BYTES and datagram_frames(c) is not None
    msgs = [m for c in chunks for m in rig.parser.parse_buffer(c) or ()]
    # the first tick's heartbeat, home and mission index, the texts, every stream but
    # HEARTBEAT (its own task) and ATTITUDE_TARGET (not OFFBOARD)
    assert len(msgs) == 3 + 20 + len(STREAMS) - 2
    seqs = [c[a + 4] for c in chunks for a, _ in datagram_frames(c)]     # the header's seq
    assert seqs == [(seqs[0] + i) % 256 for i in range(len(seqs))]


@pytest.mark.parametrize("reference", [False, True])
def test_a_signed_link_signs_every_streamed_frame(reference):
    rig = Rig()
    rig.bridge.reference = reference
    rig.bridge.signing.enable(bytes(range(32)))
    frames = 0
    for _ in range(30):
        rig.clock.advance(10_000)
        rig.scheduler.tick()
        for c in rig.gcs_end.poll():
            spans = datagram_frames(c)
            assert spans is not None
            frames += len(spans)
            assert all(c[a + 2] & 1 for a, _ in spans)      # IFLAG_SIGNED on every frame
    assert frames > 20
    assert not rig.bridge._wire                    # signing: pymavlink packs every frame


class CountingVehicle(ReachingVehicle):
    def __init__(self, clock=None) -> None:
        super().__init__(clock)
        self.reads = 0

    def drain_status_text(self):        # only the telemetry tick's checks drain the texts
        self.reads += 1
        return super().drain_status_text()


def test_a_tick_drains_the_texts_only_when_the_outbox_says_some_wait():
    rig = Rig()
    rig.vehicle = CountingVehicle(rig.clock)
    rig.bridge = MavlinkBridge(rig.vehicle, [rig.vehicle_end], loop_rate_hz=100)
    rig.scheduler = Scheduler(100, rig.bridge.tasks())
    rig.step(100)
    assert rig.vehicle.reads == 0
    rig.vehicle.texts.append(StatusText(0, 6, "hello"))
    got = rig.step(1)
    assert rig.vehicle.reads == 1 and [m.text for m in rig.of("STATUSTEXT", got)] == ["hello"]
    rig.bridge.reference = True
    rig.step(100)
    assert rig.vehicle.reads == 101                    # the readable path: every tick


def test_every_streams_row_encodes_the_message_of_its_id():
    """The fast tick frames a builder's payload with its row's message id: every builder of the
    table, through the payload encoder and framed so, is its message through the Frame path."""
    from gcs_bridge import telemetry as tm
    from gcs_bridge import wire_pack
    v = ReachingVehicle()
    v.set_status(mode=FlightMode.OFFBOARD)
    v.target = AttitudeTarget(0, (1.0, 0.0, 0.0, 0.0), (0.1, 0.2, 0.3), 0.5)
    mav = mavlink.MAVLink(None, srcSystem=7, srcComponent=1)
    frames = tm.TelemetryContext(v, wire_pack.FrameEncoder(mav), sysid=7, compid=1,
                                 capabilities=0)
    payloads = tm.TelemetryContext(v, wire_pack.PayloadEncoder(mav), sysid=7, compid=1,
                                   capabilities=0)
    framed = 0
    for sd in STREAMS:
        m, p = sd.builder(frames), sd.builder(payloads)
        assert m is not None, sd.name
        if type(p) is not bytes:                   # a message class of our own
            assert sd.name == "PROTOCOL_VERSION"
            continue
        _, lo, hi, extra = wire_pack.wire_spec(sd.msg_id)
        assert wire_pack.frame_payload(p, lo, hi, extra, mav.seq, 7, 1) == wire_pack.pack(m, mav)
        framed += 1
    assert framed == len(STREAMS) - 1


class QuietCountingVehicle(ReachingVehicle):
    def __init__(self, clock=None) -> None:
        super().__init__(clock)
        self.outboxes = self.quiets = self.states = 0

    def outbox(self):
        self.outboxes += 1
        return super().outbox()

    def outbox_quiet(self, before_us: int, home, current: int) -> bool:
        self.quiets += 1
        return super().outbox_quiet(before_us, home, current)

    def heartbeat_state(self):
        self.states += 1
        return super().heartbeat_state()


def test_a_quiet_tick_is_one_outbox_quiet_call_and_the_heartbeat_check_one_state_read():
    rig = Rig()
    rig.vehicle = QuietCountingVehicle(rig.clock)
    rig.bridge = MavlinkBridge(rig.vehicle, [rig.vehicle_end], loop_rate_hz=100)
    rig.scheduler = Scheduler(100, rig.bridge.tasks())
    rig.step(100)                      # boot: the first ticks send home, heartbeat, streams
    v = rig.vehicle
    v.outboxes = v.quiets = v.states = 0
    got = rig.step(100)                # one second: the default streams are due on 12 ticks
    # every tick asks outbox_quiet; only the 12 with a stream due go on to outbox()
    assert v.quiets == 100 and v.outboxes == 12
    # the heartbeat task's 1 Hz read, the 20 checks (every 5th tick, quiet or not) and
    # MISSION_CURRENT's (1 Hz), none else
    assert v.states == 1 + 20 + 1
    assert len(rig.of("HEARTBEAT", got)) == 1
    v.set_status(armed=True, system_state=SystemState.ACTIVE)
    got = rig.step(5)                  # the next check sends the extra heartbeat
    assert len(rig.of("HEARTBEAT", got)) == 1
