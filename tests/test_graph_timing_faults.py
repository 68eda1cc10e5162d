"""Faults of the machine's timing are not faults of the grasp (live sim_grasp graph, box1).

**A step of the system clock.** An NTP correction or a virtual machine's clock sync steps
the system clock, which every header stamp and node clock follow, while the steady clock
goes on. The test steps this
machine's clock forwards while the fingers close, in real time. The grasp must go on to
HOLD with no fault and no fallback: the simulator's stamps follow the step (its
``clock_steps`` diagnostic counts it), the controller's stall detection does not take the
step for a silence (no stall), nor does the supervisor take it for a stale stream. The
clock is stepped back once the graph has stopped. Needs CAP_SYS_TIME (root); skipped
without it, saying so.

* composed: a 200 ms step (twice the supervisor's ``stale_s``); the driver's watchdog
  does not trip either.
* one process per node: a 600 ms step with ``stale_s`` 0.5 s, as in
  tests/test_fault_streams.py (scheduling stalls of 100 ms of seven processes on two cores
  fault a live grasp there now and then, a step or not). The commands in flight at the
  step (the pipeline's backlog over DDS, measured up to 52 ms of them) are stale by the
  stepped clock and dropped, so the watchdog may stop the fingers until fresh ones come:
  its trips are printed, not asserted.

A step backwards is not tested: the executors' waits in rmw are on the system clock and
last as much longer as the clock went back (measured: 0.2 s waits took 0.5 s across a
-0.3 s step), so every process of the graph stalls for the step.

**A paused graph process.** A virtual machine whose host deschedules it, or a process the
kernel does not run for a while, stops every node of the process at once, possibly right
after the simulator's step and before the other nodes' periodic checks. The test grasps box1
to HOLD, then stops the composed process (SIGSTOP) 30 times for 130 ms each (longer than the
supervisor's ``stale_s`` of 100 ms), 0.25-0.5 s apart, and continues it (SIGCONT). The grasp
must stay in HOLD: no transition at all. The supervisor holds back its first timer run after
such a gap (``self_stalls``); without that, 2 of 88 such pauses faulted the grasp ("force
stream stale (136-147 ms without a sample)"): the supervisor's timer ran after the pause
before the simulator's next step. The driver's watchdog trips are printed: after a pause
that comes between a command and its check it may stop the fingers until the next command,
as it should.
"""

from __future__ import annotations

import os
import random
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import pytest
from clock_steps import can_step_clock, step_clock
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph import RosClient, ros_env, wait_for
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_bringup.demo import start_when_ready
from grasp_bringup.graph_runner import GraphProcess, start_graph

pytestmark = [pytest.mark.graph, pytest.mark.slow]

LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
PAUSES = 30
PAUSE_S = 0.13


@dataclass
class Live:
    """The running graph and what the client receives of it."""

    graph: GraphProcess
    client: RosClient
    state: Any
    events: Any
    diags: Any

    def values(self, node: str) -> dict[str, str]:
        """The newest /diagnostics key/values of ``node``."""
        out: dict[str, str] = {}
        for arr in self.diags.messages:
            for status in arr.status:
                if status.name.endswith(node):
                    out = {kv.key: kv.value for kv in status.values}
        return out

    def texts(self) -> list[str]:
        return [m.data for m in self.events.messages]

    def start_grasp(self) -> None:
        assert self.state.wait_until(lambda m: m and m[-1].data == "idle", 40)
        assert wait_for(
            lambda: all(self.values(n) for n in ("gripper_driver", "grasp_controller")), 10
        )
        resp = start_when_ready(lambda: self.client.call(Trigger, "grasp/start", timeout=10))
        assert resp.success, resp.message

    def wait_end(self) -> str:
        """The state the grasp ends in: hold, fault or timeout (30 s at most)."""
        assert self.state.wait_until(lambda m: m[-1].data in ("hold", "fault", "timeout"), 30)
        return self.state.messages[-1].data


@contextmanager
def live_graph(domain_id: int, composed: bool, sets: list) -> Iterator[Live]:
    """The sim_grasp graph with box1 and ``sets``, and a client subscribed to it."""
    env = ros_env(domain_id)
    sets = [("gripper_sim", "object", "box1"), *sets]
    graph = start_graph("sim_grasp", composed=composed, env=env, overrides={"sets": sets})
    try:
        with RosClient(domain_id) as client:
            yield Live(
                graph,
                client,
                client.subscribe("grasp/state", String, LATCHED),
                client.subscribe("grasp/event", String, LATCHED),
                client.subscribe(
                    "/diagnostics",
                    DiagnosticArray,
                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
                ),
            )
    finally:
        graph.stop()


@pytest.mark.skipif(not can_step_clock(), reason="stepping the clock needs CAP_SYS_TIME")
@pytest.mark.parametrize(
    ("composed", "step_ns", "stale_s"),
    [(True, 200_000_000, None), (False, 600_000_000, 0.5)],
    ids=["composed", "processes"],
)
def test_a_forward_clock_step_while_closing_is_no_fault(
    domain_id: int, composed: bool, step_ns: int, stale_s: float | None
) -> None:
    sets = []
    if stale_s is not None:
        sets.append(("grasp_supervisor", "stale_s", repr(stale_s)))
        assert step_ns * 1e-9 > stale_s  # by stamp or node-clock arrival it would be stale
    stepped = False
    try:
        with live_graph(domain_id, composed, sets) as live:
            live.start_grasp()
            time.sleep(0.3)
            assert live.state.messages[-1].data == "closing", live.texts()
            before = live.values("gripper_driver"), live.values("grasp_controller")
            step_clock(step_ns)
            stepped = True
            assert live.wait_end() == "hold", live.texts()
            assert not any("fault" in t or "fallback" in t for t in live.texts()), live.texts()
            assert wait_for(lambda: live.values("gripper_sim").get("clock_steps") == "1", 5), (
                live.values("gripper_sim")
            )
            after = live.values("gripper_driver"), live.values("grasp_controller")
            print(
                f"step {step_ns * 1e-6:.0f} ms: watchdog trips "
                f"{before[0]['watchdog_trips']} -> {after[0]['watchdog_trips']}, stale commands "
                f"dropped {before[0]['command_stale_dropped']} -> "
                f"{after[0]['command_stale_dropped']}"
            )
            if composed:
                assert after[0]["watchdog_trips"] == before[0]["watchdog_trips"]
            assert after[1]["stalls"] == before[1]["stalls"]
    finally:
        if stepped:  # once the graph has stopped
            step_clock(-step_ns)


def test_pauses_of_the_composed_graph_keep_the_hold(domain_id: int) -> None:
    rng = random.Random(7)
    with live_graph(domain_id, True, []) as live:
        pid = live.graph.pids["composed"]
        live.start_grasp()
        assert live.wait_end() == "hold", live.texts()
        n_events = len(live.events.messages)
        for _ in range(PAUSES):
            time.sleep(rng.uniform(0.25, 0.5))
            os.kill(pid, signal.SIGSTOP)
            try:
                time.sleep(PAUSE_S)
            finally:
                os.kill(pid, signal.SIGCONT)  # never left stopped
        time.sleep(1.0)
        assert live.texts()[n_events:] == []
        assert live.state.messages[-1].data == "hold"
        supervisor = live.values("grasp_supervisor")
        print(
            f"{PAUSES} pauses of {PAUSE_S * 1e3:.0f} ms: supervisor self_stalls "
            f"{supervisor.get('self_stalls')}, driver watchdog trips "
            f"{live.values('gripper_driver').get('watchdog_trips')}"
        )
        assert int(supervisor["self_stalls"]) >= 1  # the pauses were seen as such
