"""The main job: ``grasp_demo`` as ``make demo`` runs it, a real graph in real time.

One run of the executable with the Makefile's options (box1, recorded to a zstd MCAP bag,
the Foxglove bridge composed with the nodes) on a private domain and a free port: while it
runs it prints where to point Foxglove, and a Foxglove client connected there sees the
graph's topics; it exits 0 after hold and release, prints its summary, and leaves the
figure, the JSON summary and a bag that an independent MCAP reader opens and that holds
the run's states. A bridge that cannot start (its port taken) is reported and the demo goes
on without it (the demo's own report, on a composed graph whose bridge's port is taken).
"""

from __future__ import annotations

import asyncio
import json
import re
import socket
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore
from rosgraph import ros_env, running, start_process
from test_foxglove_bridge import connected, free_port

from grasp_bringup import demo
from grasp_bringup.graph_runner import COMPOSED, Graph, start_graph, with_foxglove
from grasp_common import contract

pytestmark = [pytest.mark.graph, pytest.mark.slow]

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
DEMO = str(Path(sys.executable).parent / "grasp_demo")
RUN_S = 120.0  # the longest the demo may take here (it takes about 20 s)


def test_make_demo_grasps_records_and_says_where_foxglove_listens(
    tmp_path: Path, domain_id: int
) -> None:
    port = free_port()
    out, bag = tmp_path / "demo", tmp_path / "demo" / "bag"
    cmd = [DEMO, "--object", "box1", "--out", out, "--record", bag, "--record-zstd"]
    proc = start_process([*cmd, "--foxglove", "--foxglove-port", str(port)], ros_env(domain_id))
    with running(proc):
        said = proc.wait_for_output("Foxglove: open a connection to ws://", 60)
        assert said is not None, proc.text()[-3000:]
        assert f"ws://127.0.0.1:{port} " in said and "grasp.json" in said, said

        async def topics_seen() -> set[str]:
            async with connected(port) as client:
                wanted = "/" + contract.SLIP_VELOCITY.name
                await client.pump(lambda: wanted in client.topics(), 20)
                return set(client.topics())

        seen = asyncio.run(topics_seen())
        assert "/" + contract.SLIP_VELOCITY.name in seen, seen
        assert "/" + contract.GRASP_STATE.name in seen, seen
        assert proc.wait(RUN_S) == 0, proc.text()[-3000:]
    text = proc.text()
    assert "grasp/start -> " in text and "grasp/release -> " in text, text[-3000:]
    summary = json.loads((out / "grasp_box1.json").read_text())
    assert summary["outcome"] == "held_adaptively", summary
    assert (out / "grasp_box1.png").stat().st_size > 10_000
    files = sorted(bag.glob("*.mcap"))
    assert len(files) == 1, files
    with files[0].open("rb") as f:
        states = [
            TYPESTORE.deserialize_cdr(message.data, "std_msgs/msg/String").data
            for _, _, message in make_reader(f).iter_messages(
                topics=["/" + contract.GRASP_STATE.name]
            )
        ]
    assert states[0] == "idle" and "hold" in states and states[-1] == "idle", states


def test_a_bridge_that_cannot_start_is_reported_and_the_demo_goes_on(
    capsys, domain_id: int
) -> None:
    """The demo's report of a composed bridge whose port is taken: at once, on stderr."""
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        description = with_foxglove(Graph.load("sim_grasp"), port=port)
        with start_graph(description, composed=True, env=ros_env(domain_id)) as graph:
            t0 = time.monotonic()
            demo._say_where_foxglove(graph, COMPOSED, port)
            waited = time.monotonic() - t0
            assert graph.alive(COMPOSED), graph.output(COMPOSED)[-20:]
    err = capsys.readouterr().err
    assert re.search(r"bridge is not running; the demo goes on without it: .*did not start", err), (
        err
    )
    assert waited < demo.BRIDGE_START_S, waited
