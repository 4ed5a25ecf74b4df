import numpy as np

from gcs_bridge.bridge import MavlinkBridge
from gcs_bridge.transport import LoopbackTransport

from bridge_rig import Rig


def test_robustness_garbage_bytes_do_not_raise_and_are_counted(rig):
    rng = np.random.default_rng(7)
    for _ in range(50):
        rig.gcs_end.send(bytes(rng.integers(0, 256, 64, dtype=np.uint8)))
    rig.step(1)
    st = rig.bridge.stats()
    assert st.bad_packets > 0
    # the link still works afterwards
    rig.send(rig.gcs.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    rig.step(5)
    assert rig.vehicle.status().armed


def test_robustness_truncated_packet_then_valid_ones(rig):
    good = rig.pack(rig.gcs.param_request_read_encode(1, 1, b"RATE_RLL_P", -1))
    rig.gcs_end.send(good[:9])                    # truncated
    rig.step(1)
    for _ in range(4):
        rig.send(rig.gcs.param_request_read_encode(1, 1, b"RATE_RLL_P", -1))
    rig.step(2)
    assert rig.bridge.stats().bad_packets >= 1
    assert len(rig.of("PARAM_VALUE")) >= 2        # resynchronised


def test_robustness_handler_exception_is_counted_and_loop_lives(rig):
    def boom():
        raise RuntimeError("commander exploded")
    rig.vehicle.land = boom
    got = rig.command(21)
    assert [a.result for a in rig.of("COMMAND_ACK", got)] == [4]   # MAV_RESULT_FAILED
    assert rig.bridge.stats().handler_errors == 1
    got = rig.command(400, 1)
    assert rig.of("COMMAND_ACK", got)[0].result == 0


def test_robustness_unknown_types_counted(rig):
    rig.send(rig.gcs.vision_position_estimate_encode(0, 1, 2, 3, 0, 0, 0))
    rig.send(rig.gcs.vision_position_estimate_encode(0, 1, 2, 3, 0, 0, 0))
    rig.step(1)
    st = rig.bridge.stats()
    assert st.unknown == {"VISION_POSITION_ESTIMATE": 2}
    assert st.rx["VISION_POSITION_ESTIMATE"] == 2


def test_robustness_failing_transport_counted_as_dropped():
    class Broken(LoopbackTransport):
        def send(self, data):
            raise OSError("cable unplugged")

        def poll(self):
            raise OSError("cable unplugged")

    rig = Rig()
    bridge = MavlinkBridge(rig.vehicle, [Broken(), rig.vehicle_end])
    bridge.rx_task()
    bridge.heartbeat_task()
    assert bridge.stats().dropped == 2
    assert bridge.stats().tx["HEARTBEAT"] == 1


def test_robustness_tasks_table_divides_loop_rate():
    from firmware_model.scheduler import Scheduler
    rig = Rig()
    for loop in (40, 100, 400):
        b = MavlinkBridge(rig.vehicle, [], loop_rate_hz=loop)
        rows = {t.name: t for t in b.tasks()}
        assert rows["gcs_rx"].rate_hz == loop and rows["gcs_heartbeat"].rate_hz == 1
        assert rows["gcs_rx"].priority < 0 < rows["gcs_telemetry"].priority
        Scheduler(loop, b.tasks())    # validates rates/priorities
