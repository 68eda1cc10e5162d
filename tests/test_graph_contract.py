"""The interface contract (grasp_common.contract) as another robot stack sees it, live.

A plain rclpy client of the test process (its own Context on the test's domain) subscribes
to every contract topic with the contract's QoS while the composed ``sim_grasp`` graph
(real time, the graph's defaults) grasps box1 once, then calls the services. One scenario
runs for the whole module (``live``); each test checks one part of the contract on what it
collected: advertised types and offered QoS, message classes, frame ids, SI units via
plausible ranges, rates over a 2 s window, the stamp link between ``gripper/command`` and
``slip/velocity``, late-joining transient-local readers, and the services.

The 1 kHz streams are read through :class:`grasp_common.runtime.LatestSample` (a deep reader
drained at 20 Hz), so reading ~12 kHz of messages does not load the machine; rates are
counted on the publishers' ``header.stamp`` (wall clock, ``use_sim_time`` false), so they
measure what the publishers produce and the client receives, not when the drain ran.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from rclpy.qos import HistoryPolicy, QoSProfile
from rosgraph import RosClient, ros_env
from std_srvs.srv import Trigger

from adaptive_grasp.supervisor import State
from grasp_bringup.demo import experiment_overrides, start_when_ready
from grasp_bringup.graph_runner import start_graph
from grasp_common import contract
from grasp_common.qos import for_topic, reader_for
from grasp_common.runtime import LatestSample
from gripper_sim.objects import get_object

pytestmark = [pytest.mark.graph, pytest.mark.slow]

OBJECT = "box1"
NODES = (
    "gripper_sim",
    "gripper_driver",
    "fsr_driver",
    "slip_sensor",
    "slip_filter",
    "grasp_controller",
    "grasp_supervisor",
)
WINDOW_S = 2.0  # rate window
WINDOW_START_S = 0.5  # ... starting this long after grasp/start: closing, lift, regrasp
RATE_TOL = 0.25  # +-25 % of the contract's nominal rate
JOINT_STATES_MIN_HZ = 100.0  # the design table: gripper/joint_states ">= 100 Hz"
DEPTH = 5000  # reader history: 5 s of a 1 kHz stream, far more than one 50 ms drain period
FULL_SCALE_N = 111.0  # FlexiForce A201 range, the bound of every force
TRAVEL_M = 0.09  # finger travel (ros2_ws/params/driver.yaml max_gap)
FRAMES = {
    contract.FSR_FORCE.name: contract.FSR_FRAME,
    contract.SIM_CONTACT_FORCE.name: contract.FSR_FRAME,
    contract.MOUSE1_POSITION.name: contract.FINGER_FRAME,
    contract.MOUSE2_POSITION.name: contract.FINGER_FRAME,
    contract.SLIP_VELOCITY.name: contract.FINGER_FRAME,
    contract.SLIP_DISTANCE.name: contract.FINGER_FRAME,
    contract.SIM_SURFACE.name: contract.FINGER_FRAME,
    contract.SIM_SLIP.name: contract.FINGER_FRAME,
    contract.GRIPPER_COMMAND.name: contract.GRIPPER_FRAME,
    contract.GRIPPER_JOINT_STATES.name: contract.GRIPPER_FRAME,
    contract.DESIRED_FORCE.name: contract.GRIPPER_FRAME,
    contract.DESIRED_FORCE_V.name: contract.GRIPPER_FRAME,
    contract.DESIRED_FORCE_W.name: contract.GRIPPER_FRAME,
    contract.ESTIMATES.name: contract.GRIPPER_FRAME,
}


def message_class(type_name: str) -> type:
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def contract_qos(topic: contract.Topic, depth: int = DEPTH) -> QoSProfile:
    """The QoS the graph's own readers use for ``topic`` (best effort for the streams), with
    a deeper history."""
    base = reader_for(topic)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=base.reliability,
        durability=base.durability,
    )


def stamp_s(msg: Any) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def stamp_ns(msg: Any) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _domain_id(request: pytest.FixtureRequest) -> int:
    """A fresh domain id of this session's sequence (tests/conftest.py next_domain_id)."""
    conftest = request.config.pluginmanager.get_plugin(str(Path(__file__).with_name("conftest.py")))
    return conftest.next_domain_id()


@dataclass
class Live:
    """What the client saw of one grasp."""

    messages: dict[str, list[Any]]
    types: dict[str, list[str]]
    offered: dict[str, list[Any]]
    t_click: float
    start: Any
    second_start: Any
    release: Any
    states: list[str]
    states_after_release: list[str]
    late: dict[str, tuple[float, list[str], Any, list[str]]] = field(default_factory=dict)
    exit_codes: dict[str, int] = field(default_factory=dict)
    output: list[str] = field(default_factory=list)

    def window(self, name: str) -> list[Any]:
        """The messages of ``name`` stamped in the rate window."""
        a = self.t_click + WINDOW_START_S
        return [m for m in self.messages[name] if a <= stamp_s(m) < a + WINDOW_S]


class _Drain:
    """Deep readers of every contract topic, drained by a 20 Hz timer of the client."""

    def __init__(self, client: RosClient) -> None:
        self.lock = threading.Lock()
        self.samples = {
            t.name: LatestSample(client.node, message_class(t.type), t.name, contract_qos(t))
            for t in contract.TOPICS
        }
        self.messages: dict[str, list[Any]] = {t.name: [] for t in contract.TOPICS}
        self.closed = False
        self._node = client.node
        self.timer = client.node.create_timer(0.05, self.drain)

    def drain(self) -> None:
        with self.lock:
            if self.closed:
                return
            for name, sample in self.samples.items():
                self.messages[name].extend(sample.drain())

    def close(self) -> None:
        """Drain once more, then stop (the timer may be running in the client's thread)."""
        self.drain()
        with self.lock:
            self.closed = True
            self._node.destroy_timer(self.timer)
            LatestSample.close(self._node)

    def count(self, name: str) -> int:
        with self.lock:
            return len(self.messages[name])

    def last(self, name: str) -> Any:
        with self.lock:
            return self.messages[name][-1] if self.messages[name] else None

    def wait(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.02)
        return predicate()


GROUPS = (
    ("gripper_sim", "gripper_driver", "fsr_driver"),
    ("slip_sensor", "slip_filter", "grasp_controller", "grasp_supervisor"),
)


@pytest.fixture(scope="module")
def live(request: pytest.FixtureRequest) -> Live:
    domain = _domain_id(request)
    sets, _ = experiment_overrides(get_object(OBJECT), lockstep=False)  # real time, as deployed
    env = ros_env(domain, {"GRASP_EXECUTOR": "events"})
    # Two composed processes, the plant side (with the FSR) and the slip-sensing and control
    # side, one per core:
    # one process for all seven is close to saturating a core at 1 kHz (README), and then
    # best-effort streams lose samples; the contract is checked across a process boundary.
    graphs = [
        start_graph(
            "sim_grasp", composed=True, env=env, overrides={"sets": sets, "only": list(group)}
        )
        for group in GROUPS
    ]
    graph = graphs[1]
    try:
        with RosClient(domain, "contract_client") as client:
            rx = _Drain(client)

            def state() -> str | None:
                last = rx.last(contract.GRASP_STATE.name)
                return last.data if last is not None else None

            up = rx.wait(
                lambda: (
                    state() == "idle"
                    and rx.count(contract.SLIP_VELOCITY.name) >= 200
                    and rx.count(contract.FSR_FORCE.name) >= 10
                ),
                30.0,
            )
            assert up, ("the graph did not come up", state(), graph.output("composed")[-20:])
            t_click = time.time()
            start = start_when_ready(
                lambda: client.call(Trigger, contract.GRASP_START, timeout=10.0)
            )
            second = client.call(Trigger, contract.GRASP_START, timeout=10.0)
            t_window_end = t_click + WINDOW_START_S + WINDOW_S + 0.3
            done = rx.wait(
                lambda: state() in ("hold", "fault", "timeout") and time.time() > t_window_end, 30.0
            )
            assert done, ("no hold", state())
            names = dict(client.node.get_topic_names_and_types())
            resolved = {t.name: client.node.resolve_topic_name(t.name) for t in contract.TOPICS}
            types = {t.name: names.get(resolved[t.name], []) for t in contract.TOPICS}
            offered = {
                t.name: client.node.get_publishers_info_by_topic(resolved[t.name])
                for t in contract.TOPICS
            }
            # late joiners: transient-local readers created now get the current value
            late = {}
            for t in (contract.GRASP_STATE, contract.SIM_OBJECT):
                t_sub = time.monotonic()
                got = client.subscribe(t.name, message_class(t.type), for_topic(t))
                current = rx.last(t.name)
                got.wait_until(lambda m, c=current: bool(m) and m[-1].data == c.data, 5.0)
                late[t.name] = (
                    time.monotonic() - t_sub,
                    [m.data for m in got.messages],
                    current,
                    [m.data for m in rx.messages[t.name]],
                )
            states_before = [m.data for m in rx.messages[contract.GRASP_STATE.name]]
            release = client.call(Trigger, contract.GRASP_RELEASE, timeout=10.0)
            rx.wait(lambda: state() == "idle", 10.0)
            rx.close()
            after = [m.data for m in rx.messages[contract.GRASP_STATE.name]][len(states_before) :]
    finally:
        codes = {f"group{i}": g.stop()["composed"] for i, g in enumerate(graphs)}
    return Live(
        messages=rx.messages,
        types=types,
        offered=offered,
        t_click=t_click,
        start=start,
        second_start=second,
        release=release,
        states=states_before,
        states_after_release=after,
        late=late,
        exit_codes=codes,
        output=graph.output("composed"),
    )


# --------------------------------------------------------------------------- types and QoS
@pytest.mark.parametrize("topic", contract.TOPICS, ids=lambda t: t.name)
def test_topic_type_and_offered_qos_match_the_contract(live: Live, topic) -> None:
    assert live.types[topic.name] == [topic.type], live.types[topic.name]
    offered = live.offered[topic.name]
    assert offered, f"no publisher of {topic.name}"
    want = for_topic(topic)
    for info in offered:  # what the contract says the publisher offers: reliable, always
        assert info.qos_profile.reliability == want.reliability, (info.node_name, topic.name)
        assert info.qos_profile.durability == want.durability, (info.node_name, topic.name)
    msgs = live.messages[topic.name]
    assert msgs, f"nothing received on {topic.name}"
    cls = message_class(topic.type)
    assert {type(m) for m in msgs} == {cls}


@pytest.mark.parametrize("name", sorted(FRAMES))
def test_frame_ids(live: Live, name: str) -> None:
    frames = {m.header.frame_id for m in live.messages[name]}
    assert frames == {FRAMES[name]}, frames


# --------------------------------------------------------------------------- units
def _all_within(values, lo: float, hi: float) -> bool:
    return all(math.isfinite(v) and lo <= v <= hi for v in values)


FORCES = (
    contract.FSR_FORCE,
    contract.SIM_CONTACT_FORCE,
    contract.DESIRED_FORCE,
    contract.DESIRED_FORCE_V,
    contract.DESIRED_FORCE_W,
)


@pytest.mark.parametrize("topic", FORCES, ids=lambda t: t.name)
def test_forces_are_newtons_within_the_sensor_range(live: Live, topic) -> None:
    values = [m.wrench.force.z for m in live.messages[topic.name]]
    assert _all_within(values, 0.0, FULL_SCALE_N), (min(values), max(values))
    # a grasp happened: the grip force reached the newton range (N, not kN or mN)
    if topic in (contract.FSR_FORCE, contract.SIM_CONTACT_FORCE, contract.DESIRED_FORCE):
        assert max(values) > 1.0, max(values)


def test_slip_velocities_are_metres_per_second(live: Live) -> None:
    for topic in (contract.SLIP_VELOCITY, contract.SIM_SLIP):
        v = [m.twist.linear.y for m in live.messages[topic.name]]
        w = [m.twist.angular.z for m in live.messages[topic.name]]
        assert _all_within(v, -1.0, 1.0), (topic.name, min(v), max(v))
        assert _all_within(w, -10.0, 10.0), (topic.name, min(w), max(w))
        # box1 slips translationally during the lift: mm/s, seen as 1e-4..1 m/s
        assert max(abs(x) for x in v) > 1e-4, topic.name
    v_g = [m.twist.linear.x for m in live.messages[contract.GRIPPER_COMMAND.name]]
    assert _all_within(v_g, -1.0, 1.0), (min(v_g), max(v_g))
    assert max(v_g) > 1e-4  # the fingers were commanded to close


def test_positions_are_metres(live: Live) -> None:
    for topic in (contract.MOUSE1_POSITION, contract.MOUSE2_POSITION, contract.SLIP_DISTANCE):
        y = [m.point.y for m in live.messages[topic.name]]
        assert _all_within(y, -0.1, 0.1), (topic.name, min(y), max(y))
    surface = live.messages[contract.SIM_SURFACE.name]
    assert _all_within([m.point.x for m in surface], -0.1, 0.1)
    assert _all_within([m.point.y for m in surface], -0.1, 0.1)
    assert {m.point.z for m in surface} <= {0.0, 1.0}
    # the mice saw surface motion (counts of 6.35e-6 m) during the lift
    moved = max(abs(m.point.y) for m in live.messages[contract.MOUSE1_POSITION.name])
    assert moved > 6.35e-6, moved


def test_joint_states_are_opening_velocity_and_force(live: Live) -> None:
    msgs = live.messages[contract.GRIPPER_JOINT_STATES.name]
    assert all(
        len(m.name) == len(m.position) == len(m.velocity) == len(m.effort) >= 1 for m in msgs
    )
    assert _all_within([m.position[0] for m in msgs], 0.0, TRAVEL_M)
    assert _all_within([m.effort[0] for m in msgs], 0.0, FULL_SCALE_N)
    assert _all_within([m.velocity[0] for m in msgs], -1.0, 1.0)
    openings = [m.position[0] for m in msgs]
    assert max(openings) - min(openings) > 0.001  # the fingers moved by millimetres


def test_estimates_state_event_object_and_diagnostics(live: Live) -> None:
    est = live.messages[contract.ESTIMATES.name]
    assert _all_within([m.vector.x for m in est], 0.0, FULL_SCALE_N)
    assert _all_within([m.vector.y for m in est], 0.0, FULL_SCALE_N)
    assert _all_within([m.vector.z for m in est], -math.pi / 2, math.pi / 2)
    names = {s.value for s in State}
    assert {m.data for m in live.messages[contract.GRASP_STATE.name]} <= names
    for m in live.messages[contract.GRASP_EVENT.name]:
        moved, _, reason = m.data.partition(": ")
        before, arrow, after = moved.partition(" -> ")
        assert arrow and before in names and after in names and reason, m.data
    obj = json.loads(live.messages[contract.SIM_OBJECT.name][-1].data)
    assert obj["name"] == OBJECT
    assert obj["f_gt_n"] == pytest.approx(get_object(OBJECT).f_gt_n)
    statuses = [s for m in live.messages[contract.DIAGNOSTICS.name] for s in m.status]
    assert {s.name for s in statuses} >= set(NODES)
    assert all(s.level[0] in (0, 1, 2, 3) for s in statuses)


# --------------------------------------------------------------------------- rates
RATED = [t for t in contract.TOPICS if t.rate_hz is not None and t is not contract.DIAGNOSTICS]


@pytest.mark.parametrize("topic", RATED, ids=lambda t: t.name)
def test_rate_over_a_2s_window(live: Live, topic) -> None:
    """Messages stamped in a 2 s window of the grasp, against the contract's nominal rate.

    +-25 % for every stream. Measured on a 2-core machine with the graph in its two
    processes and nothing else busy: fsr/force 62.5 Hz, the 1 kHz streams 960-1000 Hz, the
    100 Hz ones 96-100 Hz (the executor's timers fall behind by a few percent, hence the
    margin). With all seven nodes in one Python thread the 1 kHz chain was seen at 683 Hz
    (best-effort samples lost behind a saturated core), and CPU-heavy work beside the graph
    can starve it further; the contract is then not met and the test says so, with the
    load average in the message.
    gripper/joint_states is checked against the table's bound, >= 100 Hz, not its 200 Hz
    default (measured 140-200 Hz: the driver's timer shares the process with the 1 kHz loop).
    """
    rate = len(live.window(topic.name)) / WINDOW_S
    load = f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    if topic is contract.GRIPPER_JOINT_STATES:
        assert JOINT_STATES_MIN_HZ <= rate <= topic.rate_hz * (1 + RATE_TOL), (rate, load)
    else:
        assert abs(rate - topic.rate_hz) <= RATE_TOL * topic.rate_hz, (rate, topic.rate_hz, load)


def test_diagnostics_rate_per_node(live: Live) -> None:
    """Each node's status at 1-10 Hz (the table), counted over the whole scenario."""
    stamps: dict[str, list[float]] = {}
    for m in live.messages[contract.DIAGNOSTICS.name]:
        for s in m.status:
            stamps.setdefault(s.name, []).append(stamp_s(m))
    for node in NODES:
        ts = sorted(stamps[node])
        rate = (len(ts) - 1) / (ts[-1] - ts[0])
        assert 1.0 <= rate <= 10.0, (node, rate)


def test_command_carries_the_stamp_of_its_slip_sample(live: Live) -> None:
    """Every command's stamp is a slip/velocity stamp.

    The client's best-effort slip/velocity reader may itself miss a few samples (measured:
    0-8 of ~1500 in the window, under load); a command whose sample the client missed must
    then fall in a gap of the received slip stream (neighbours more than 1.5 periods apart),
    and at least 99 % must match exactly. A command stamped with anything else fails.
    """
    import bisect

    slip = sorted({stamp_ns(m) for m in live.messages[contract.SLIP_VELOCITY.name]})
    present = set(slip)
    commands = [stamp_ns(m) for m in live.window(contract.GRIPPER_COMMAND.name)]
    assert commands
    assert commands == sorted(commands)  # one command per sample, in order
    period_ns = 1e9 / contract.SLIP_VELOCITY.rate_hz
    unmatched = [s for s in commands if s not in present]
    for s in unmatched:
        i = bisect.bisect(slip, s)
        assert 0 < i < len(slip) and slip[i] - slip[i - 1] > 1.5 * period_ns, (
            f"command stamp {s} is not the stamp of any slip sample"
        )
    assert len(unmatched) <= 0.01 * len(commands), (len(unmatched), len(commands))


# --------------------------------------------------------------------------- QoS, services
@pytest.mark.parametrize("name", [contract.GRASP_STATE.name, contract.SIM_OBJECT.name])
def test_late_transient_local_subscriber_gets_the_current_value(live: Live, name: str) -> None:
    """The current value comes last; the writer's history may bring some before it first.

    A reader of depth 1 keeps only the newest sample, but the executor can take one while
    the rest of the history is still on the way (seen: 'regrasp', then 'hold'; 'idle',
    then 'hold'): what it gets is the history in its order, with gaps, ending in the
    current value.
    """
    waited, got, current, history = live.late[name]
    assert got, f"a late subscriber to {name} got nothing in 5 s"
    assert got[-1] == current.data, (got, current.data)
    rest = iter(history)
    assert all(value in rest for value in got), (got, history)  # in the history's order
    assert waited < 2.0, waited  # at once: discovery and matching only, no new publication


def test_services_start_busy_release(live: Live) -> None:
    assert live.start.success, live.start.message
    assert not live.second_start.success, (live.second_start.message, live.states)
    assert live.second_start.message.strip(), "a refusal must say why"
    assert live.states[-1] == "hold", live.states
    assert {"closing", "regrasp"} <= set(live.states), live.states
    assert live.release.success, live.release.message
    assert live.states_after_release[-1] == "idle", live.states_after_release
    assert "releasing" in live.states_after_release


def test_graph_stopped_cleanly(live: Live) -> None:
    assert live.exit_codes == {"group0": 0, "group1": 0}, "\n".join(live.output[-40:])
