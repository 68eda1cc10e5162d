"""Faults of the graph's life cycle over DDS: repeated and concurrent clicks, shutdown,
killed processes, a recorder under load. Every process is started and stopped by PID.

* A second grasp after a release, without ``sim/reset``: the arm lifts again from where it
  is and the object, back on its base, is lifted off it again before the hold (the
  supervisor's "lifted" is the time spent in ``lifting``: a lift that does not happen must
  not end in a hold). With the base removed by the first lift, the second grasp faults
  with the lift service's reason.
* 50 concurrent ``grasp/start`` calls: every call is answered, one starts the grasp, the
  others are refused with the reason.
* 20 SIGINTs of ``grasp_graph`` (composed, composed in lockstep, one process per node; as
  soon as the graph is up, and during a grasp): exit 0, every process code 0, no traceback
  or FATAL line.
* A node SIGKILLed under ``grasp_graph``: the runner removes the shared-memory files the
  node left in /dev/shm (those no live process holds).
* ``grasp/state`` flipped at 1 kHz by the supervisor node's own publisher while the
  recorder is stalled: the bag holds every state.
"""

from __future__ import annotations

import os
import re
import signal
import sys
import threading
import time
from pathlib import Path

import pytest
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph import Collector, RosClient, ros_env, start_process, wait_for
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_bringup.demo import LOCKSTEP_SETS, start_when_ready
from grasp_bringup.graph_runner import GraphProcess, start_graph
from grasp_bringup.shm import MIN_AGE_S, SHM_DIR, fastdds_files, is_fastdds_name, is_locked
from grasp_common.qos import SENSOR_DATA

pytestmark = [pytest.mark.graph, pytest.mark.slow]

LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
BOX1 = {"sets": [("gripper_sim", "object", "box1"), ("grasp_supervisor", "contact_force_n", "1.7")]}
ENV = {"GRASP_EXECUTOR": "events"}


def _composed(domain_id: int) -> GraphProcess:
    return start_graph("sim_grasp", composed=True, env=ros_env(domain_id, ENV), overrides=BOX1)


def _states(collector: Collector) -> list[str]:
    return [m.data for m in collector.messages]


def _wait_state(
    collector: Collector, names: tuple[str, ...], timeout: float, after: int = 0
) -> str:
    """The first state in ``names`` published after the first ``after`` states."""

    def reached(msgs: list) -> bool:
        return any(m.data in names for m in msgs[after:])

    assert collector.wait_until(reached, timeout), _states(collector)
    return next(m.data for m in collector.messages[after:] if m.data in names)


def _height_mm(truth: list) -> float:
    """The object's latest height above its base (sim/slip linear.z), mm."""
    return truth[-1].twist.linear.z * 1e3


# --------------------------------------------------------------------------- false hold
def test_second_grasp_without_reset_lifts_the_object_again(domain_id: int) -> None:
    graph = _composed(domain_id)
    try:
        with RosClient(domain_id) as client:
            state = client.subscribe("grasp/state", String, LATCHED)
            events = client.subscribe("grasp/event", String, LATCHED)
            truth = client.subscribe("sim/slip", TwistStamped, SENSOR_DATA)
            _wait_state(state, ("idle",), 30)

            def grasp() -> None:
                n = len(state)
                resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
                assert resp.success, resp.message
                assert _wait_state(state, ("hold", "fault", "timeout"), 30, n) == "hold", "; ".join(
                    m.data for m in events.messages[-4:]
                )
                # held while the arm goes on lifting: the object rises off its base
                assert truth.wait_until(lambda m: _height_mm(m) > 10.0, 6), (
                    _height_mm(truth.messages),
                    [m.data for m in events.messages],
                )

            grasp()
            n = len(state)
            assert client.call(Trigger, "grasp/release", timeout=5).success
            _wait_state(state, ("idle",), 10, n)
            assert truth.wait_until(lambda m: abs(m[-1].twist.linear.z) < 1e-6, 5), (
                "the released object did not land on its base"
            )
            grasp()  # the object as it is: on its base again, the arm still up
    finally:
        graph.stop()


def test_second_grasp_after_the_base_was_removed_faults_with_the_reason(domain_id: int) -> None:
    overrides = {"sets": [*BOX1["sets"], ("gripper_sim", "lift_mode", "remove_base")]}
    graph = start_graph(
        "sim_grasp", composed=True, env=ros_env(domain_id, ENV), overrides=overrides
    )
    try:
        with RosClient(domain_id) as client:
            state = client.subscribe("grasp/state", String, LATCHED)
            events = client.subscribe("grasp/event", String, LATCHED)
            _wait_state(state, ("idle",), 30)
            resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
            assert resp.success, resp.message
            _wait_state(state, ("regrasp",), 20)  # the base is gone
            n = len(state)
            assert client.call(Trigger, "grasp/release", timeout=5).success
            _wait_state(state, ("idle",), 10, n)
            n = len(state)
            assert client.call(Trigger, "grasp/start", timeout=5).success
            assert _wait_state(state, ("hold", "fault", "timeout"), 20, n) == "fault"
            # from lifting, or from the regrasp when slip came before the lift's answer
            assert events.wait_until(lambda m: "-> fault" in m[-1].data, 5), [
                m.data for m in events.messages
            ]
            text = events.messages[-1].data
            # With the base gone the first release dropped the box, and the plant keeps a
            # lost object sliding under the mice (a known limitation): the mice may see it
            # fall faster than a surface can move, the filter drops those pairs and the
            # grasp faults on the stale slip stream before it reaches the lift. Either way
            # it faults with a reason and never holds.
            lift_failed = "fault: lift failed" in text and "sim/reset" in text
            assert lift_failed or "closing -> fault: slip stream stale" in text, text
            assert "hold" not in _states(state)[n:], _states(state)
    finally:
        graph.stop()


# --------------------------------------------------------------------------- concurrent calls
CONCURRENT = 50
# Fast DDS delivers every response of a service to every client reader of it, each client
# keeping its own: a caller among many needs a client history deeper than the burst (with
# rclpy's default of 10 a client may find its own response pushed out by the others').
CALLER = QoSProfile(depth=2 * CONCURRENT, reliability=ReliabilityPolicy.RELIABLE)


def test_fifty_concurrent_starts_are_all_answered(domain_id: int) -> None:
    graph = _composed(domain_id)
    try:
        with RosClient(domain_id) as client:
            state = client.subscribe("grasp/state", String, LATCHED)
            _wait_state(state, ("idle",), 30)
            # the supervisor refuses a click until both of its streams are fresh
            fsr = client.subscribe("fsr/force", WrenchStamped, SENSOR_DATA)
            slow = client.subscribe("slip/velocity_slow", TwistStamped, SENSOR_DATA)
            assert fsr.wait_for_count(20, 10) and slow.wait_for_count(20, 10), "no streams"
            clients = [
                client.node.create_client(Trigger, "grasp/start", qos_profile=CALLER)
                for _ in range(CONCURRENT)
            ]
            assert all(c.wait_for_service(timeout_sec=10) for c in clients)
            done = threading.Semaphore(0)
            go = threading.Barrier(CONCURRENT)
            futures: list = [None] * CONCURRENT

            def call(i: int) -> None:
                go.wait()
                futures[i] = clients[i].call_async(Trigger.Request())
                futures[i].add_done_callback(lambda _f: done.release())

            threads = [threading.Thread(target=call, args=(i,)) for i in range(CONCURRENT)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            deadline = time.monotonic() + 15
            answered = 0
            while answered < CONCURRENT and done.acquire(
                timeout=max(0.0, deadline - time.monotonic())
            ):
                answered += 1
            responses = [f.result() for f in futures if f.done() and f.result() is not None]
            assert len(responses) == CONCURRENT, f"{len(responses)} of {CONCURRENT} answered"
            accepted = [r for r in responses if r.success]
            assert len(accepted) == 1, [r.message for r in responses]
            refusals = {r.message for r in responses if not r.success}
            assert all(m.strip() for m in refusals), refusals
            _wait_state(state, ("closing",), 5)
            assert client.call(Trigger, "grasp/release", timeout=5).success
    finally:
        graph.stop()


# --------------------------------------------------------------------------- clean shutdown
GRAPH_CLI = str(Path(sys.executable).parent / "grasp_graph")
NODES = (
    "gripper_sim",
    "gripper_driver",
    "fsr_driver",
    "slip_sensor",
    "slip_filter",
    "grasp_controller",
    "grasp_supervisor",
)
# The nodes that take 1 kHz streams over DDS when each runs in its own process (where
# rclpy's KeyboardInterrupt used to land in a subscription callback), and their source.
STREAM_NODES = ("gripper_sim", "slip_sensor", "slip_filter", "grasp_controller")
# (mode, grasp first, nodes) of each run: 20 SIGINTs, as soon as the graph is up and during
# a grasp; composed in lockstep too (a graph whose executor is never idle).
SIGINT_RUNS = (
    [("composed", False, NODES)] * 12
    + [("lockstep", False, NODES)] * 2
    + [("composed", True, NODES)]
    + [("processes", False, STREAM_NODES)] * 4
    + [("processes", True, NODES)]
)
BAD_OUTPUT = ("Traceback", "FATAL", "Exception", "Error occurred", "context is invalid")


def _sigint_run(
    client: RosClient, mode: str, grasp: bool, nodes: tuple[str, ...]
) -> tuple[int | None, str]:
    """Start the graph (``nodes`` of it) with the CLI, SIGINT it once it is up (or in a
    grasp); the exit code and output."""
    sets = [
        ("gripper_sim", "object", "box1"),
        ("grasp_supervisor", "contact_force_n", "1.7"),
        *(LOCKSTEP_SETS if mode == "lockstep" else []),
    ]
    cmd = [GRAPH_CLI, "sim_grasp", *(["--composed"] if mode != "processes" else [])]
    if nodes != NODES:
        cmd += ["--only", *nodes]
    for node, param, value in sets:
        if node in nodes or node == "*":
            cmd += ["--set", f"{node}.{param}={value}"]
    state, events = Collector(), Collector()
    sub = client.node.create_subscription(String, "grasp/state", state, LATCHED)
    sub_events = client.node.create_subscription(String, "grasp/event", events, LATCHED)
    proc = start_process(cmd, ros_env(client.domain_id, ENV), name="grasp_graph")
    try:
        up = wait_for(
            lambda: (
                set(nodes) <= set(client.node.get_node_names())
                and ("grasp_supervisor" not in nodes or len(state) > 0)
            ),
            40,
        )
        assert up, proc.text()[-3000:]
        if grasp:
            # SIGINT while a grasp runs (the 1 kHz streams and the lift in flight): once the
            # grasp is in its lift or regrasp, or 5 s after it started whatever its state
            # (the subject is the shutdown; a grasp that faulted on a loaded machine is
            # printed, not failed)
            resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
            assert resp.success, resp.message
            _wait_state(state, ("closing",), 5)
            if not state.wait_until(lambda m: m[-1].data in ("lifting", "regrasp"), 5):
                print(f"grasp not in lift or regrasp at the SIGINT ({mode}): {_states(events)}")
        proc.send_signal(signal.SIGINT)
        return proc.wait(20), proc.text()
    finally:
        proc.stop()
        client.node.destroy_subscription(sub)
        client.node.destroy_subscription(sub_events)


@pytest.mark.timeout(240)
def test_sigint_stops_the_graph_cleanly_every_time(domain_id: int) -> None:
    failures = []
    t0 = time.monotonic()
    for i, (mode, grasp, nodes) in enumerate(SIGINT_RUNS):
        # A client of its own per run: it knows only the graph that is up. A long-lived one
        # may keep the names of an exited graph whose removal announcement it missed (UDP, a
        # loaded machine) until their lease ends: beside a busy loop, once, every run's
        # seven names for more than 30 s.
        with RosClient(domain_id) as client:
            code, text = _sigint_run(client, mode, grasp, nodes)
            stopped = [line for line in text.splitlines() if "] stopped (" in line]
            bad = [line for line in text.splitlines() if any(b in line for b in BAD_OUTPUT)]
            if (
                code != 0
                or bad
                or not stopped
                or "signal" in stopped[-1]
                or any(f"code {c}" in stopped[-1] for c in range(1, 256))
            ):
                lines = text.splitlines()
                first = next(
                    (n for n, line in enumerate(lines) if any(b in line for b in BAD_OUTPUT)),
                    len(lines),
                )
                failures.append(
                    f"run {i} ({mode}{', in a grasp' if grasp else ''}): exit "
                    f"{code}; {stopped[-1:]}; {bad[:6]}\n"
                    + "\n".join(lines[max(0, first - 3) : first + 40])
                )
    elapsed = time.monotonic() - t0
    assert not failures, "\n".join(failures)
    print(f"{len(SIGINT_RUNS)} SIGINTs in {elapsed:.0f} s")


# Seconds from the start of the runner to its SIGINT: while the interpreters import
# (rclpy, numpy, scipy, rosbags), while rclpy starts and the nodes are built, and once the
# first of them spin; on a loaded machine each comes later.
STARTUP_SIGINT_DELAYS_S = (0.1, 0.4, 0.8, 1.5, 3.0)


@pytest.mark.timeout(240)
@pytest.mark.parametrize("mode", ["processes", "composed"])
def test_sigint_while_the_graph_starts_stops_it_cleanly(domain_id: int, mode: str) -> None:
    """A stop at any moment of the start-up: exit 0, every node exits 0, no traceback."""
    failures = []
    cmd = [GRAPH_CLI, "sim_grasp", *(["--composed"] if mode == "composed" else [])]
    for delay in STARTUP_SIGINT_DELAYS_S:
        proc = start_process(cmd, ros_env(domain_id, ENV), name="grasp_graph")
        try:
            time.sleep(delay)
            proc.send_signal(signal.SIGINT)
            code = proc.wait(30)
            text = proc.text()
        finally:
            proc.stop()
        lines = text.splitlines()
        stopped = [line for line in lines if "] stopped (" in line]
        bad = [line for line in lines if any(b in line for b in BAD_OUTPUT)]
        # the runner itself may still have been importing: then it started nothing
        runner_only = not stopped and lines[-1:] == ["grasp_graph: stopped while starting"]
        clean = stopped and all(
            part.endswith("code 0") for part in stopped[-1].split("(", 1)[1].rstrip(")").split(", ")
        )
        if code != 0 or bad or not (clean or runner_only):
            failures.append(f"SIGINT after {delay} s: exit {code}\n" + "\n".join(lines[-40:]))
    assert not failures, "\n\n".join(failures)


# --------------------------------------------------------------------------- shared memory
def _shm_mapped_by(pid: int) -> set[str]:
    """The Fast DDS files of /dev/shm that process ``pid`` maps, with their lock files."""
    names = set()
    with open(f"/proc/{pid}/maps") as f:
        for line in f:
            at = line.find(f"{SHM_DIR}/")
            if at >= 0:
                names.add(line[at + len(str(SHM_DIR)) + 1 :].strip())
    names = {n for n in names if is_fastdds_name(n)}
    return names | {
        f"{n}{s}" for n in names for s in ("_el", "_sl") if (SHM_DIR / f"{n}{s}").exists()
    }


def test_runner_removes_the_shared_memory_files_of_a_killed_node(domain_id: int) -> None:
    """The project's profiles use no shared memory; with Fast DDS' own transports (a user's
    configuration, here ``GRASP_FASTDDS_PROFILE=0``) a killed node leaves files in /dev/shm
    and the runner removes them."""
    cmd = [GRAPH_CLI, "sim_grasp", "--only", "gripper_sim", "slip_sensor"]
    before = fastdds_files()  # a node may reuse stale port files older than the graph
    proc = start_process(
        cmd, ros_env(domain_id, {**ENV, "GRASP_FASTDDS_PROFILE": "0"}), name="grasp_graph"
    )
    try:
        line = proc.wait_for_output(re.compile(r"^\s+slip_sensor\s+\d+\s"), 30)  # PID table
        assert line, proc.text()
        victim = int(line.split()[1])
        # its own segment and ports exist, and are old enough to be judged
        assert wait_for(lambda: any(n.endswith("_el") for n in _shm_mapped_by(victim)), 30)
        time.sleep(MIN_AGE_S + 0.5)
        files = _shm_mapped_by(victim) - before
        own = [n for n in files if n.endswith("_el")]
        assert any(re.match(r"^fastrtps_[0-9a-z]{16}_el$", n) for n in own), files
        os.kill(victim, signal.SIGKILL)
        assert proc.wait(20) == 1, proc.text()[-2000:]
        text = proc.text()
        assert "exited with signal SIGKILL" in text and re.search(
            r"removed \d+ Fast DDS shared-memory file\(s\) in /dev/shm left by 'slip_sensor' "
            r"\(signal SIGKILL\)",
            text,
        ), text[-2000:]
        # every file the killed node made is gone, except those a live process still holds
        left = [
            n
            for n in files
            if (SHM_DIR / n).exists()
            and not (n.endswith(("_el", "_sl")) and is_locked(SHM_DIR / n))
            and not any(is_locked(SHM_DIR / f"{n}{s}") for s in ("_el", "_sl"))
        ]
        assert not left, (left, sorted(files))
        assert not any((SHM_DIR / n).exists() for n in own), own
    finally:
        proc.stop()


# --------------------------------------------------------------------------- recorder
BAG_NODES = Path(__file__).resolve().parent / "bag_nodes"
GRASP_BAG = str(Path(sys.executable).parent / "grasp_bag")
FLIPS = 400


def test_recorder_under_load_keeps_every_state_transition(domain_id: int, tmp_path: Path) -> None:
    """grasp/state flipped at 1 kHz by the supervisor node's own publisher while the
    recorder is stalled (SIGSTOP, as a recorder starved of CPU) and a 2 kHz stream fills its
    queue: the bag holds every state, in order."""
    from adaptive_grasp.supervisor import State
    from grasp_bag.reader import open_bag

    env = ros_env(domain_id)
    bag = tmp_path / "states"
    recorder = start_process(
        [GRASP_BAG, "record", "-o", str(bag), "grasp/state", "gripper/command"],
        env,
        name="recorder",
    )
    stream = start_process(
        [
            sys.executable,
            str(BAG_NODES / "sequence_publisher.py"),
            "stream",
            "--topic",
            "gripper/command",
            "--rate",
            "2000",
            "--log",
            str(tmp_path / "stream.txt"),
        ],
        env,
        name="stream",
    )
    flipper = start_process(
        [
            sys.executable,
            str(BAG_NODES / "state_flipper.py"),
            "--count",
            str(FLIPS),
            "--rate",
            "1000",
        ],
        env,
        name="flipper",
    )
    try:
        assert stream.wait_for_output("READY", 30), stream.text()
        assert flipper.wait_for_output("READY", 30), flipper.text()
        recorder.send_signal(signal.SIGSTOP)
        try:
            assert flipper.wait_for_output("DONE", 30), flipper.text()
            time.sleep(0.3)
        finally:
            recorder.send_signal(signal.SIGCONT)
        time.sleep(3.0)  # lost samples are asked for again and re-sent
    finally:
        flipper.stop()
        stream.stop()
        recorder.stop(10)
    assert recorder.returncode == 0, recorder.text()
    recorded = [m.data for _, _, m in open_bag(bag).messages(["/grasp/state"])]
    states = [s.value for s in State]
    sent = ["idle"] + [states[i % len(states)] for i in range(FLIPS)]
    first = next((i for i, (a, b) in enumerate(zip(recorded, sent, strict=False)) if a != b), None)
    assert recorded == sent, f"{len(recorded)} of {len(sent)} states recorded, first gap at {first}"
