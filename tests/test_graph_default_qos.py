"""Every contract topic reaches a reader with rclpy's default QoS, live.

``grasp_graph sim_grasp`` (composed, real time) runs in the namespace ``left`` with
``frame_prefix: left/`` for every node, as a second gripper beside another would. A client
of the test process subscribes to every topic of ``contract.TOPICS`` and the two internal
links of the simulated gripper with ``QoSProfile(depth=10)`` (reliable, volatile: what a
ROS user writes without thinking about QoS), asks for ``sim/reset`` (``sim/object`` is
published again) and ``grasp/start`` (``grasp/state`` and ``grasp/event`` change), and must
receive at least one message on each. It also checks that the graph lists its seven nodes
and no other, that every stamped message carries the prefixed frame, and that a QoS
override given as a parameter (``sim/object`` made volatile) is what the publisher offers.

Readers are :class:`grasp_common.runtime.LatestSample` (taken every 50 ms), so the 1 kHz
streams cost no callback per message in the test process.
"""

from __future__ import annotations

import importlib
import time
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph import RosClient, ros_env
from std_srvs.srv import Trigger

from grasp_bringup.demo import start_when_ready
from grasp_bringup.graph_runner import start_graph
from grasp_common import contract
from grasp_common.runtime import LatestSample

pytestmark = [pytest.mark.graph, pytest.mark.slow]

NAMESPACE = "left"
PREFIX = "left/"
NODES = (
    "gripper_sim",
    "gripper_driver",
    "fsr_driver",
    "slip_sensor",
    "slip_filter",
    "grasp_controller",
    "grasp_supervisor",
)
TOPICS = (*contract.TOPICS, contract.SIM_GRIPPER_STATE, contract.SIM_VELOCITY_COMMAND)
DEFAULT_QOS = QoSProfile(depth=10)
OBJECT_OVERRIDE = f"qos_overrides./{NAMESPACE}/{contract.SIM_OBJECT.name}.publisher.durability"
TIMEOUT_S = 40.0


def message_class(type_name: str) -> type:
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def resolved(name: str) -> str:
    return name if name.startswith("/") else f"/{NAMESPACE}/{name}"


def _domain_id(request: pytest.FixtureRequest) -> int:
    conftest = request.config.pluginmanager.get_plugin(str(Path(__file__).with_name("conftest.py")))
    return conftest.next_domain_id()


def test_a_default_qos_reader_receives_every_contract_topic(request: pytest.FixtureRequest) -> None:
    assert DEFAULT_QOS.reliability == ReliabilityPolicy.RELIABLE
    assert DEFAULT_QOS.durability == DurabilityPolicy.VOLATILE
    domain = _domain_id(request)
    sets = [("*", "frame_prefix", PREFIX), ("gripper_sim", OBJECT_OVERRIDE, "volatile")]
    graph = start_graph(
        "sim_grasp",
        composed=True,
        env=ros_env(domain),
        overrides={"namespace": NAMESPACE, "sets": sets},
    )
    first: dict[str, object] = {}
    try:
        with RosClient(domain, "default_qos_client") as client:
            node = client.node
            readers = {
                t.name: LatestSample(
                    node, message_class(t.type), resolved(t.name), DEFAULT_QOS, overrides=False
                )
                for t in TOPICS
            }

            def poll() -> None:
                for name, reader in readers.items():
                    msg = reader.take()
                    if msg is not None and name not in first:
                        first[name] = msg

            def wait(predicate, timeout: float) -> bool:
                deadline = time.monotonic() + timeout
                while time.monotonic() < deadline:
                    poll()
                    if predicate():
                        return True
                    time.sleep(0.05)
                poll()
                return predicate()

            streams = [t.name for t in TOPICS if t.rate_hz is not None]
            up = wait(lambda: all(n in first for n in streams), TIMEOUT_S)
            assert up, (
                "streams missing",
                sorted(set(streams) - set(first)),
                graph.output("composed")[-20:],
            )
            reset = client.call(Trigger, resolved(contract.SIM_RESET), timeout=10.0)
            assert reset.success, reset.message
            start = start_when_ready(
                lambda: client.call(Trigger, resolved(contract.GRASP_START), timeout=10.0)
            )
            assert start.success, start.message
            got_all = wait(lambda: len(first) == len(TOPICS), 10.0)
            names = sorted(node.get_node_names())
            offered_object = node.get_publishers_info_by_topic(resolved(contract.SIM_OBJECT.name))
            offered = {t.name: node.get_publishers_info_by_topic(resolved(t.name)) for t in TOPICS}
            client.call(Trigger, resolved(contract.GRASP_RELEASE), timeout=10.0)
            LatestSample.close(node)
    finally:
        codes = graph.stop()
    assert got_all, (
        "nothing received by a default reader on",
        sorted({t.name for t in TOPICS} - set(first)),
    )
    # no helper node: the graph's seven and the client
    assert names == sorted((*NODES, "default_qos_client")), names
    for name, infos in offered.items():
        assert infos, name
        assert all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos), name
    # the override given as a parameter is what the publisher offers
    assert [i.qos_profile.durability for i in offered_object] == [DurabilityPolicy.VOLATILE]
    frames = {
        name: msg.header.frame_id
        for name, msg in first.items()
        if hasattr(msg, "header") and name != contract.DIAGNOSTICS.name
    }
    assert len(frames) >= 17, frames
    assert all(f.startswith(PREFIX) and len(f) > len(PREFIX) for f in frames.values()), frames
    assert codes == {"composed": 0}, codes
