"""A step of the system clock during a grasp is not a fault (live sim_grasp graph, box1).

An NTP correction or a virtual machine's clock sync steps the system clock, which every
header stamp and node clock follow, while the steady clock goes on. The test steps this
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
"""

from __future__ import annotations

import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph import RosClient, ros_env, wait_for
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_bringup.demo import start_when_ready
from grasp_bringup.graph_runner import start_graph

pytestmark = [pytest.mark.graph, pytest.mark.slow]

LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def _can_set_the_clock() -> bool:
    try:
        time.clock_settime_ns(time.CLOCK_REALTIME, time.time_ns())
    except PermissionError:
        return False
    return True


def _step_clock(step_ns: int) -> None:
    time.clock_settime_ns(time.CLOCK_REALTIME, time.time_ns() + step_ns)


def _values(diags, node: str) -> dict[str, str]:
    """The newest /diagnostics key/values of ``node``."""
    out: dict[str, str] = {}
    for arr in diags.messages:
        for status in arr.status:
            if status.name.endswith(node):
                out = {kv.key: kv.value for kv in status.values}
    return out


@pytest.mark.skipif(not _can_set_the_clock(), reason="stepping the clock needs CAP_SYS_TIME")
@pytest.mark.parametrize(
    ("composed", "step_ns", "stale_s"),
    [(True, 200_000_000, None), (False, 600_000_000, 0.5)],
    ids=["composed", "processes"],
)
def test_a_forward_clock_step_while_closing_is_no_fault(
    domain_id: int, composed: bool, step_ns: int, stale_s: float | None
) -> None:
    env = ros_env(domain_id)
    sets = [("gripper_sim", "object", "box1")]
    if stale_s is not None:
        sets.append(("grasp_supervisor", "stale_s", repr(stale_s)))
        assert step_ns * 1e-9 > stale_s  # by stamp or node-clock arrival it would be stale
    graph = start_graph("sim_grasp", composed=composed, env=env, overrides={"sets": sets})
    stepped = False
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
            assert wait_for(
                lambda: all(_values(diags, n) for n in ("gripper_driver", "grasp_controller")), 10
            )
            resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
            assert resp.success, resp.message
            time.sleep(0.3)
            assert state.messages[-1].data == "closing", [m.data for m in events.messages]
            before = _values(diags, "gripper_driver"), _values(diags, "grasp_controller")
            _step_clock(step_ns)
            stepped = True
            assert state.wait_until(lambda m: m[-1].data in ("hold", "fault", "timeout"), 30)
            texts = [m.data for m in events.messages]
            assert state.messages[-1].data == "hold", texts
            assert not any("fault" in t or "fallback" in t for t in texts), texts
            assert wait_for(lambda: _values(diags, "gripper_sim").get("clock_steps") == "1", 5), (
                _values(diags, "gripper_sim")
            )
            after = _values(diags, "gripper_driver"), _values(diags, "grasp_controller")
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
        graph.stop()
        if stepped:
            _step_clock(-step_ns)
