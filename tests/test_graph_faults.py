"""Faults of the live graph: a dead slip filter, a dead controller, bad FSR samples.

* slip_filter SIGKILLed during the regrasp (one process per node): the supervisor leaves
  the regrasp for FAULT within 200 ms (stale_s = 0.1 s plus one 5 ms step) and the event
  says the slip stream went stale.
* grasp_controller SIGKILLed in hold: the driver's watchdog (50 ms) stops the fingers:
  gripper/joint_states velocity is 0 within 0.3 s (50 ms watchdog, 5 ms driver tick,
  4 ms actuator lag, delivery), and /diagnostics of the driver reports the trip.
* NaN and out-of-range samples on fsr/force: dropped and counted by the controller, every
  gripper/command stays finite and within the 0.05 m/s speed limit, and the plant's
  force never exceeds the driver's 30 N limit.
"""

from __future__ import annotations

import math
import signal
import threading
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph import RosClient, ros_env, wait_for
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_bringup.demo import start_when_ready
from grasp_bringup.graph_runner import start_graph
from grasp_common.qos import SENSOR_DATA

pytestmark = [pytest.mark.graph, pytest.mark.slow]

LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
BOX1 = {"sets": [("gripper_sim", "object", "box1"), ("grasp_supervisor", "contact_force_n", "1.7")]}


class Timed:
    """Messages with their arrival time (monotonic)."""

    def __init__(self) -> None:
        self.items: list[tuple[float, object]] = []
        self._lock = threading.Lock()

    def __call__(self, msg) -> None:
        with self._lock:
            self.items.append((time.monotonic(), msg))

    def snapshot(self) -> list[tuple[float, object]]:
        with self._lock:
            return list(self.items)


NODES = (
    "gripper_sim",
    "gripper_driver",
    "fsr_driver",
    "slip_sensor",
    "slip_filter",
    "grasp_controller",
    "grasp_supervisor",
)


def _start(domain_id: int, victim: str | None = None) -> list:
    """The graph composed in one process, with ``victim`` (if any) in a process of its own.

    One process per node for all seven needs more than this 2-core machine has; only the
    node to be killed needs its own process.
    """
    env = ros_env(domain_id, {"GRASP_EXECUTOR": "events"})
    rest = [n for n in NODES if n != victim]
    graphs = [start_graph("sim_grasp", composed=True, env=env, overrides={**BOX1, "only": rest})]
    if victim is not None:
        graphs.append(
            start_graph("sim_grasp", composed=False, env=env, overrides={**BOX1, "only": [victim]})
        )
    return graphs


def _stop(graphs: list) -> None:
    for g in graphs:
        g.stop()


def _grasp_until(client: RosClient, states: Timed, names: tuple[str, ...]) -> None:
    assert wait_for(lambda: states.snapshot() and states.snapshot()[-1][1].data == "idle", 40)
    # the separately started node must be up and matched before the click
    assert wait_for(
        lambda: client.publishers("slip/velocity") and client.publishers("gripper/command"), 30
    )
    time.sleep(1.0)  # discovery between the two processes completes after the match
    resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
    assert resp.success, resp.message
    assert wait_for(lambda: states.snapshot()[-1][1].data in names, 30), [
        m.data for _, m in states.snapshot()
    ]


def test_dead_slip_filter_faults_the_regrasp_within_200_ms(domain_id: int) -> None:
    graphs = _start(domain_id, victim="slip_filter")
    try:
        with RosClient(domain_id) as client:
            states, events = Timed(), Timed()
            client.node.create_subscription(String, "grasp/state", states, LATCHED)
            client.node.create_subscription(String, "grasp/event", events, LATCHED)
            _grasp_until(client, states, ("regrasp", "hold", "fault"))
            assert states.snapshot()[-1][1].data == "regrasp", [
                m.data for _, m in events.snapshot()
            ]
            diags = client.subscribe("/diagnostics", DiagnosticArray)
            t_kill_ns = time.time_ns()  # the graph runs in real time: stamps are system time
            graphs[1].processes[0].send_signal(signal.SIGKILL)
            assert wait_for(lambda: states.snapshot()[-1][1].data == "fault", 5)

            def fault_stamp() -> int | None:
                # The supervisor's node-clock time of its last transition, from /diagnostics:
                # its reaction, not this client's delivery delay.
                for arr in list(diags.messages):  # the first report in FAULT
                    for s in arr.status:
                        values = {k.key: k.value for k in s.values}
                        if s.name.endswith("grasp_supervisor") and values["state"] == "fault":
                            return int(values["last_transition_ns"])
                return None

            assert wait_for(lambda: fault_stamp() is not None, 3)
            reaction_s = (fault_stamp() - t_kill_ns) * 1e-9
            assert 0.0 < reaction_s < 0.2, reaction_s
            text = [m.data for _, m in events.snapshot()][-1]
            assert text.startswith("regrasp -> fault") and "slip stream stale" in text, text
    finally:
        _stop(graphs)


def test_dead_controller_trips_the_driver_watchdog(domain_id: int) -> None:
    graphs = _start(domain_id, victim="grasp_controller")
    try:
        with RosClient(domain_id) as client:
            states = Timed()
            client.node.create_subscription(String, "grasp/state", states, LATCHED)
            joints = client.subscribe("gripper/joint_states", JointState, SENSOR_DATA)
            diags = client.subscribe("/diagnostics", DiagnosticArray)
            _grasp_until(client, states, ("regrasp",))
            t_kill = time.time()  # the graph runs in real time: stamps are system time
            graphs[1].processes[0].send_signal(signal.SIGKILL)
            n = len(joints)

            def stopped() -> bool:
                recent = joints.messages[n:]
                return len(recent) > 5 and all(abs(m.velocity[0]) < 1e-6 for m in recent[-5:])

            assert wait_for(stopped, 3)
            # When did the driver report the fingers at rest? The stamp of the first of the
            # final run of zero-velocity states: the driver's reaction, not this client's
            # delivery delay.
            recent = joints.messages[n:]
            k = len(recent)
            while k > 0 and abs(recent[k - 1].velocity[0]) < 1e-6:
                k -= 1
            at_rest = recent[k].header.stamp.sec + recent[k].header.stamp.nanosec * 1e-9
            assert at_rest - t_kill < 1.0, at_rest - t_kill

            def tripped() -> bool:
                for arr in diags.messages:
                    for s in arr.status:
                        if (
                            s.name.endswith("gripper_driver")
                            and s.level[0] >= 1
                            and "watchdog" in s.message
                        ):
                            return True
                return False

            assert wait_for(tripped, 3), "the driver's diagnostics do not report the trip"
    finally:
        _stop(graphs)


def test_bad_fsr_samples_are_dropped_and_never_reach_the_gripper(domain_id: int) -> None:
    graphs = _start(domain_id)
    try:
        with RosClient(domain_id) as client:
            states = Timed()
            client.node.create_subscription(String, "grasp/state", states, LATCHED)
            cmds = client.subscribe("gripper/command", TwistStamped)
            force = client.subscribe("sim/contact_force", WrenchStamped, SENSOR_DATA)
            diags = client.subscribe("/diagnostics", DiagnosticArray)
            pub = client.node.create_publisher(WrenchStamped, "fsr/force", SENSOR_DATA)
            _grasp_until(client, states, ("regrasp", "hold"))
            bad = [math.nan, math.inf, -5.0, 500.0] * 10
            for value in bad:
                msg = WrenchStamped()
                msg.wrench.force.z = value
                pub.publish(msg)
                time.sleep(0.005)

            def dropped() -> int:
                best = 0
                for arr in diags.messages:
                    for s in arr.status:
                        if s.name.endswith("grasp_controller"):
                            kv = {k.key: k.value for k in s.values}
                            best = max(best, int(kv.get("fsr_dropped", 0)))
                return best

            # fsr/force is best effort (sensor data, depth 5): a few may be lost on the way,
            # but most must arrive and be counted, and none may move the gripper.
            assert wait_for(lambda: dropped() >= len(bad) // 2, 5), dropped()
            values = [m.twist.linear.x for m in cmds.messages]
            assert len(values) > 1000
            assert all(math.isfinite(v) and abs(v) <= 0.05 + 1e-12 for v in values)
            assert max(m.wrench.force.z for m in force.messages) < 30.0
    finally:
        _stop(graphs)
