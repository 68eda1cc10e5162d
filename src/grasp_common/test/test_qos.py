"""The contract's QoS profiles: every topic gets its named profile, grasp/event its history."""

from __future__ import annotations

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from grasp_common import contract
from grasp_common.qos import BY_NAME, for_topic

# rclpy's QoS classes; no node, no DDS.
pytestmark = pytest.mark.ros


def test_grasp_event_is_latched_with_the_contract_history() -> None:
    profile = for_topic(contract.GRASP_EVENT)
    assert contract.GRASP_EVENT.depth == contract.EVENT_HISTORY == 10
    assert profile.depth == contract.EVENT_HISTORY
    assert profile.history == HistoryPolicy.KEEP_LAST
    assert profile.reliability == ReliabilityPolicy.RELIABLE
    assert profile.durability == DurabilityPolicy.TRANSIENT_LOCAL


@pytest.mark.parametrize(
    "topic", [t for t in contract.TOPICS if t.depth is None], ids=lambda t: t.name
)
def test_a_topic_without_its_own_depth_gets_the_named_profile(topic) -> None:
    assert for_topic(topic) is BY_NAME[topic.qos]


def test_grasp_state_readers_still_get_only_the_newest_state() -> None:
    assert contract.GRASP_STATE.depth is None
    assert for_topic(contract.GRASP_STATE).depth == 1


# --------------------------------------------------------------------------- profiles, overrides
def test_streams_are_offered_reliable_and_read_best_effort_by_the_graph() -> None:
    from grasp_common.qos import SENSOR_DATA, STREAM, reader_for

    streams = [t for t in (*contract.TOPICS, *contract.EXTRA_TOPICS) if t.qos == "stream"]
    assert len(streams) >= 18
    for topic in streams:
        assert for_topic(topic) is STREAM
        assert reader_for(topic) is SENSOR_DATA
    assert STREAM.reliability == ReliabilityPolicy.RELIABLE
    assert STREAM.durability == DurabilityPolicy.VOLATILE
    assert SENSOR_DATA.reliability == ReliabilityPolicy.BEST_EFFORT
    # every publisher offers reliable: rclpy's default reader profile matches each one
    from rclpy.qos import QoSProfile

    from grasp_common.qos import compatible

    for topic in (*contract.TOPICS, *contract.EXTRA_TOPICS):
        assert compatible(for_topic(topic), QoSProfile(depth=10)), topic.name
        assert compatible(for_topic(topic), reader_for(topic)), topic.name


@pytest.fixture
def nodes(monkeypatch):
    import rclpy
    from rclpy.context import Context

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = Context()
    rclpy.init(args=[], context=ctx)
    made = []

    def make(name: str, **overrides):
        from rclpy.parameter import Parameter

        node = rclpy.create_node(
            name,
            context=ctx,
            start_parameter_services=False,
            parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
        )
        made.append(node)
        return node

    yield make
    from grasp_common.runtime import LatestSample

    for node in made:
        LatestSample.close(node)
        node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _wait(predicate, timeout: float = 5.0) -> bool:
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


def test_a_hop_publisher_counts_only_the_local_readers_its_overridden_qos_matches(nodes) -> None:
    """A hop publisher made best effort by a parameter does not match its in-process
    subscriber's reliable DDS reader; a best-effort reader elsewhere must still get data."""
    from grasp_common import hops
    from grasp_common.qos import RELIABLE, SENSOR_DATA
    from grasp_common.runtime import LatestSample

    topic, kind = "/qos_test/hop", "geometry_msgs/msg/PointStamped"
    writer = nodes("hop_writer", **{f"qos_overrides.{topic}.publisher.reliability": "best_effort"})
    pub = hops.StampedPublisher(writer, kind, topic, RELIABLE)
    assert pub.publisher.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    local = nodes("hop_local")
    got: list[int] = []
    hops.stamped_subscription(local, kind, topic, RELIABLE, lambda ns, _v: got.append(ns))
    remote = nodes("hop_remote")
    from geometry_msgs.msg import PointStamped

    sample = LatestSample(remote, PointStamped, topic, SENSOR_DATA)
    assert _wait(lambda: pub.publisher.get_subscription_count() >= 1)
    assert _wait(pub.has_remote_readers, 1.0)  # the reliable local reader is not counted
    pub.publish(1_000, (1.0, 2.0, 3.0))
    assert got == [1_000]  # in-process: delivered directly
    assert _wait(lambda: sample.take() is not None)
