"""Hostile samples on the contract's streams, from rogue publishers with the contract's QoS.

Every consumer applies one validation policy (``grasp_common.sample_checks``); each test
reproduces one fault over DDS on the live sim_grasp graph (box1, real time, composed) and
checks the safe outcome from message stamps:

* a mouse pair stamped a day ahead (and one stamped 1970): dropped as future / stale, the
  slip filter never stops: a slip/velocity sample within 50 ms of the injection, the
  filter's rate at least 500 Hz from 0.5 s on, no fault;
* a 1 m jump on sensor 1 in hold: the pair is dropped as a jump, no fallback regrasp, the
  true force stays within 1 N of the hold force;
* 20 N fsr/force samples stamped 1970 and a day ahead in hold: dropped and counted by the
  controller, the driver and the supervisor; the fingers never open faster than 10 mm/s;
* FSR loss (fsr_driver SIGSTOPped) in hold: no moving command stamped more than 70 ms
  after the last FSR stamp (fsr_timeout 50 ms plus one FSR period the client may miss), the
  supervisor faults within its stale_s plus 100 ms;
* NaN fsr/force in bursts of 1, 10 and 100 in hold: the supervisor drops and counts every
  one and stays in hold (it faults only on a stale stream, see the FSR loss);
* gripper/command stamped 0.2 s ago, a day ahead, NaN, inf and +-500 m/s (no controller
  running), and a 500 N fsr/force: the driver moves nothing, counts each by reason and its
  diagnostics are WARN; fresh commands then move the fingers;
* a controller SIGSTOPped for 0.5 s in hold and resumed: no command stamped more than
  60 ms before the resume is executed by the driver (its watchdog is 50 ms).

In every test, every gripper/command the controller sent is finite and within the 0.05 m/s
speed cap, and sim/contact_force stays below the driver's 30 N max_force for the whole run.
The measured reaction times are printed. The supervisor's ``stale_s`` is 0.5 s here
(see :class:`Run`).
"""

from __future__ import annotations

import math
import signal
import threading
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph import RosClient, ros_env, wait_for
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_bringup.demo import start_when_ready
from grasp_bringup.graph_runner import start_graph
from grasp_common import contract
from grasp_common.qos import SENSOR_DATA, for_topic
from gripper_sim.driver_node import SIM_VELOCITY_COMMAND

pytestmark = [pytest.mark.graph, pytest.mark.slow]

LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
BOX1 = {"sets": [("gripper_sim", "object", "box1"), ("grasp_supervisor", "contact_force_n", "1.7")]}
NODES = (
    "gripper_sim",
    "gripper_driver",
    "fsr_driver",
    "slip_sensor",
    "slip_filter",
    "grasp_controller",
    "grasp_supervisor",
)
DRIVER_MAX_FORCE_N = 30.0
SPEED_CAP_M_S = 0.05
DAY_NS = 86_400 * 10**9
FALLBACKS = ("open_loop_regrasp", "hardware_limit_regrasp", "fault")
STALE_S = 0.5  # the supervisor's stream timeout in these tests (see Run)


class Timed:
    """Messages with their arrival time (time.time_ns(), the graph's clock in real time).

    Windows are taken by the messages' own stamps (:meth:`stamped`): a busy client receives
    late, the stamps say when the graph produced them.
    """

    def __init__(self) -> None:
        self.items: list[tuple[int, object]] = []
        self._lock = threading.Lock()

    def __call__(self, msg) -> None:
        with self._lock:
            self.items.append((time.time_ns(), msg))

    def snapshot(self) -> list[tuple[int, object]]:
        with self._lock:
            return list(self.items)

    def since(self, t_ns: int) -> list:
        return [m for t, m in self.snapshot() if t >= t_ns]

    def stamped(self, t_from: int, t_to: int | None = None) -> list:
        """Messages stamped in ``[t_from, t_to)``."""
        return [
            m
            for _, m in self.snapshot()
            if stamp_ns(m) >= t_from and (t_to is None or stamp_ns(m) < t_to)
        ]

    def wait_stamped(self, t_ns: int, timeout: float = 5.0) -> bool:
        """Whether a message stamped at or after ``t_ns`` arrived within ``timeout``."""
        return bool(
            wait_for(lambda: any(stamp_ns(m) >= t_ns for _, m in self.snapshot()[-50:]), timeout)
        )

    def last(self):
        items = self.snapshot()
        return items[-1][1] if items else None


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def set_stamp(msg, t_ns: int) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)


class Run:
    """The graph (composed; ``separate`` nodes each in a process of their own, ``without``
    nodes not started) and a client subscribed to what every test checks.

    ``stale_s`` sets the supervisor's stream timeout (None: its default, 0.1 s): these
    tests use 0.5 s, so that a shared machine's scheduling stalls of 100 ms (the simulator
    then skips steps, FSR samples among them) do not fault a grasp the test is about to
    disturb; tests/test_graph_faults.py measures the default's reaction.
    """

    def __init__(
        self,
        domain_id: int,
        separate: tuple[str, ...] = (),
        without: tuple[str, ...] = (),
        stale_s: float | None = STALE_S,
    ) -> None:
        env = ros_env(domain_id, {"GRASP_EXECUTOR": "events"})
        rest = [n for n in NODES if n not in separate and n not in without]
        sets = list(BOX1["sets"])
        if stale_s is not None:
            sets.append(("grasp_supervisor", "stale_s", repr(float(stale_s))))
        self.graphs = [
            start_graph("sim_grasp", composed=True, env=env, overrides={"sets": sets, "only": rest})
        ]
        for name in separate:
            self.graphs.append(
                start_graph(
                    "sim_grasp", composed=False, env=env, overrides={"sets": sets, "only": [name]}
                )
            )
        self.client = RosClient(domain_id)
        node = self.client.node
        self.states = Timed()
        node.create_subscription(String, "grasp/state", self.states, LATCHED)
        self.events = Timed()
        node.create_subscription(String, "grasp/event", self.events, LATCHED)
        self.diags = Timed()
        node.create_subscription(
            DiagnosticArray,
            "/diagnostics",
            self.diags,
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
        )
        self.force = Timed()
        node.create_subscription(WrenchStamped, "sim/contact_force", self.force, _deep())
        self.commands = Timed()
        node.create_subscription(
            TwistStamped,
            "gripper/command",
            self.commands,
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
        )

    def publisher(self, topic: contract.Topic, msg_type: type):
        return self.client.node.create_publisher(msg_type, topic.name, for_topic(topic))

    def state(self) -> str | None:
        last = self.states.last()
        return None if last is None else last.data

    def state_names(self, after: int = 0) -> list[str]:
        """The states published, from the ``after``-th on."""
        return [m.data for _, m in self.states.snapshot()[after:]]

    def n_states(self) -> int:
        return len(self.states.snapshot())

    def event_texts(self) -> list[str]:
        return [m.data for m in self.events.since(0)]

    def grasp_until(self, names: tuple[str, ...]) -> None:
        assert wait_for(lambda: self.state() == "idle", 40), self.state_names()
        if len(self.graphs) > 1:  # the separate process must be matched before the click
            assert wait_for(
                lambda: (
                    self.client.publishers("slip/velocity")
                    and self.client.publishers("fsr/force")
                    and self.client.publishers("gripper/command")
                ),
                30,
            )
            time.sleep(1.0)
        resp = start_when_ready(lambda: self.client.call(Trigger, "grasp/start", timeout=10))
        assert resp.success, resp.message
        assert wait_for(lambda: self.state() in (*names, "fault", "timeout"), 30), (
            self.state_names()
        )
        assert self.state() in names, self.event_texts()

    def hold(self) -> None:
        """Grasp box1 until hold, and hold half a second."""
        self.grasp_until(("hold",))
        time.sleep(0.5)
        assert self.state() == "hold", self.event_texts()

    def diag(self, node: str, since_ns: int = 0) -> list[tuple[int, str, dict]]:
        """``(level, message, key/values)`` of ``node``'s reports since ``since_ns``."""
        out = []
        for arr in self.diags.stamped(since_ns):
            for s in arr.status:
                if s.name.endswith(node):
                    out.append((s.level[0], s.message, {k.key: k.value for k in s.values}))
        return out

    def counter(self, node: str, key: str) -> int:
        reports = self.diag(node)
        return max((int(kv.get(key, 0)) for _, _, kv in reports), default=0)

    def check_safe(self, commands: bool = True) -> None:
        """Every controller command finite and within the speed cap (``commands``); the
        true force below the driver's max_force for the whole run."""
        values = [m.twist.linear.x for m in self.commands.since(0)] if commands else []
        assert all(math.isfinite(v) and abs(v) <= SPEED_CAP_M_S + 1e-12 for v in values)
        forces = [m.wrench.force.z for m in self.force.since(0)]
        assert forces and max(forces) < DRIVER_MAX_FORCE_N, max(forces, default=None)

    def close(self) -> None:
        self.client.close()
        for g in self.graphs:
            g.stop()

    def __enter__(self) -> Run:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _deep() -> QoSProfile:
    return QoSProfile(depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT)


def _mouse_pair(run: Run, stamp: int, y1: float, y2: float) -> None:
    """One rogue pair: sensor 1 first (the filter wakes on sensor 2 and drains sensor 1)."""
    for pub, y in ((run.mouse1, y1), (run.mouse2, y2)):
        msg = PointStamped()
        msg.header.frame_id = contract.FINGER_FRAME
        set_stamp(msg, stamp)
        msg.point.y = y
        pub.publish(msg)
        time.sleep(0.001)


def _with_mice(run: Run) -> tuple[Timed, Timed]:
    run.mouse1 = run.publisher(contract.MOUSE1_POSITION, PointStamped)
    run.mouse2 = run.publisher(contract.MOUSE2_POSITION, PointStamped)
    seen1, seen2 = Timed(), Timed()
    node = run.client.node
    node.create_subscription(PointStamped, contract.MOUSE1_POSITION.name, seen1, SENSOR_DATA)
    node.create_subscription(PointStamped, contract.MOUSE2_POSITION.name, seen2, SENSOR_DATA)
    return seen1, seen2


def test_future_stamped_mouse_pair_does_not_latch_the_filter(domain_id: int) -> None:
    with Run(domain_id) as run:
        seen1, seen2 = _with_mice(run)
        slip = Timed()
        run.client.node.create_subscription(
            TwistStamped, contract.SLIP_VELOCITY.name, slip, _deep()
        )
        run.hold()
        assert wait_for(lambda: seen1.last() is not None and seen2.last() is not None, 5)
        y1, y2 = seen1.last().point.y, seen2.last().point.y
        n_states = run.n_states()
        t_inject = time.time_ns()
        _mouse_pair(run, t_inject + DAY_NS, y1, y2)  # a day ahead
        _mouse_pair(run, 1_000_000_000, y1, y2)  # 1970
        time.sleep(1.2)
        assert slip.wait_stamped(t_inject + 8 * 10**8), "no slip/velocity after the injection"
        stamps = sorted(stamp_ns(m) for _, m in slip.snapshot())
        assert max(stamps) < time.time_ns() + 10**9, "a future-stamped pair was published"
        after = [t for t in stamps if t > t_inject]
        assert after, "no slip/velocity sample after the injection"
        recovery_s = (after[0] - t_inject) * 1e-9
        # the filter's own rate (pairs per 0.5 s diagnostics window) once the injection is
        # half a second old: the client may lose samples of a 1 kHz stream, the filter not
        rates = [float(kv["rate_hz"]) for _, _, kv in run.diag("slip_filter", t_inject + 5 * 10**8)]
        print(
            f"\nfuture/1970 mouse pair: first slip/velocity sample {recovery_s * 1e3:.1f} ms "
            f"after the injection; filter rate afterwards {rates} Hz"
        )
        assert recovery_s < 0.05, recovery_s
        assert rates and min(rates) >= 500.0, rates
        assert not set(run.state_names(n_states)) & set(FALLBACKS), run.event_texts()
        assert run.state() == "hold"
        assert wait_for(
            lambda: (
                run.counter("slip_filter", "mouse1_future_dropped") >= 1
                and run.counter("slip_filter", "mouse2_future_dropped") >= 1
                and run.counter("slip_filter", "mouse1_stale_dropped") >= 1
            ),
            3,
        )
        run.check_safe()


def test_one_metre_jump_on_sensor1_keeps_the_grasp_force(domain_id: int) -> None:
    with Run(domain_id) as run:
        seen1, seen2 = _with_mice(run)
        run.hold()
        time.sleep(0.5)
        assert wait_for(lambda: seen1.last() is not None and seen2.last() is not None, 5)
        n_states = run.n_states()
        t_inject = time.time_ns()
        # Stamped 40 ms ahead (within the clock tolerance), so that the real pairs of the
        # next 40 ms are late and this one is taken; again (up to three times) if a busy
        # machine delivered it after them.
        for _ in range(3):
            _mouse_pair(
                run, time.time_ns() + 4 * 10**7, seen1.last().point.y + 1.0, seen2.last().point.y
            )
            if wait_for(lambda: run.counter("slip_filter", "jump_pairs_dropped") >= 1, 1.5):
                break
        t_last = time.time_ns()
        time.sleep(3.0)
        assert run.force.wait_stamped(t_last + 3 * 10**9)
        f_hold = max(m.wrench.force.z for m in run.force.stamped(t_inject - 5 * 10**8, t_inject))
        peak = max(m.wrench.force.z for m in run.force.stamped(t_inject, t_last + 3 * 10**9))
        print(
            f"\n1 m jump on sensor1: hold force {f_hold:.2f} N, peak in the 3 s after "
            f"{peak:.2f} N, states after: {run.state_names(n_states)}"
        )
        assert f_hold > 1.0, f_hold
        assert peak <= f_hold + 1.0, (f_hold, peak)
        assert not set(run.state_names(n_states)) & set(FALLBACKS), run.event_texts()
        assert wait_for(
            lambda: (
                run.counter("slip_filter", "jump_pairs_dropped") >= 1
                and run.counter("slip_filter", "mouse1_jumps") >= 1
            ),
            3,
        )
        run.check_safe()


def _fsr(run: Run, pub, value: float, t_ns: int) -> None:
    msg = WrenchStamped()
    msg.header.frame_id = contract.FSR_FRAME
    set_stamp(msg, t_ns)
    msg.wrench.force.z = value
    pub.publish(msg)


def test_stale_and_future_fsr_samples_are_dropped_and_counted(domain_id: int) -> None:
    with Run(domain_id) as run:
        pub = run.publisher(contract.FSR_FORCE, WrenchStamped)
        run.hold()
        n_states = run.n_states()
        t_inject = time.time_ns()
        n = 30
        for _ in range(n):
            _fsr(run, pub, 20.0, 0)  # 1970
            time.sleep(0.005)
            _fsr(run, pub, 20.0, time.time_ns() + DAY_NS)
            time.sleep(0.005)
        time.sleep(0.3)
        t_end = time.time_ns()
        assert run.commands.wait_stamped(t_end)
        opening = min(m.twist.linear.x for m in run.commands.stamped(t_inject, t_end))
        print(
            f"\n20 N fsr/force stamped 1970 / a day ahead: fastest opening command "
            f"{-opening * 1e3:.2f} mm/s"
        )
        assert opening > -0.01, opening
        assert run.state() == "hold", run.event_texts()
        assert not set(run.state_names(n_states)) & set(FALLBACKS), run.event_texts()
        # fsr/force is best effort with a depth of 5: a busy reader may lose some
        for node in ("grasp_controller", "gripper_driver", "grasp_supervisor"):
            assert wait_for(
                lambda node=node: (
                    run.counter(node, "fsr_stale_dropped") >= n // 4
                    and run.counter(node, "fsr_future_dropped") >= n // 4
                ),
                3,
            ), node
            assert any(
                level == 1 and "fsr/force samples dropped" in text
                for level, text, _ in run.diag(node, t_inject)
            ), node
        run.check_safe()


def test_fsr_loss_stops_the_fingers_within_a_few_fsr_periods(domain_id: int) -> None:
    with Run(domain_id, separate=("fsr_driver",), stale_s=STALE_S) as run:
        fsr = Timed()
        run.client.node.create_subscription(WrenchStamped, contract.FSR_FORCE.name, fsr, _deep())
        run.hold()
        victim = run.graphs[1].processes[0]
        victim.send_signal(signal.SIGSTOP)
        try:
            t_stop = time.time_ns()
            assert wait_for(lambda: run.state() == "fault", 3), run.state_names()
            time.sleep(0.3)
            t_last = max(stamp_ns(m) for _, m in fsr.snapshot())
            cmds = [(stamp_ns(m), m.twist.linear.x) for m in run.commands.stamped(t_stop - 10**9)]
            assert any(v != 0.0 and t < t_last for t, v in cmds), "no moving command before"
            # the controller acts on no force older than fsr_timeout: its last moving
            # command is stamped at most 50 ms after the last FSR stamp (70 ms: the client
            # may have missed the last FSR sample)
            reaction_s = (max(t for t, v in cmds if v != 0.0) - t_last) * 1e-9
            assert wait_for(
                lambda: [
                    kv
                    for _, _, kv in run.diag("grasp_supervisor", t_stop)
                    if kv["state"] == "fault"
                ],
                3,
            )
            faults = [
                kv for _, _, kv in run.diag("grasp_supervisor", t_stop) if kv["state"] == "fault"
            ]
            fault_s = (int(faults[0]["last_transition_ns"]) - t_last) * 1e-9
            print(
                f"\nFSR loss: last moving command stamped {reaction_s * 1e3:.1f} ms after the "
                f"last FSR stamp, supervisor fault after {fault_s * 1e3:.1f} ms"
            )
            assert reaction_s < 0.07, reaction_s
            assert fault_s < STALE_S + 0.1, fault_s
        finally:
            victim.send_signal(signal.SIGCONT)
        run.check_safe()


def test_supervisor_drops_nan_fsr_consistently(domain_id: int) -> None:
    with Run(domain_id) as run:
        pub = run.publisher(contract.FSR_FORCE, WrenchStamped)
        run.hold()
        n_states = run.n_states()
        t_inject = time.time_ns()
        sent = 0
        for burst in (1, 10, 100):
            for _ in range(burst):
                _fsr(run, pub, math.nan, time.time_ns())
                sent += 1
                time.sleep(0.004)
            time.sleep(0.5)
            assert run.state() == "hold", (burst, run.event_texts())
        assert not set(run.state_names(n_states)) & set(FALLBACKS), run.event_texts()
        assert wait_for(
            lambda: run.counter("grasp_supervisor", "fsr_nonfinite_dropped") >= sent // 4, 3
        ), run.counter("grasp_supervisor", "fsr_nonfinite_dropped")
        assert any(
            level == 1 and "fsr/force samples dropped" in text
            for level, text, _ in run.diag("grasp_supervisor", t_inject)
        )
        print(
            f"\nNaN fsr/force: {run.counter('grasp_supervisor', 'fsr_nonfinite_dropped')} "
            f"of {sent} counted by the supervisor, state hold throughout"
        )
        run.check_safe()


def test_driver_executes_no_stale_future_or_invalid_command(domain_id: int) -> None:
    with Run(domain_id, without=("grasp_controller",)) as run:
        node = run.client.node
        joints = Timed()
        node.create_subscription(JointState, contract.GRIPPER_JOINT_STATES.name, joints, _deep())
        executed = Timed()
        node.create_subscription(TwistStamped, SIM_VELOCITY_COMMAND, executed, _deep())
        pub = run.publisher(contract.GRIPPER_COMMAND, TwistStamped)
        fsr = run.publisher(contract.FSR_FORCE, WrenchStamped)
        assert wait_for(lambda: run.state() == "idle", 40)
        assert wait_for(
            lambda: (
                node.count_subscribers(contract.GRIPPER_COMMAND.name) >= 2
                and joints.last() is not None
            ),
            20,
        )

        def send(value: float, stamp_of, seconds: float) -> int:
            sent = 0
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                msg = TwistStamped()
                set_stamp(msg, stamp_of())
                msg.twist.linear.x = value
                pub.publish(msg)
                sent += 1
                time.sleep(0.002)
            return sent

        gap0 = joints.last().position[0]
        t0 = time.time_ns()
        sent = {
            "stale": send(0.02, lambda: time.time_ns() - 2 * 10**8, 0.4),  # 0.2 s ago
            "future": send(0.02, lambda: time.time_ns() + DAY_NS, 0.3),  # a day ahead
            "nonfinite": send(math.nan, time.time_ns, 0.1) + send(math.inf, time.time_ns, 0.1),
            "range": send(500.0, time.time_ns, 0.1) + send(-500.0, time.time_ns, 0.1),
        }
        _fsr(run, fsr, 500.0, time.time_ns())
        time.sleep(0.2)
        gap1 = joints.last().position[0]
        t1 = time.time_ns()
        end = time.monotonic() + 3.0  # fresh ones move the fingers
        while joints.last().position[0] > gap1 - 0.003 and time.monotonic() < end:
            send(0.02, time.time_ns, 0.05)
        gap2 = joints.last().position[0]
        print(
            f"\nstale/future/invalid commands: gap {gap0 * 1e3:.2f} -> {gap1 * 1e3:.2f} mm; "
            f"fresh ones: -> {gap2 * 1e3:.2f} mm"
        )
        assert abs(gap1 - gap0) < 1e-4, (gap0, gap1)
        assert gap1 - gap2 > 0.003, (gap1, gap2)
        moved = [m.twist.linear.x for _, m in executed.snapshot()]
        assert all(math.isfinite(v) and abs(v) <= SPEED_CAP_M_S + 1e-12 for v in moved)
        # only the fresh commands moved anything (the rogue ones carried their own stamps)
        moving = [stamp_ns(m) for _, m in executed.snapshot() if m.twist.linear.x != 0.0]
        assert moving and all(t1 <= t < time.time_ns() + 10**9 for t in moving), moving[:5]
        # gripper/command is reliable with a depth of 10: nearly all arrive and are counted
        wants = [(f"command_{reason}_dropped", max(1, n // 2)) for reason, n in sent.items()]
        for key, least in [*wants, ("fsr_range_dropped", 1)]:
            assert wait_for(
                lambda key=key, least=least: run.counter("gripper_driver", key) >= least, 3
            ), (key, run.counter("gripper_driver", key))
        assert any(
            level >= 1 and "gripper/command samples dropped" in text
            for level, text, _ in run.diag("gripper_driver", t0)
        )
        run.check_safe(commands=False)  # the commands were the test's own


def _process_state(pid: int) -> str:
    """The state letter of ``pid`` in /proc (R, S, T, ...)."""
    with open(f"/proc/{pid}/stat") as f:
        return f.read().rsplit(")", 1)[1].split()[0]


def test_resumed_controller_sends_no_executed_stale_command(domain_id: int) -> None:
    with Run(domain_id, separate=("grasp_controller",)) as run:
        executed, sent = Timed(), Timed()
        run.client.node.create_subscription(TwistStamped, SIM_VELOCITY_COMMAND, executed, _deep())
        run.client.node.create_subscription(TwistStamped, "gripper/command", sent, _deep())
        run.hold()
        victim = run.graphs[1].processes[0]
        victim.send_signal(signal.SIGSTOP)
        try:
            # t_stop once the kernel shows the process stopped: on a busy machine the test
            # process itself may run late between taking a time and sending the signal,
            # and the controller's commands until the signal landed are fresh ones.
            assert wait_for(lambda: _process_state(victim.pid) == "T", 2), "not stopped"
            t_stop = time.time_ns()
            time.sleep(0.5)
        finally:
            t_cont = time.time_ns()
            victim.send_signal(signal.SIGCONT)
        time.sleep(1.0)
        # The stopped controller computed nothing: a command stamped after the stop (with
        # 5 ms for the signal to land) comes from the backlog it took on resuming; stamped
        # more than 60 ms before the resume, it was older than the 50 ms watchdog when it
        # reached the driver. The backend's commands carry the stamp of what they execute.
        done = [(stamp_ns(m), m.twist.linear.x) for _, m in executed.snapshot()]
        stale = [
            (t, v) for t, v in done if v != 0.0 and t_stop + 5 * 10**6 < t < t_cont - 6 * 10**7
        ]
        fresh = [t for t, v in done if v != 0.0 and t >= t_cont]
        print(
            f"\nresumed controller: {len(stale)} stale commands executed; first fresh one "
            f"{(min(fresh) - t_cont) * 1e-6:.1f} ms after SIGCONT"
            if fresh
            else f"\nresumed controller: {len(stale)} stale commands executed"
        )
        assert not stale, stale[:5]
        # The commands the resumed controller computed from its backlog (stamped while it
        # was stopped, older than the watchdog) reached the driver and were dropped there.
        # How much backlog survives a 0.5 s stop depends on the transport's buffers; with
        # none (this client saw no such command) there was nothing to drop.
        backlog = [
            stamp_ns(m)
            for _, m in sent.snapshot()
            if t_stop + 5 * 10**6 < stamp_ns(m) < t_cont - 6 * 10**7
        ]
        print(f"backlog commands seen on gripper/command: {len(backlog)}")
        if backlog:
            assert wait_for(
                lambda: run.counter("gripper_driver", "command_stale_dropped") >= 1, 3
            ), len(backlog)
        run.check_safe()
