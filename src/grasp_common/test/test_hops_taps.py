"""Taps of the in-process hops: the publishers' CDR bytes for a composed viewer, no DDS."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node

from grasp_common import hops
from grasp_common.cdr import StampedCodec
from grasp_common.qos import SENSOR_DATA

pytestmark = pytest.mark.ros

TYPE = "geometry_msgs/msg/PointStamped"


@pytest.fixture
def node(monkeypatch):
    """A node on a context of its own (its hop registry starts empty)."""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = Context()
    rclpy.init(args=[], context=context)
    n = Node("tap_test", context=context, start_parameter_services=False)
    yield n
    n.destroy_node()
    rclpy.try_shutdown(context=context)


def test_a_tap_gets_the_bytes_after_the_subscribers_and_makes_no_dds_publication(node) -> None:
    got: list[tuple[str, object]] = []
    sub = hops.stamped_subscription(
        node, TYPE, "hop", SENSOR_DATA, lambda stamp, values: got.append(("sub", stamp))
    )
    pub = hops.StampedPublisher(node, TYPE, "hop", SENSOR_DATA, frame_id="f")
    name = pub.topic_name
    assert hops.local_publishers(node, name) == 1
    assert hops.local_publishers(node, "/other") == 0

    def tap(data: bytes) -> None:
        got.append(("tap", data))

    hops.add_tap(node, name, tap)
    hops.add_tap(node, name, tap)  # once only
    pub.publish(1_500_000_123, (1.0, 2.0, 3.0))
    assert [k for k, _ in got] == ["sub", "tap"]
    data = got[1][1]
    assert data == StampedCodec(TYPE, "f").encode(1_500_000_123, (1.0, 2.0, 3.0))
    assert StampedCodec(TYPE).decode(data) == (1_500_000_123, (1.0, 2.0, 3.0))
    # the subscriber's own DDS reader is local and the tap holds none: nothing went on DDS
    assert pub.dds_published == 0
    hops.remove_tap(node, name, tap)
    hops.remove_tap(node, name, tap)  # no error
    pub.publish(2, (0.0, 0.0, 0.0))
    assert [k for k, _ in got] == ["sub", "tap", "sub"]
    sub.unlink()


def test_taps_see_every_local_publisher_of_the_topic(node) -> None:
    first = hops.StampedPublisher(node, TYPE, "two", SENSOR_DATA, frame_id="a")
    second = hops.StampedPublisher(node, TYPE, "two", SENSOR_DATA, frame_id="b")
    assert hops.local_publishers(node, first.topic_name) == 2
    seen: list[bytes] = []
    hops.add_tap(node, first.topic_name, seen.append)
    first.publish(1, (1.0, 0.0, 0.0))
    second.publish(2, (2.0, 0.0, 0.0))
    codec = StampedCodec(TYPE)
    assert [codec.frame_of(d) for d in seen] == ["a", "b"]
    assert [codec.decode(d)[0] for d in seen] == [1, 2]
