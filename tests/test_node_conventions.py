"""ROS conventions of the graph's nodes, in this process: reliable publishers, QoS override
parameters, frame ids from parameters, no helper nodes.

Each node is built on its own rclpy context (private domain, localhost); nothing else runs.
What a node offers is read back from DDS discovery (``get_publishers_info_by_topic``), and
a frame id from a message received over DDS.
"""

from __future__ import annotations

import time

import pytest
import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from adaptive_grasp.controller_node import GraspControllerNode
from adaptive_grasp.supervisor_node import GraspSupervisorNode
from fsr_driver.driver_node import FsrDriverNode
from grasp_common import contract
from grasp_common.hops import StampedPublisher
from grasp_common.params import ParameterError
from grasp_common.qos import for_topic
from grasp_common.runtime import LatestSample
from gripper_sim.driver_node import GripperDriverNode
from gripper_sim.sim_node import GripperSimNode
from slip_sensor.filter_node import SlipFilterNode
from slip_sensor.sensor_node import SlipSensorNode

pytestmark = pytest.mark.ros

NODES = (
    GripperSimNode,
    GripperDriverNode,
    FsrDriverNode,
    SlipSensorNode,
    SlipFilterNode,
    GraspControllerNode,
    GraspSupervisorNode,
)
BY_NAME = {t.name: t for t in (*contract.TOPICS, *contract.EXTRA_TOPICS)}


@pytest.fixture
def context(domain_id: int):
    ctx = Context()
    rclpy.init(args=[], context=ctx, domain_id=domain_id)
    made: list = []
    yield ctx, made
    for node in made:
        close = getattr(node, "close", None)
        if close is not None:
            close()
        node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _make(context, node_class, **params):
    ctx, made = context
    node = node_class(
        context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
    )
    made.append(node)
    return node


def _wait(predicate, timeout: float = 5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.01)
    return predicate()


def _offered(node, name: str):
    """The QoS profiles the publishers of ``name`` offer, as discovery reports them."""
    resolved = node.resolve_topic_name(name)
    return [
        i.qos_profile
        for i in node.get_publishers_info_by_topic(resolved)
        if i.node_name == node.get_name()
    ]


@pytest.mark.parametrize("node_class", NODES, ids=lambda c: c.__name__)
def test_every_publisher_is_reliable_and_offers_the_contract_profile(context, node_class) -> None:
    node = _make(context, node_class)
    published = {node.resolve_topic_name(p.topic_name): p for p in node.publishers}
    checked = 0
    for resolved, publisher in published.items():
        if resolved in ("/rosout", "/parameter_events"):
            continue
        # every publisher the graph makes: a default reader (reliable, volatile) matches it
        assert publisher.qos_profile.reliability == ReliabilityPolicy.RELIABLE, resolved
        topic = BY_NAME.get(resolved.lstrip("/")) or BY_NAME.get(resolved)
        assert topic is not None, f"{resolved} is not in the contract"
        want = for_topic(topic)
        for offered in _offered(node, resolved):
            assert offered.reliability == want.reliability, resolved
            assert offered.durability == want.durability, resolved
        checked += 1
    assert checked >= 2  # /diagnostics and at least one stream or latched topic


def test_a_stream_publisher_takes_its_qos_from_override_parameters(context) -> None:
    prefix = "qos_overrides./fsr/force.publisher"
    node = _make(
        context, FsrDriverNode, **{f"{prefix}.reliability": "best_effort", f"{prefix}.depth": 1}
    )
    (offered,) = _offered(node, contract.FSR_FORCE.name)
    assert offered.reliability == ReliabilityPolicy.BEST_EFFORT
    assert node._pub.publisher.qos_profile.depth == 1
    assert node.get_parameter(f"{prefix}.durability").value == "volatile"
    assert node.describe_parameter(f"{prefix}.reliability").read_only
    # the contract's shared profile is not what rclpy modified
    assert for_topic(contract.FSR_FORCE).reliability == ReliabilityPolicy.RELIABLE
    # without overrides, the same node offers the contract's profile
    other = _make(context, FsrDriverNode)
    assert other.get_parameter(f"{prefix}.reliability").value == "reliable"


def test_latched_publishers_and_subscriptions_take_override_parameters(context) -> None:
    supervisor = _make(
        context,
        GraspSupervisorNode,
        **{
            "qos_overrides./grasp/event.publisher.depth": 3,
            "qos_overrides./fsr/force.subscription.reliability": "reliable",
        },
    )
    (event,) = [p for p in supervisor.publishers if p.topic_name == "/grasp/event"]
    assert event.qos_profile.depth == 3
    assert event.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    (fsr,) = [s for s in supervisor.subscriptions if s.topic_name == "/fsr/force"]
    assert fsr.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    controller = _make(
        context, GraspControllerNode, **{"qos_overrides./grasp/state.subscription.depth": 4}
    )
    (state,) = [s for s in controller.subscriptions if s.topic_name == "/grasp/state"]
    assert state.qos_profile.depth == 4
    # a reader no executor spins (LatestSample) declares its overrides too
    sim = _make(context, GripperSimNode)
    assert (
        sim.get_parameter(
            "qos_overrides./sim/gripper/velocity_command.subscription.reliability"
        ).value
        == "best_effort"
    )
    assert (
        sim.get_parameter("qos_overrides./sim/gripper/state.publisher.reliability").value
        == "reliable"
    )


def test_a_node_with_override_parameters_of_another_type_fails_to_start(context) -> None:
    with pytest.raises(Exception, match="reliability"):
        _make(
            context,
            FsrDriverNode,
            **{"qos_overrides./fsr/force.publisher.reliability": "sometimes"},
        )


def test_no_helper_nodes_in_the_graph(context) -> None:
    nodes = [_make(context, c) for c in NODES]
    names = _wait(lambda: (n := nodes[0].get_node_names()) and len(n) >= len(NODES) and n)
    assert sorted(names) == sorted(n.get_name() for n in nodes), names


def test_frame_ids_come_from_the_parameters(context) -> None:
    filt = _make(context, SlipFilterNode, frame_prefix="left/", frame_id="finger_a")
    assert {p.codec.frame_id for p in (filt._pub_vel, filt._pub_slow, filt._pub_dist)} == {
        "left/finger_a"
    }
    sim = _make(context, GripperSimNode, frame_prefix="left/")
    assert sim._pub_fsr.codec.frame_id == sim._pub_force.codec.frame_id == "left/fsr_finger"
    assert sim._pub_surface.codec.frame_id == "left/slip_finger"
    assert sim._pub_state.codec.frame_id == "left/gripper"
    driver = _make(context, GripperDriverNode, frame_prefix="left/")
    assert driver._js.header.frame_id == "left/gripper"
    assert driver.backend._pub.codec.frame_id == "left/gripper"
    assert _make(context, FsrDriverNode, frame_id="pad")._pub.codec.frame_id == "pad"
    sensor = _make(context, SlipSensorNode, frame_prefix="r_")
    assert sensor._pub1.codec.frame_id == sensor._pub2.codec.frame_id == "r_slip_finger"
    ctrl = _make(context, GraspControllerNode, frame_prefix="left/")
    assert ctrl._pub_cmd.codec.frame_id == ctrl._pub_est.codec.frame_id == "left/gripper"


def test_a_stamped_message_over_dds_carries_the_frame_parameters(context) -> None:
    """slip_filter fed in-process, read over DDS by a default (reliable) reader."""
    ctx, made = context
    filt = _make(context, SlipFilterNode, frame_prefix="left/", frame_id="finger_a")
    probe = rclpy.create_node("probe", context=ctx, start_parameter_services=False)
    made.append(probe)
    reader = LatestSample(probe, TwistStamped, contract.SLIP_VELOCITY.name, QoSProfile(depth=10))
    mice = [
        StampedPublisher(probe, t.type, t.name, for_topic(t))
        for t in (contract.MOUSE1_POSITION, contract.MOUSE2_POSITION)
    ]
    assert _wait(lambda: filt._pub_vel.publisher.get_subscription_count() >= 1)
    got = None
    for k in range(200):
        stamp = time.time_ns()
        for mouse in mice:
            mouse.publish(stamp, (0.0, 1e-5 * k, 0.0))
        time.sleep(0.002)
        got = got or reader.take()
        if got is not None:
            break
    got = got or _wait(reader.take, 2.0)
    assert got is not None, "no slip/velocity over DDS"
    assert got.header.frame_id == "left/finger_a"


@pytest.mark.parametrize(
    "params", [{"frame_id": ""}, {"frame_prefix": "/left/"}, {"frame_id": "a b"}]
)
def test_an_invalid_frame_id_is_a_parameter_error(context, params) -> None:
    with pytest.raises(ParameterError, match="frame"):
        _make(context, FsrDriverNode, **params)
