"""The Foxglove bridge composed with the nodes (``grasp_graph --composed --foxglove``).

The live sim_grasp graph composed in one process, in real time, with the bridge as one more
node of that process: it takes the in-process hops through taps instead of DDS readers. A
WebSocket client of the test (the one of ``test_foxglove_bridge.py``) subscribes to every
contract topic and decodes what the composed graph published, matched by stamp with an
rclpy subscriber of the test; it starts and releases a grasp through the services
capability. A composed bridge that cannot listen leaves the other nodes running. ROS
domains 116 and 117. Its own module, so no other graph runs beside it.
"""

from __future__ import annotations

import asyncio
import json
import socket
import sys
import time

import pytest
from geometry_msgs.msg import TwistStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph import RosClient, ros_env, start_process
from test_foxglove_bridge import (
    CONTRACT_NAMES,
    EMPTY_TRIGGER_REQUEST,
    SERVICES,
    FoxgloveClient,
    bridge_readers,
    connected,
    decode,
    free_port,
    stamp_ns,
    trigger_response_decoder,
)

from grasp_bringup.demo import NOT_READY
from grasp_bringup.graph_runner import COMPOSED, FOXGLOVE, Graph, start_graph, with_foxglove
from grasp_common import contract

pytestmark = [pytest.mark.graph, pytest.mark.slow]

COMPOSED_DOMAIN = 116
NODE_DOMAIN = 117


def test_the_composed_bridge_forwards_the_composed_graphs_messages_without_dds() -> None:
    """``--composed --foxglove``: the bridge in the nodes' process, real time. A client
    subscribed to every contract topic decodes what the graph published (matched by stamp
    with an rclpy subscriber of the test); the hop topics are read through taps (no reader
    of the bridge on them); a grasp started from the client reaches hold and is released;
    the bridge's diagnostics say how many topics it takes in-process."""
    from diagnostic_msgs.msg import DiagnosticArray

    port = free_port()
    description = with_foxglove(
        Graph.load("sim_grasp").with_overrides(sets=[("gripper_sim", "object", "box1")]), port=port
    )
    handle = start_graph(description, composed=True, env=ros_env(COMPOSED_DOMAIN))
    try:
        line = handle.output_lines[COMPOSED].wait_for("Foxglove WebSocket server on", 30)
        assert line is not None, handle.output(COMPOSED)[-20:]
        with RosClient(COMPOSED_DOMAIN, name="foxglove_composed_test") as ros:
            slip = ros.subscribe(
                contract.SLIP_VELOCITY.name,
                TwistStamped,
                QoSProfile(depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT),
            )
            diagnostics = ros.subscribe("/diagnostics", DiagnosticArray, 100)
            assert slip.wait_for_count(100, 30), handle.output(COMPOSED)[-20:]
            periodic = [n for n, t in CONTRACT_NAMES.items() if t.rate_hz is not None]
            hop_topics = [
                "/" + contract.MOUSE1_POSITION.name,
                "/" + contract.FSR_FORCE.name,
                "/" + contract.GRIPPER_COMMAND.name,
                "/" + contract.SIM_SURFACE.name,
            ]

            async def scenario() -> tuple[FoxgloveClient, list[str], list[int]]:
                async with connected(port) as client:
                    await client.pump(
                        lambda: (
                            set(CONTRACT_NAMES) <= set(client.topics())
                            and len(client.services) >= 2
                        ),
                        15,
                    )
                    ids = await client.subscribe(sorted(CONTRACT_NAMES))
                    await client.pump(
                        lambda: (
                            all(len(client.messages[n]) >= 5 for n in periodic)
                            and len(client.messages["/slip/velocity"]) >= 1500
                        ),
                        20,
                    )
                    readers = [bridge_readers(ros, t) for t in hop_topics]
                    # the service calls below need no 8k messages a second in this client
                    state_id = ids[sorted(CONTRACT_NAMES).index("/grasp/state")]
                    await client.unsubscribe([i for i in ids if i != state_id])
                    response = trigger_response_decoder(client)
                    deadline = time.monotonic() + 15
                    while True:  # the supervisor refuses while its input streams start
                        answer = response(await client.call(SERVICES[0], EMPTY_TRIGGER_REQUEST))
                        if (
                            answer.success
                            or not answer.message.startswith(NOT_READY)
                            or time.monotonic() > deadline
                        ):
                            break
                        await asyncio.sleep(0.2)
                    assert answer.success, answer.message

                    def states() -> list[str]:
                        return [
                            decode(contract.GRASP_STATE, d).data
                            for _, d in client.messages["/grasp/state"]
                        ]

                    await client.pump(lambda: set(states()) & {"hold", "fault", "timeout"}, 40)
                    await client.call(SERVICES[1], EMPTY_TRIGGER_REQUEST)
                    await client.pump(lambda: states()[-1:] == ["idle"] and "hold" in states(), 15)
                    return client, states(), readers

            client, states, readers = asyncio.run(scenario())
            reports = [
                {k.key: k.value for k in s.values}
                for m in diagnostics.messages
                for s in m.status
                if s.name.endswith(FOXGLOVE)
            ]
    finally:
        codes = handle.stop()
    assert codes == {COMPOSED: 0}, handle.output(COMPOSED)[-20:]
    quiet = [n for n in periodic if not client.messages[n]]
    assert not quiet, f"no message forwarded on {quiet}"
    for name in periodic:
        for _, data in client.messages[name]:
            decode(CONTRACT_NAMES[name], data)  # every forwarded message is valid CDR
    # the values are the graph's, matched by header stamp with the test's own subscriber
    twists = {stamp_ns(m): (m.twist.linear.y, m.twist.angular.z) for m in slip.messages}
    forwarded = [decode(contract.SLIP_VELOCITY, d) for _, d in client.messages["/slip/velocity"]]
    pairs = [
        (twists[stamp_ns(m)], (m.twist.linear.y, m.twist.angular.z))
        for m in forwarded
        if stamp_ns(m) in twists
    ]
    assert len(pairs) >= 100, (len(twists), len(forwarded))
    assert all(a == b for a, b in pairs)
    # in order, once each, and none left out: every sample the test's subscriber got while
    # the client was subscribed reached the client too
    stamps = [stamp_ns(m) for m in forwarded]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    during = [t for t in twists if stamps[0] <= t <= stamps[-1]]
    missing = sorted(set(during) - set(stamps))
    assert len(during) >= 1000 and not missing, (len(during), missing[:5], len(missing))
    # log times are reception (publication) times on the system clock
    lags = [
        (log - stamp_ns(decode(contract.FSR_FORCE, d))) * 1e-9
        for log, d in client.messages["/fsr/force"]
    ]
    assert all(-0.05 < lag < 0.5 for lag in lags), (min(lags), max(lags))
    # the hop topics were read in-process: the bridge's reader node held no DDS reader on them
    assert readers == [0] * len(hop_topics), readers
    assert reports and max(int(r["in_process"]) for r in reports) >= 15, reports
    assert "closing" in states and "hold" in states and states[-1] == "idle", states


def test_a_composed_bridge_that_cannot_listen_leaves_the_other_nodes_running() -> None:
    port = free_port()

    def bridge(name: str, port: int, required: bool) -> dict:
        return {
            "name": name,
            "plugin": "grasp_bringup.foxglove_bridge:FoxgloveBridgeNode",
            "cli_args": ["--ros-args", "-r", f"__node:={name}", "-p", f"port:={port}"],
            **({} if required else {"required": False}),
        }

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        spec = {
            "nodes": [
                bridge("blocked", taken.getsockname()[1], required=False),
                bridge("viewer", port, required=True),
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

            assert asyncio.run(scenario())["name"] == "/viewer"
            assert "node 'blocked' (not required) did not start" in proc.text(), proc.text()
            assert "cannot listen on" in proc.text()
        finally:
            code = proc.stop()
    assert code == 0, proc.text()
