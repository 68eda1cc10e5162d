"""The Foxglove bridge over a real WebSocket, beside the live sim_grasp graph (DDS).

A client of the test (the ``websockets`` package, subprotocol ``foxglove.sdk.v1``) connects
to the bridge process that ``grasp_graph --foxglove`` starts (``foxglove_process``; the
graph composed, the simulator in lockstep, so the bridge dates messages on ``/clock``),
checks the advertised channels and schemas against the contract and the sample bags,
subscribes, and decodes what it receives with rosbags to the values an rclpy subscriber of
the test gets; it starts a grasp through the services capability and releases it; and it
sends bad input, which is refused while the graph runs on. ROS domains 113 and 114
(the bridge composed with the nodes: ``test_foxglove_composed.py``).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import shlex
import socket
import struct
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import websockets
from geometry_msgs.msg import TwistStamped, WrenchStamped
from mcap.reader import make_reader
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph import RosClient, ros_env, start_process, wait_for
from std_msgs.msg import String

from grasp_bringup import graph_runner
from grasp_bringup.demo import NOT_READY, experiment_overrides
from grasp_bringup.foxglove_bridge import (
    SUBPROTOCOL,
    GraphTime,
    clock_sample_ns,
    subscription_qos,
    valid_cdr_request,
)
from grasp_bringup.graph_runner import FOXGLOVE, foxglove_process, start_graph
from grasp_common import contract
from gripper_sim.objects import get_object

pytestmark = [pytest.mark.graph, pytest.mark.slow]

GRAPH_DOMAIN = 113
NODE_DOMAIN = 114
ROOT = Path(__file__).resolve().parents[1]
SAMPLE_BAG = ROOT / "bags" / "box1"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
READER_NODE = "foxglove_bridge_reader"
EMPTY_TRIGGER_REQUEST = b"\x00\x01\x00\x00\x00"  # CDR little endian, the placeholder byte
LATCHED = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
CONTRACT_NAMES = {("/" + t.name).replace("//", "/"): t for t in contract.TOPICS}
SERVICES = ("/" + contract.GRASP_START, "/" + contract.GRASP_RELEASE)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def bag_schemas() -> dict[str, bytes]:
    """Message definitions by type name, as the sample bag stores them."""
    schemas: dict[str, bytes] = {}
    for path in sorted(SAMPLE_BAG.glob("*.mcap")):
        with path.open("rb") as f:
            summary = make_reader(f).get_summary()
        schemas.update({s.name: s.data for s in summary.schemas.values()})
    return schemas


# --------------------------------------------------------------------------- the client
class ServiceCallError(Exception):
    """The server answered a service call with a failure."""


class FoxgloveClient:
    """A minimal Foxglove WebSocket protocol client: advertisements, data, service calls."""

    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.server_info: dict = {}
        self.channels: dict[int, dict] = {}
        self.services: dict[str, dict] = {}
        self.statuses: list[dict] = []
        self.messages: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
        self.times: list[int] = []
        self._subscriptions: dict[int, str] = {}
        self._next_id = 1
        self._answers: dict[int, tuple[bool, Any]] = {}

    def topics(self) -> dict[str, dict]:
        return {c["topic"]: c for c in self.channels.values()}

    async def pump(self, until: Callable[[], Any], timeout: float) -> Any:
        """Handle server frames until ``until()`` is truthy or ``timeout`` s passed."""
        deadline = time.monotonic() + timeout
        while not (done := until()):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return done
            try:
                frame = await asyncio.wait_for(self.ws.recv(), min(remaining, 0.5))
            except TimeoutError:
                continue
            self._handle(frame)
        return done

    def _handle(self, frame: str | bytes) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg["op"]
            if op == "serverInfo":
                self.server_info = msg
            elif op == "advertise":
                self.channels.update({c["id"]: c for c in msg["channels"]})
            elif op == "unadvertise":
                for cid in msg["channelIds"]:
                    self.channels.pop(cid, None)
            elif op == "advertiseServices":
                self.services.update({s["name"]: s for s in msg["services"]})
            elif op == "status":
                self.statuses.append(msg)
            elif op == "serviceCallFailure":
                self._answers[msg["callId"]] = (False, msg["message"])
            return
        opcode = frame[0]
        if opcode == 1:  # message data: subscription id, log time, payload
            sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
            topic = self._subscriptions.get(sub_id)
            if topic is not None:
                self.messages[topic].append((log_time, bytes(frame[13:])))
        elif opcode == 2:  # time
            self.times.append(struct.unpack_from("<Q", frame, 1)[0])
        elif opcode == 3:  # service call response
            _, call_id, n = struct.unpack_from("<III", frame, 1)
            self._answers[call_id] = (True, bytes(frame[13 + n :]))

    async def subscribe(self, topics: list[str]) -> list[int]:
        by_topic = {c["topic"]: cid for cid, c in self.channels.items()}
        subs = []
        for topic in topics:
            sub_id = self._next_id
            self._next_id += 1
            self._subscriptions[sub_id] = topic
            subs.append({"id": sub_id, "channelId": by_topic[topic]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        return [s["id"] for s in subs]

    async def unsubscribe(self, ids: list[int]) -> None:
        await self.ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": ids}))
        for sub_id in ids:
            self._subscriptions.pop(sub_id, None)

    async def call(
        self,
        service: str,
        payload: bytes,
        timeout: float = 10.0,
        encoding: str = "cdr",
        service_id: int | None = None,
    ) -> bytes:
        """Call ``service`` and return the response payload (ServiceCallError if refused)."""
        call_id = self._next_id
        self._next_id += 1
        sid = self.services[service]["id"] if service_id is None else service_id
        enc = encoding.encode()
        await self.ws.send(struct.pack("<BIII", 2, sid, call_id, len(enc)) + enc + payload)
        if not await self.pump(lambda: call_id in self._answers, timeout):
            raise TimeoutError(f"{service}: no answer within {timeout:g} s")
        ok, value = self._answers.pop(call_id)
        if not ok:
            raise ServiceCallError(value)
        return value


@contextlib.asynccontextmanager
async def connected(port: int, timeout: float = 20.0):
    """A connected client that has the server info and the first advertisements."""
    async with websockets.connect(
        f"ws://127.0.0.1:{port}",
        subprotocols=[SUBPROTOCOL],
        max_size=None,
        open_timeout=timeout,
        close_timeout=1,
    ) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        client = FoxgloveClient(ws)
        assert await client.pump(lambda: client.server_info, timeout)
        yield client


def trigger_response_decoder(client: FoxgloveClient) -> Callable[[bytes], Any]:
    """A decoder of Trigger responses built from the definition the server advertises."""
    service = client.services[SERVICES[0]]
    store = get_typestore(Stores.EMPTY)
    types = get_types_from_msg(service["response"]["schema"], service["response"]["schemaName"])
    store.register(types)
    (response_type,) = types
    return lambda data: store.deserialize_cdr(data, response_type)


def decode(topic: contract.Topic, data: bytes) -> Any:
    return TYPESTORE.deserialize_cdr(data, topic.type)


def stamp_ns(msg: Any) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


# --------------------------------------------------------------------------- the graph
@pytest.fixture(scope="module")
def graph():
    """The composed sim_grasp graph (lockstep, box1) with the bridge on a free port."""
    port = free_port()
    sets, _ = experiment_overrides(get_object("box1"))
    handle = start_graph(
        "sim_grasp",
        composed=True,
        env=ros_env(GRAPH_DOMAIN),
        overrides={"sets": sets},
        extra_processes=[foxglove_process(port=port)],
    )
    try:
        line = handle.output_lines[FOXGLOVE].wait_for("Foxglove WebSocket server on", 30)
        assert line is not None, handle.output(FOXGLOVE)[-20:]
        assert f"ws://127.0.0.1:{port}" in line
        with RosClient(GRAPH_DOMAIN, name="foxglove_test") as ros:
            state = ros.subscribe(contract.GRASP_STATE.name, String, LATCHED)
            assert state.wait_until(lambda m: m and m[-1].data == "idle", 30), handle.output(
                "composed"
            )[-20:]
            yield handle, port, ros
    finally:
        codes = handle.stop()
    assert codes == {"composed": 0, FOXGLOVE: 0}, (
        codes,
        handle.output("composed")[-20:],
        handle.output(FOXGLOVE)[-20:],
    )


def bridge_readers(ros: RosClient, topic: str) -> int:
    """How many subscriptions the bridge's reader node has on ``topic``."""
    return sum(
        1
        for info in ros.node.get_subscriptions_info_by_topic(topic)
        if info.node_name == READER_NODE
    )


# --------------------------------------------------------------------------- tests
def test_every_contract_topic_is_advertised_with_the_bags_definition(graph) -> None:
    _, port, _ = graph
    schemas = bag_schemas()

    async def scenario() -> FoxgloveClient:
        async with connected(port) as client:
            await client.pump(
                lambda: set(CONTRACT_NAMES) <= set(client.topics()) and client.services, 15
            )
            return client

    client = asyncio.run(scenario())
    assert {"services", "time"} <= set(client.server_info["capabilities"])
    advertised = client.topics()
    missing = sorted(set(CONTRACT_NAMES) - set(advertised))
    assert not missing, missing
    for name, topic in CONTRACT_NAMES.items():
        channel = advertised[name]
        assert channel["encoding"] == "cdr", channel
        assert channel["schemaEncoding"] == "ros2msg", channel
        assert channel["schemaName"] == topic.type, channel
        expected = (
            schemas.get(topic.type)
            or TYPESTORE.generate_msgdef(topic.type, ros_version=2)[0].encode()
        )
        assert channel["schema"].encode() == expected, name
    for name in SERVICES:
        service = client.services[name]
        assert service["type"] == "std_srvs/srv/Trigger"
        assert service["request"]["encoding"] == service["response"]["encoding"] == "cdr"
        assert "bool success" in service["response"]["schema"]


def test_subscribed_messages_decode_to_what_the_graph_published(graph) -> None:
    _, port, ros = graph
    fsr = ros.subscribe(
        contract.FSR_FORCE.name,
        WrenchStamped,
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT),
    )
    slip = ros.subscribe(
        contract.SLIP_VELOCITY.name,
        TwistStamped,
        QoSProfile(depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT),
    )
    periodic = [n for n, t in CONTRACT_NAMES.items() if t.rate_hz is not None]
    latched = [n for n, t in CONTRACT_NAMES.items() if t.qos == "transient_local"]
    # the test's own subscribers are matched and receiving before the client subscribes
    assert fsr.wait_for_count(5, 15) and slip.wait_for_count(100, 15)

    async def scenario() -> FoxgloveClient:
        async with connected(port) as client:
            await client.pump(lambda: set(CONTRACT_NAMES) <= set(client.topics()), 15)
            await client.subscribe(sorted(CONTRACT_NAMES))
            await client.pump(
                lambda: (
                    all(len(client.messages[n]) >= 5 for n in periodic)
                    and len(client.messages["/slip/velocity"]) >= 500
                ),
                20,
            )
            return client

    client = asyncio.run(scenario())
    quiet = [n for n in periodic if not client.messages[n]]
    assert not quiet, f"no message forwarded on {quiet}"
    for name in [*periodic, *latched]:
        for _, data in client.messages[name]:
            decode(CONTRACT_NAMES[name], data)  # every forwarded message is valid CDR
    # the latched supervisor state reaches the new client
    states = [decode(contract.GRASP_STATE, d).data for _, d in client.messages["/grasp/state"]]
    assert states and states[-1] == "idle", states
    # the values are the graph's: matched by header stamp with the test's own subscriber
    published = {stamp_ns(m): m.wrench.force.z for m in fsr.messages}
    forwarded = [decode(contract.FSR_FORCE, d) for _, d in client.messages["/fsr/force"]]
    pairs = [
        (published[stamp_ns(m)], m.wrench.force.z) for m in forwarded if stamp_ns(m) in published
    ]
    assert len(pairs) >= 5, (len(published), len(forwarded))
    assert all(a == b for a, b in pairs)
    twists = {stamp_ns(m): (m.twist.linear.y, m.twist.angular.z) for m in slip.messages}
    pairs = [
        (twists[stamp_ns(m)], (m.twist.linear.y, m.twist.angular.z))
        for m in (decode(contract.SLIP_VELOCITY, d) for _, d in client.messages["/slip/velocity"])
        if stamp_ns(m) in twists
    ]
    assert len(pairs) >= 100, len(pairs)
    assert all(a == b for a, b in pairs)
    # log times are reception times on the graph's (simulated) clock, like the recorder's
    lags = [
        (log - stamp_ns(decode(contract.FSR_FORCE, d))) * 1e-9
        for log, d in client.messages["/fsr/force"]
    ]
    assert all(-0.05 < lag < 1.0 for lag in lags), (min(lags), max(lags))
    # and the server's time (Foxglove's time capability) is that clock too
    last_log = client.messages["/fsr/force"][-1][0]
    assert client.times and abs(client.times[-1] - last_log) * 1e-9 < 1.0


def test_the_bridge_reads_a_topic_only_while_a_client_subscribes(graph) -> None:
    _, port, ros = graph
    topic = "/" + contract.MOUSE1_POSITION.name
    assert wait_for(lambda: bridge_readers(ros, topic) == 0, 5), "a reader left from before"

    async def scenario() -> None:
        async with connected(port) as client:
            await client.pump(lambda: topic in client.topics(), 10)
            await asyncio.sleep(1.5)  # a flush and a discovery later: still nobody reads
            assert bridge_readers(ros, topic) == 0
            ids = await client.subscribe([topic])
            assert await client.pump(lambda: bridge_readers(ros, topic) == 1, 5)
            assert await client.pump(lambda: len(client.messages[topic]) >= 10, 5)
            await client.unsubscribe(ids)
            assert await client.pump(lambda: bridge_readers(ros, topic) == 0, 5)

    asyncio.run(scenario())


def test_topics_that_appear_later_are_advertised(graph) -> None:
    _, port, ros = graph
    name = "/foxglove_test/late_topic"

    async def scenario() -> list[str]:
        async with connected(port) as client:
            assert name not in client.topics()
            pub = ros.node.create_publisher(String, name, 10)
            try:
                assert await client.pump(lambda: name in client.topics(), 5), sorted(
                    client.topics()
                )
                channel = client.topics()[name]
                assert channel["schemaName"] == "std_msgs/msg/String"
                assert (
                    channel["schema"]
                    == TYPESTORE.generate_msgdef("std_msgs/msg/String", ros_version=2)[0]
                )
                await client.subscribe([name])
                for i in range(50):
                    pub.publish(String(data=f"hello {i}"))
                    if await client.pump(lambda: client.messages[name], 0.1):
                        break
            finally:
                ros.node.destroy_publisher(pub)
            return [
                TYPESTORE.deserialize_cdr(d, "std_msgs/msg/String").data
                for _, d in client.messages[name]
            ]

    received = asyncio.run(scenario())
    assert received and all(r.startswith("hello ") for r in received), received


def test_bad_client_input_is_refused_and_the_graph_runs_on(graph) -> None:
    handle, port, ros = graph
    state = ros.subscribe(contract.GRASP_STATE.name, String, LATCHED)

    async def scenario() -> FoxgloveClient:
        async with connected(port) as client:
            await client.pump(lambda: client.services, 10)
            await client.ws.send(
                json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 999999}]})
            )
            await client.ws.send("{not json")
            await client.ws.send(json.dumps({"op": "noSuchOperation"}))
            await client.ws.send(b"\x7f\x00\x01")  # unknown binary opcode
            await client.ws.send(
                json.dumps(
                    {  # publishing is not a capability of the server
                        "op": "advertise",
                        "channels": [
                            {
                                "id": 5,
                                "topic": "/gripper/command",
                                "encoding": "cdr",
                                "schemaName": "geometry_msgs/msg/TwistStamped",
                            }
                        ],
                    }
                )
            )
            await client.ws.send(struct.pack("<BI", 1, 5) + b"\x00\x01\x00\x00")
            assert await client.pump(lambda: len(client.statuses) >= 6, 5), client.statuses
            with pytest.raises(ServiceCallError, match="CDR"):  # malformed request: not sent
                await client.call(SERVICES[0], b"\xff\xfe", timeout=5)
            with pytest.raises(ServiceCallError, match="encoding"):
                await client.call(SERVICES[0], EMPTY_TRIGGER_REQUEST, encoding="json", timeout=5)
            with pytest.raises(ServiceCallError, match="Unknown service"):
                await client.call(SERVICES[0], EMPTY_TRIGGER_REQUEST, service_id=999999, timeout=5)
            # the connection still works: subscribe and receive
            await client.subscribe(["/" + contract.FSR_FORCE.name])
            assert await client.pump(lambda: client.messages["/fsr/force"], 5)
            return client

    client = asyncio.run(scenario())
    refusals = [s["message"] for s in client.statuses]
    assert all(s["level"] == 2 for s in client.statuses), client.statuses  # errors
    for reason in (
        "Unknown channel ID: 999999",
        "Invalid message: key must be a string",
        "unknown variant `noSuchOperation`",
        "Unknown binary opcode 127",
        "clientPublish",
        "Unknown channel ID: 5",
    ):
        assert any(reason in r for r in refusals), (reason, refusals)
    assert handle.alive(), handle.output(FOXGLOVE)[-20:]
    assert state.wait_for_count(1, 10), "no grasp/state"
    time.sleep(0.5)  # had a refused request reached the supervisor, it would be closing now
    assert [m.data for m in state.messages] == ["idle"]


def test_a_grasp_started_from_the_client_reaches_hold_and_releases(graph) -> None:
    _, port, _ = graph
    state_topic = "/" + contract.GRASP_STATE.name

    async def scenario() -> tuple[list[str], list[str]]:
        async with connected(port) as client:
            await client.pump(
                lambda: len(client.services) >= 2 and state_topic in client.topics(), 10
            )
            service = client.services[SERVICES[0]]
            store = get_typestore(Stores.EMPTY)  # decode with the advertised definitions
            types = get_types_from_msg(
                service["response"]["schema"], service["response"]["schemaName"]
            )
            store.register(types)
            (response_type,) = types

            def response(data: bytes) -> Any:
                return store.deserialize_cdr(data, response_type)

            await client.subscribe([state_topic])

            def states() -> list[str]:
                return [
                    decode(contract.GRASP_STATE, d).data for _, d in client.messages[state_topic]
                ]

            answers = []
            deadline = time.monotonic() + 15
            while True:  # the supervisor refuses while its input streams start
                answer = response(await client.call(SERVICES[0], EMPTY_TRIGGER_REQUEST))
                answers.append(answer.message)
                if (
                    answer.success
                    or not answer.message.startswith(NOT_READY)
                    or time.monotonic() > deadline
                ):
                    break
                await asyncio.sleep(0.2)
            assert answer.success, answers
            await client.pump(lambda: set(states()) & {"hold", "fault", "timeout"}, 40)
            before = states()
            answer = response(await client.call(SERVICES[1], EMPTY_TRIGGER_REQUEST))
            assert answer.success, answer.message
            await client.pump(lambda: states()[len(before) :][-1:] == ["idle"], 15)
            return before, states()

    before, after = asyncio.run(scenario())
    assert "closing" in before and before[-1] == "hold", before
    assert after[len(before) :][-1] == "idle", after


# --------------------------------------------------------------------------- no graph
def test_grasp_graph_runs_the_bridge_with_foxglove(capsys) -> None:
    port = free_port()
    # one process per node: the bridge is a process of its own, at niceness 10
    assert (
        graph_runner.main(["sim_grasp", "--foxglove", "--foxglove-port", str(port), "--dry-run"])
        == 0
    )
    out = capsys.readouterr().out
    bridge = [line for line in out.splitlines() if "foxglove_bridge --ros-args" in line]
    assert len(bridge) == 1, out
    assert f"-p port:={port}" in bridge[0] and "-p nice:=10" in bridge[0]
    assert "# foxglove_bridge (not required)" in out
    # composed: the bridge is one more node of the composed process, not required, nice 0
    assert (
        graph_runner.main(
            ["sim_grasp", "--composed", "--foxglove", "--foxglove-port", str(port), "--dry-run"]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "foxglove_bridge --ros-args" not in out and "# foxglove_bridge" not in out
    spec = json.loads(shlex.split(out.splitlines()[1])[-1])
    (node,) = [n for n in spec["nodes"] if n["name"] == FOXGLOVE]
    assert node["required"] is False
    assert node["plugin"] == "grasp_bringup.foxglove_bridge:FoxgloveBridgeNode"
    assert f"port:={port}" in node["cli_args"] and not any(
        a.startswith("nice:=") for a in node["cli_args"]
    )
    assert all(n.get("required", True) for n in spec["nodes"] if n["name"] != FOXGLOVE)
    assert graph_runner.main(["sim_grasp", "--dry-run"]) == 0
    assert "foxglove_bridge" not in capsys.readouterr().out
    assert graph_runner.main(["sim_grasp", "--foxglove-port", "9000", "--dry-run"]) == 2
    assert "--foxglove-port needs --foxglove" in capsys.readouterr().err


def test_bad_parameters_and_a_taken_port_exit_2_with_a_reason() -> None:
    env = ros_env(NODE_DOMAIN)
    exe = foxglove_process().cmd[0]
    proc = start_process([exe, "--ros-args", "-p", "port:=70000"], env)
    assert proc.wait(20) == 2, proc.text()
    assert "'port'" in proc.text() and "Traceback" not in proc.text()
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = start_process([exe, "--ros-args", "-p", f"port:={port}"], env)
        assert proc.wait(20) == 2, proc.text()
    assert f"cannot listen on 127.0.0.1:{port}" in proc.text(), proc.text()


def test_the_bridge_composes_as_a_plugin() -> None:
    port = free_port()
    spec = {
        "nodes": [
            {
                "name": "viewer",
                "plugin": "grasp_bringup.foxglove_bridge:FoxgloveBridgeNode",
                "cli_args": ["--ros-args", "-r", "__node:=viewer", "-p", f"port:={port}"],
            }
        ]
    }
    proc = start_process(
        [sys.executable, "-m", "grasp_bringup.composed", json.dumps(spec)], ros_env(NODE_DOMAIN)
    )
    try:
        assert proc.wait_for_output("Foxglove WebSocket server on", 20), proc.text()

        async def scenario() -> dict:
            async with connected(port) as client:
                return client.server_info

        info = asyncio.run(scenario())
        assert info["name"] == "/viewer"
    finally:
        code = proc.stop()
    assert code == 0, proc.text()


def test_graph_time_dates_a_message_by_the_last_clock_sample_before_it() -> None:
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    data = serialize_message(Clock(clock=Time(sec=12, nanosec=345)))
    assert clock_sample_ns(data) == 12_000_000_345
    assert clock_sample_ns(data[:8]) is None
    graph_time = GraphTime()
    assert not graph_time and graph_time.at(5) == 0
    graph_time.update([(100, 7_000), (200, 8_000)])  # (arrival, graph time)
    assert [graph_time.at(t) for t in (50, 100, 150, 200, 250)] == [
        7_000,
        7_000,
        7_000,
        8_000,
        8_000,
    ]
    graph_time.update([(300, 9_000)])  # the newest older sample still dates earlier arrivals
    assert (graph_time.at(250), graph_time.at(300), graph_time.latest) == (8_000, 9_000, 9_000)


def test_requests_must_be_cdr_and_readers_match_their_publishers() -> None:
    from types import SimpleNamespace

    assert valid_cdr_request(EMPTY_TRIGGER_REQUEST)
    assert not valid_cdr_request(b"\x00\x01\x00")
    assert not valid_cdr_request(b"{}\x00\x00\x00")

    def publisher(reliability, durability):
        return SimpleNamespace(
            qos_profile=SimpleNamespace(reliability=reliability, durability=durability)
        )

    state = publisher(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    stream = publisher(ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    latched, qos = subscription_qos([state], 10)
    assert latched and qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
    for publishers in ([state, stream], [stream], []):
        latched, qos = subscription_qos(publishers, 10)
        assert not latched and qos.reliability == ReliabilityPolicy.BEST_EFFORT


def test_every_bridge_parameter_is_documented() -> None:
    from grasp_bringup.foxglove_bridge import FoxgloveBridgeNode

    doc = (ROOT / "docs" / "foxglove.md").read_text()
    rows = {line.split("|")[1].strip(): line for line in doc.splitlines() if line.startswith("| `")}
    for spec in FoxgloveBridgeNode.PARAMS:
        row = rows.get(f"`{spec.name}`")
        assert row is not None, f"{spec.name} is not in docs/foxglove.md"
        assert f"`{spec.default!r}`" in row and spec.description in row, row
