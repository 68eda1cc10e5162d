"""The supervisor's word in-process: a text topic and a service between composed nodes."""

from __future__ import annotations

import gc
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_common import inprocess
from grasp_common.qos import SERVICE, STATE_PUBLISHER, TRANSIENT_LOCAL

pytestmark = pytest.mark.ros


@pytest.fixture
def nodes(monkeypatch):
    """Two nodes on one context of their own, spun by one executor."""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = Context()
    rclpy.init(args=[], context=context, domain_id=211)
    a = Node("inprocess_a", context=context, start_parameter_services=False)
    b = Node("inprocess_b", context=context, start_parameter_services=False)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(a)
    executor.add_node(b)
    yield a, b, executor
    executor.shutdown()
    inprocess.close(a)
    inprocess.close(b)
    a.destroy_node()
    b.destroy_node()
    rclpy.try_shutdown(context=context)


def spin_for(executor, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)


def test_a_text_reaches_a_local_subscriber_at_once_and_its_dds_copy_is_skipped(nodes) -> None:
    a, b, executor = nodes
    got: list[str] = []
    receiver = inprocess.text_subscription(b, "state", TRANSIENT_LOCAL, got.append)
    pub = inprocess.TextPublisher(a, "state", STATE_PUBLISHER)
    pub.publish("closing")
    pub.publish("lifting")
    assert got == ["closing", "lifting"]  # inside publish, before any spin
    spin_for(executor, 1.0)
    assert got == ["closing", "lifting"]  # the DDS copies were recognised
    # a depth-1 reader may have kept the newest copy only: one or both came
    assert receiver.skipped in (1, 2)
    assert not receiver.echoes


def test_a_copy_the_readers_history_dropped_is_forgotten_with_the_next(nodes) -> None:
    _, b, _ = nodes
    got: list[str] = []
    receiver = inprocess.text_subscription(b, "state", TRANSIENT_LOCAL, got.append)
    for text in ("closing", "lifting", "regrasp"):
        receiver.local(text)
    receiver.dds(String(data="regrasp"))  # the copies of the first two never came
    assert got == ["closing", "lifting", "regrasp"]
    assert not receiver.echoes
    receiver.dds(String(data="closing"))  # now from another writer
    assert got == ["closing", "lifting", "regrasp", "closing"]


def test_another_publishers_text_still_arrives_over_dds(nodes) -> None:
    a, b, executor = nodes
    got: list[str] = []
    inprocess.text_subscription(b, "state", TRANSIENT_LOCAL, got.append)
    local = inprocess.TextPublisher(a, "state", STATE_PUBLISHER)
    plain = a.create_publisher(String, "state", STATE_PUBLISHER)  # not in-process
    local.publish("hold")
    plain.publish(String(data="fault"))
    spin_for(executor, 1.0)
    assert got == ["hold", "fault"]


def test_a_local_service_is_called_directly_and_still_serves_dds(nodes) -> None:
    a, b, executor = nodes
    calls: list[str] = []

    def on_lift(_req, resp):
        calls.append("lift")
        resp.success, resp.message = True, "lift started"
        return resp

    inprocess.local_service(a, Trigger, "sim/lift", on_lift, SERVICE)
    resp = inprocess.call_local(b, Trigger, "sim/lift", Trigger.Request())
    assert resp is not None and resp.success and resp.message == "lift started"
    assert calls == ["lift"]
    assert inprocess.call_local(b, Trigger, "sim/other", Trigger.Request()) is None
    client = b.create_client(Trigger, "sim/lift", qos_profile=SERVICE)
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.result() is not None and future.result().success
    assert calls == ["lift", "lift"]
    inprocess.close(a)
    assert inprocess.call_local(b, Trigger, "sim/lift", Trigger.Request()) is None


class _Sim(Node):
    def __init__(self, context) -> None:
        super().__init__("inprocess_sim", context=context, start_parameter_services=False)
        inprocess.local_service(self, Trigger, "sim/lift", self.on_lift, SERVICE)

    def on_lift(self, _req, resp):
        resp.success = True
        return resp


def test_a_node_that_is_gone_serves_nothing(nodes) -> None:
    _, b, _ = nodes
    sim = _Sim(b.context)
    assert inprocess.call_local(b, Trigger, "sim/lift", Trigger.Request()).success
    sim.destroy_node()
    del sim
    gc.collect()
    assert inprocess.call_local(b, Trigger, "sim/lift", Trigger.Request()) is None
