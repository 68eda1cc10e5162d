"""A paused graph process is not a stale stream (live sim_grasp graph, composed, box1).

A virtual machine whose host deschedules it, or a process the kernel does not run for a
while, stops every node of the process at once, possibly right after the simulator's step
and before the other nodes' periodic checks. The test grasps box1 to HOLD, then stops the
composed process (SIGSTOP) 30 times for 130 ms each (longer than the supervisor's
``stale_s`` of 100 ms), 0.25-0.5 s apart, and continues it (SIGCONT). The grasp must stay
in HOLD: no transition at all. The supervisor holds back its first timer run after such a
gap (``self_stalls``); without that, 2 of 88 such pauses faulted the grasp ("force stream
stale (136-147 ms without a sample)"): the supervisor's timer ran after the pause before
the simulator's next step. The driver's watchdog trips are printed: after a pause that
comes between a command and its check it may stop the fingers until the next command,
as it should.
"""

from __future__ import annotations

import os
import random
import signal
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph import RosClient, ros_env
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_bringup.demo import start_when_ready
from grasp_bringup.graph_runner import start_graph

pytestmark = [pytest.mark.graph, pytest.mark.slow]

LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
PAUSES = 30
PAUSE_S = 0.13


def _values(diags, node: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for arr in diags.messages:
        for status in arr.status:
            if status.name.endswith(node):
                out = {kv.key: kv.value for kv in status.values}
    return out


def test_pauses_of_the_composed_graph_keep_the_hold(domain_id: int) -> None:
    env = ros_env(domain_id)
    graph = start_graph(
        "sim_grasp", composed=True, env=env, overrides={"sets": [("gripper_sim", "object", "box1")]}
    )
    rng = random.Random(7)
    pid = graph.pids["composed"]
    try:
        with RosClient(domain_id) as client:
            state = client.subscribe("grasp/state", String, LATCHED)
            events = client.subscribe("grasp/event", String, LATCHED)
            diags = client.subscribe(
                "/diagnostics",
                DiagnosticArray,
                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
            )
            assert state.wait_until(lambda m: m and m[-1].data == "idle", 40)
            resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
            assert resp.success, resp.message
            assert state.wait_until(lambda m: m[-1].data in ("hold", "fault", "timeout"), 30)
            assert state.messages[-1].data == "hold", [m.data for m in events.messages]
            n_events = len(events.messages)
            for _ in range(PAUSES):
                time.sleep(rng.uniform(0.25, 0.5))
                os.kill(pid, signal.SIGSTOP)
                try:
                    time.sleep(PAUSE_S)
                finally:
                    os.kill(pid, signal.SIGCONT)
            time.sleep(1.0)
            assert [m.data for m in events.messages][n_events:] == []
            assert state.messages[-1].data == "hold"
            supervisor = _values(diags, "grasp_supervisor")
            print(
                f"{PAUSES} pauses of {PAUSE_S * 1e3:.0f} ms: supervisor self_stalls "
                f"{supervisor.get('self_stalls')}, driver watchdog trips "
                f"{_values(diags, 'gripper_driver').get('watchdog_trips')}"
            )
            assert int(supervisor["self_stalls"]) >= 1  # the pauses were seen as such
    finally:
        if graph.alive("composed"):
            os.kill(pid, signal.SIGCONT)  # never left stopped
        graph.stop()
