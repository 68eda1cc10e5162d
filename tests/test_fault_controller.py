"""Faults of the grasp controller and of its command stream, on the live graph over DDS.

* grasp_controller SIGKILLed during the regrasp of box1 (its own process, the rest composed,
  as in tests/test_graph_faults.py): the supervisor leaves the regrasp for FAULT within
  200 ms (no grasp/desired_force_slow for stale_s = 0.1 s while slip samples arrive, plus
  up to one 10 ms step), and the event names the lost controller.
* grasp_controller SIGSTOPped during the regrasp: the same FAULT within 200 ms; after
  SIGCONT (about 0.3 s later) the supervisor stays in FAULT, the controller takes it (mode stop:
  every command it computes from a slip sample taken 0.1 s after SIGCONT or later is 0),
  and the fingers stay where they were stopped (the driver drops the commands the
  controller computes from its backlog of old slip samples: their stamps are older than
  its watchdog).
* A rogue publisher of gripper/command (+1 m/s, the contract QoS, stamped now) at full
  rate, sparse (held by the driver between commands) and chattering, against the plant
  side of the graph with box1 and with the stiffest catalog object: the plant's true force
  sim/contact_force never exceeds the driver's max_force (30 N) during the whole run.

Reaction times are measured from stamps: the kill's system time against the supervisor's
node-clock time of its transition (its /diagnostics ``last_transition_ns``), so this
client's delivery delay is not counted. They are printed (``pytest -s``).
"""

from __future__ import annotations

import signal
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph import RosClient, ros_env, wait_for
from std_msgs.msg import String
from std_srvs.srv import Trigger
from test_graph_faults import LATCHED, Timed, _grasp_until, _start, _stop

from grasp_bringup.demo import start_when_ready
from grasp_bringup.graph_runner import start_graph
from grasp_common import contract
from grasp_common.qos import SENSOR_DATA, for_topic

pytestmark = [pytest.mark.graph, pytest.mark.slow]

REACTION_LIMIT_S = 0.2
DRIVER_MAX_FORCE_N = 30.0  # gripper_driver's max_force default (ros2_ws/params/driver.yaml)


def _diag_values(diags, node: str) -> list[dict]:
    """Key/values of every /diagnostics status of ``node`` received so far, in order."""
    out = []
    for arr in list(diags.messages):
        for s in arr.status:
            if s.name.endswith(node):
                out.append({k.key: k.value for k in s.values})
    return out


def _fault_stamp_ns(diags, after_ns: int) -> int | None:
    """The supervisor's node-clock time of its transition to FAULT after ``after_ns`` (its
    first report in that FAULT): its reaction, not this client's delivery delay."""
    for values in _diag_values(diags, "grasp_supervisor"):
        if values["state"] == "fault" and int(values["last_transition_ns"]) > after_ns:
            return int(values["last_transition_ns"])
    return None


def _assert_faulted_naming_the_controller(
    states: Timed, events: Timed, diags, t_signal_ns: int, what: str
) -> float:
    """FAULT within the limit of ``t_signal_ns`` with the controller named; the reaction."""
    assert wait_for(lambda: states.snapshot()[-1][1].data == "fault", 5), [
        m.data for _, m in events.snapshot()
    ]
    assert wait_for(lambda: _fault_stamp_ns(diags, t_signal_ns) is not None, 3)
    reaction_s = (_fault_stamp_ns(diags, t_signal_ns) - t_signal_ns) * 1e-9
    print(f"\n{what}: supervisor in FAULT {reaction_s * 1e3:.1f} ms after the signal")
    text = [m.data for _, m in events.snapshot()][-1]
    assert text.startswith("regrasp -> fault"), text
    assert "controller stream stale" in text and "grasp_controller" in text, text
    assert reaction_s < REACTION_LIMIT_S, reaction_s
    return reaction_s


def _to_regrasp(client: RosClient, states: Timed, events: Timed, attempts: int = 5) -> None:
    """Click and wait for the regrasp. A grasp that ends otherwise before the fault is
    injected (a stream late on a loaded machine: FAULT; no slip: HOLD) is released and
    clicked again: the subject here is the reaction to the fault, not the grasp."""
    for attempt in range(attempts):
        if attempt:
            print(f"\nretrying the grasp: {[m.data for _, m in events.snapshot()][-1]}")
            assert client.call(Trigger, "grasp/release", timeout=10).success
            assert wait_for(lambda: states.snapshot()[-1][1].data == "idle", 10)
            resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
            assert resp.success, resp.message
            assert wait_for(
                lambda: states.snapshot()[-1][1].data in ("regrasp", "hold", "fault", "timeout"), 30
            )
        else:
            _grasp_until(client, states, ("regrasp", "hold", "fault", "timeout"))
        if states.snapshot()[-1][1].data == "regrasp":
            return
    raise AssertionError([m.data for _, m in events.snapshot()])


def _subscribe_supervisor(client: RosClient) -> tuple[Timed, Timed, object]:
    states, events = Timed(), Timed()
    client.node.create_subscription(String, "grasp/state", states, LATCHED)
    client.node.create_subscription(String, "grasp/event", events, LATCHED)
    return states, events, client.subscribe("/diagnostics", DiagnosticArray)


def test_killed_controller_faults_the_regrasp_within_200_ms(domain_id: int) -> None:
    graphs = _start(domain_id, victim="grasp_controller")
    try:
        with RosClient(domain_id) as client:
            states, events, diags = _subscribe_supervisor(client)
            _to_regrasp(client, states, events)
            t_kill_ns = time.time_ns()  # the graph runs in real time: stamps are system time
            graphs[1].processes[0].send_signal(signal.SIGKILL)
            _assert_faulted_naming_the_controller(states, events, diags, t_kill_ns, "SIGKILL")
            values = _diag_values(diags, "grasp_supervisor")[-1]
            assert float(values["controller_age_s"]) > 0.1, values
    finally:
        _stop(graphs)


def test_stopped_controller_faults_and_the_fingers_stay_stopped_after_sigcont(
    domain_id: int,
) -> None:
    graphs = _start(domain_id, victim="grasp_controller")
    victim = None
    try:
        with RosClient(domain_id) as client:
            states, events, diags = _subscribe_supervisor(client)
            force = client.subscribe("sim/contact_force", WrenchStamped, SENSOR_DATA)
            commands = client.subscribe(
                "gripper/command",
                TwistStamped,
                QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE),
            )
            _to_regrasp(client, states, events)
            victim = graphs[1].processes[0]
            t_stop_ns = time.time_ns()
            victim.send_signal(signal.SIGSTOP)
            reaction_s = _assert_faulted_naming_the_controller(
                states, events, diags, t_stop_ns, "SIGSTOP"
            )
            # Short: the controller's socket and reader history hold a fraction of a second
            # of its input; beyond that samples into it are dropped (the FAULT among them:
            # the supervisor re-announces it when the controller answers again).
            time.sleep(0.15)
            n_events = len(events.snapshot())
            t_cont_ns = time.time_ns()
            victim.send_signal(signal.SIGCONT)

            def controller_took_the_fault() -> bool:
                return any(
                    v.get("state") == "fault" for v in _diag_values(diags, "grasp_controller")[-2:]
                )

            # The resumed controller takes the FAULT (mode stop: v_g = 0) ...
            assert wait_for(controller_took_the_fault, 5), _diag_values(diags, "grasp_controller")[
                -2:
            ]
            time.sleep(1.0)

            def stamp_ns(m) -> int:
                return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec

            # ... at once: what it computes from slip samples taken 0.1 s after SIGCONT or
            # later is 0 (a FAULT sent while it was stopped is re-announced when it answers).
            late = [
                m.twist.linear.x for m in commands.messages if stamp_ns(m) > t_cont_ns + 100_000_000
            ]
            moving = [
                m for m in commands.messages if stamp_ns(m) > t_cont_ns and m.twist.linear.x != 0.0
            ]
            last_moving_s = max(((stamp_ns(m) - t_cont_ns) * 1e-9 for m in moving), default=0.0)
            print(
                f"commands from slip samples after SIGCONT: {len(moving)} non-zero, the "
                f"last from {last_moving_s * 1e3:.0f} ms after SIGCONT"
            )
            assert len(late) > 50 and all(v == 0.0 for v in late), (len(late), last_moving_s)
            # ... and the supervisor stays in FAULT: no transition after SIGCONT.
            assert states.snapshot()[-1][1].data == "fault"
            assert len(events.snapshot()) == n_events, [m.data for _, m in events.snapshot()]
            # The fingers stay stopped: from the driver's watchdog stop (it holds the last
            # command for its 50 ms, then stops the fingers where they are) before the
            # FAULT on to the end, after SIGCONT included, the plant's true force is
            # constant: no command, closing or opening, reached the plant.
            t_still_ns = t_stop_ns + int(max(reaction_s, 0.1) * 1e9)
            still = [
                m.wrench.force.z for m in force.messages if t_still_ns < stamp_ns(m) <= t_cont_ns
            ]
            resumed = [m.wrench.force.z for m in force.messages if stamp_ns(m) > t_cont_ns]
            assert len(still) > 50 and len(resumed) > 300, (len(still), len(resumed))
            print(
                f"force while stopped {min(still):.3f}..{max(still):.3f} N, after SIGCONT "
                f"{min(resumed):.3f}..{max(resumed):.3f} N"
            )
            after = still + resumed
            spread = max(after) - min(after)
            moved = spread > 0.01
            # The resumed controller first computes its backlog of slip samples from the
            # stop, in the mode it had before the FAULT reached it: the driver drops those
            # commands by their stamps (older than its watchdog).
            assert not moved, (min(after), max(after))
    finally:
        if victim is not None:
            victim.send_signal(signal.SIGCONT)  # a stopped process cannot take SIGINT
        _stop(graphs)


PLANT_SIDE = ["gripper_sim", "gripper_driver", "fsr_driver"]


@pytest.mark.parametrize("name", ["box1", "sand_bottle_113"])  # sand_bottle_113: stiffest
def test_rogue_full_speed_commands_never_exceed_the_force_limit(name: str, domain_id: int) -> None:
    env = ros_env(domain_id, {"GRASP_EXECUTOR": "events"})
    graph = start_graph(
        "sim_grasp",
        composed=True,
        env=env,
        overrides={"sets": [("gripper_sim", "object", name)], "only": PLANT_SIDE},
    )
    try:
        with RosClient(domain_id) as client:
            force = client.subscribe("sim/contact_force", WrenchStamped, SENSOR_DATA)
            rogue = client.node.create_publisher(
                TwistStamped, contract.GRIPPER_COMMAND.name, for_topic(contract.GRIPPER_COMMAND)
            )
            assert force.wait_for_count(200, 30), "no sim/contact_force"
            assert wait_for(lambda: rogue.get_subscription_count() > 0, 10)
            msg = TwistStamped()
            msg.header.frame_id = contract.GRIPPER_FRAME

            def send(v: float, seconds: float, period_s: float = 0.001) -> None:
                end = time.monotonic() + seconds
                while time.monotonic() < end:
                    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(
                        time.time_ns(), 1_000_000_000
                    )
                    msg.twist.linear.x = v
                    rogue.publish(msg)
                    time.sleep(period_s)

            def pressed_since(n: int) -> float:
                return max((m.wrench.force.z for m in force.messages[n:]), default=0.0)

            phases = []
            for label, plan in (
                ("full rate", [(1.0, 0.5, 0.001)]),
                ("sparse, held by the driver", [(1.0, 0.5, 0.04)]),  # < watchdog
                ("chatter", [(v, 0.01, 0.001) for v in (1.0, 0.0, 1.0, -0.002) * 10]),
            ):
                send(-1.0, 0.4)  # open: the force falls to 0, the fingers part
                n = len(force)
                # the plan over and over until the limit is pressed, and once more
                t_phase = time.monotonic()
                deadline = t_phase + 5.0
                pressed = False
                while not pressed and time.monotonic() < deadline:
                    pressed = pressed_since(n) > 25.0
                    for v, seconds, period in plan:
                        send(v, seconds, period)
                took = time.monotonic() - t_phase
                time.sleep(0.1)
                phases.append(f"{label} {pressed_since(n):.2f} N in {took:.1f} s")
                # the limit was approached (with what the client received of the force)
                assert pressed, (label, pressed_since(n), took, len(force) - n)
            peak = max(m.wrench.force.z for m in force.messages)
            print(
                f"\n{name}: peak sim/contact_force {peak:.3f} N (limit "
                f"{DRIVER_MAX_FORCE_N:g} N) over {len(force)} samples; " + ", ".join(phases)
            )
            assert peak <= DRIVER_MAX_FORCE_N, peak
    finally:
        codes = graph.stop()
    assert codes == {"composed": 0}, (codes, graph.output("composed")[-30:])
