"""Topic: latest-value slot without callbacks."""
import pytest

from firmware_model.bus import Topic


def test_bus_topic_latest_seq_and_timestamp():
    class Msg:
        def __init__(self, t):
            self.timestamp_us = t

    topic = Topic("imu")
    assert topic.latest is None and topic.seq == 0 and topic.timestamp_us is None
    m = Msg(1234)
    topic.publish(m)
    assert topic.latest is m and topic.seq == 1 and topic.timestamp_us == 1234
    assert topic.updated_since(0) and not topic.updated_since(1)
    topic.publish(5, timestamp_us=99)
    assert (topic.latest, topic.seq, topic.timestamp_us) == (5, 2, 99)
    with pytest.raises(TypeError, match="'imu'.*timestamp_us"):
        topic.publish(7)
