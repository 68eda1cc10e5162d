"""The node runtime: periodic deadlines, stop requests, ROS argument checks, the main()
pattern's exit codes, the fast clock, taking the newest sample and diagnostics."""

from __future__ import annotations

import gc
import itertools
import os
import signal
import threading
import time
from pathlib import Path

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.timer import Timer
from std_msgs.msg import String

from grasp_common import runtime
from grasp_common.dds_profile import PROFILE, PROFILES_ENV
from grasp_common.params import ParameterError
from grasp_common.qos import RELIABLE
from grasp_common.runtime import (
    FastClock,
    Health,
    LatestSample,
    Periodic,
    StopRequest,
    check_ros_args,
    every,
    init_ros,
    make_executor,
    run_nodes,
    spin_nodes,
)

# rclpy in this process (nodes on the default context or a private one), no other process.
pytestmark = pytest.mark.ros

MS = 1_000_000


@pytest.fixture
def ros_context(monkeypatch):
    """rclpy's default context, initialised for one test (spin_nodes checks rclpy.ok())."""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv(PROFILES_ENV, str(PROFILE))  # what the runtime sets, undone after
    rclpy.init(args=[])
    nodes: list[Node] = []
    yield nodes
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()


def _node(nodes: list[Node], name: str, sim_time: bool = False) -> Node:
    overrides = [Parameter("use_sim_time", value=True)] if sim_time else []
    node = rclpy.create_node(name, parameter_overrides=overrides, start_parameter_services=False)
    nodes.append(node)
    return node


@pytest.fixture
def restore_signals():
    """Put SIGINT and SIGTERM handlers back whatever the test did."""
    before = {s: signal.getsignal(s) for s in StopRequest.SIGNALS}
    yield before
    for s, handler in before.items():
        signal.signal(s, handler)


# --------------------------------------------------------------------------- Periodic
def _on_grid(p: Periodic, t_ns: int, phase_ns: int = 0) -> bool:
    return (t_ns - runtime._GRID_EPOCH_NS - phase_ns) % p.period_ns == 0


def test_a_period_must_be_positive() -> None:
    with pytest.raises(ValueError, match="period must be > 0"):
        Periodic(0, lambda: None)


def test_deadlines_are_on_one_grid_per_process_shifted_by_the_phase() -> None:
    now = time.monotonic_ns()
    fast, slow = Periodic(1 * MS, lambda: None), Periodic(5 * MS, lambda: None)
    shifted = Periodic(10 * MS, lambda: None, phase_ns=3 * MS)
    for p in (fast, slow):
        assert p.next_ns > now and _on_grid(p, p.next_ns)
        assert p.start_ns == p.next_ns - p.period_ns
    # periods that divide each other share deadlines: every 5 ms one is a 1 ms one too
    assert _on_grid(fast, slow.next_ns)
    assert _on_grid(shifted, shifted.next_ns, 3 * MS)
    assert not _on_grid(shifted, shifted.next_ns)


def test_run_due_calls_once_per_deadline_and_skips_the_missed_ones() -> None:
    calls: list[int] = []
    p = Periodic(10 * MS, lambda: calls.append(1))
    first = p.next_ns
    p.run_due(first - 1)
    assert calls == []
    p.run_due(first)
    assert calls == [1] and p.next_ns == first + 10 * MS
    # 3.5 periods late: one call, and the next deadline is the grid point after "now"
    late = p.next_ns + 35 * MS
    p.run_due(late)
    assert calls == [1, 1] and p.next_ns == first + 50 * MS and p.next_ns > late
    assert _on_grid(p, p.next_ns)
    p.cancel()
    p.run_due(p.next_ns + 100 * MS)
    assert calls == [1, 1]


def test_every_is_a_grid_callback_with_wall_time_and_a_timer_with_sim_time(ros_context) -> None:
    wall = _node(ros_context, "every_wall")
    periodic = every(wall, 0.01, lambda: None, phase_s=0.002)
    assert isinstance(periodic, Periodic)
    assert periodic.period_ns == 10 * MS
    assert wall.__dict__["_grasp_periodic"] == [periodic]
    sim = _node(ros_context, "every_sim", sim_time=True)
    timer = every(sim, 0.01, lambda: None)
    assert isinstance(timer, Timer)
    assert "_grasp_periodic" not in sim.__dict__


def test_spin_nodes_runs_periodic_work_on_time_until_told_to_stop(ros_context) -> None:
    node = _node(ros_context, "spin_test")
    stamps: list[int] = []
    every(node, 0.01, lambda: stamps.append(time.monotonic_ns()))
    t0 = time.monotonic()
    spin_nodes([node], until=lambda: len(stamps) >= 5, real_time=False)
    assert 5 <= len(stamps) <= 6
    assert time.monotonic() - t0 < 5.0
    gaps = [b - a for a, b in itertools.pairwise(stamps)]
    assert all(g > 5 * MS for g in gaps), gaps  # on the 10 ms grid, not in a burst


# --------------------------------------------------------------------------- executors
def test_make_executor_follows_grasp_executor(ros_context, monkeypatch) -> None:
    monkeypatch.delenv("GRASP_EXECUTOR", raising=False)
    assert type(make_executor()).__name__ == "EventsExecutor"  # rclpy's C++ executor
    monkeypatch.setenv("GRASP_EXECUTOR", "single")
    assert isinstance(make_executor(), SingleThreadedExecutor)
    monkeypatch.setenv("GRASP_EXECUTOR", "multi")
    with pytest.raises(ValueError, match="GRASP_EXECUTOR must be 'single' or 'events'"):
        make_executor()


def test_real_time_scheduling_is_off_by_default_and_checks_its_setting(monkeypatch) -> None:
    monkeypatch.delenv("GRASP_RT_PRIORITY", raising=False)
    assert runtime._real_time_scheduling() is False
    monkeypatch.setenv("GRASP_RT_PRIORITY", "0")
    assert runtime._real_time_scheduling() is False
    monkeypatch.setenv("GRASP_RT_PRIORITY", "high")
    with pytest.raises(ValueError, match="GRASP_RT_PRIORITY must be an integer"):
        runtime._real_time_scheduling()


# --------------------------------------------------------------------------- StopRequest
def _kill_self(signum: int, handler) -> None:
    # Never send a signal that the StopRequest does not handle: it would end the test run.
    assert signal.getsignal(signum) == handler
    os.kill(os.getpid(), signum)
    time.sleep(0.05)  # the handler runs in the main thread between bytecodes


def test_a_signal_interrupts_start_up_and_only_sets_the_flag_once_spinning(restore_signals) -> None:
    stop = StopRequest()
    try:
        assert stop.installed and not stop()
        with pytest.raises(KeyboardInterrupt):
            _kill_self(signal.SIGINT, stop._on_signal)
        stop.requested = False
        stop.spinning()
        _kill_self(signal.SIGTERM, stop._on_signal)
        assert stop() and stop.signum == signal.SIGTERM
    finally:
        stop.restore()
    for s, handler in restore_signals.items():
        assert signal.getsignal(s) == handler
    assert not stop.installed
    stop.restore()  # a second restore changes nothing


def test_outside_the_main_thread_a_stop_request_installs_nothing(restore_signals) -> None:
    made: list[StopRequest] = []
    thread = threading.Thread(target=lambda: made.append(StopRequest()))
    thread.start()
    thread.join()
    assert not made[0].installed
    for s, handler in restore_signals.items():
        assert signal.getsignal(s) == handler


# --------------------------------------------------------------------------- ROS arguments
def test_check_ros_args_checks_every_params_file_of_the_ros_arguments(tmp_path: Path) -> None:
    good = tmp_path / "good.yaml"
    good.write_text("/**:\n  ros__parameters:\n    rate_hz: 100.0\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters: [1, 2]\n")
    check_ros_args(["node"])
    check_ros_args(["node", "--ros-args", "--params-file", str(good)])
    check_ros_args(["node", "--params-file", str(bad)])  # not a ROS argument
    with pytest.raises(ParameterError, match=f"params file '{bad}'"):
        check_ros_args(
            ["node", "--ros-args", "--params-file", str(good), "--params-file", str(bad)]
        )


def test_init_ros_rejects_a_bad_params_file_before_initialising(tmp_path: Path) -> None:
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ParameterError, match="cannot read"):
        init_ros(["node", "--ros-args", "--params-file", str(missing)])
    assert not rclpy.ok()


def test_rcl_reasons_lose_their_source_locations() -> None:
    text = (
        "Couldn't parse parameter override rule: '-p x', at "
        "./src/rcl/arguments.c:372, at ./src/rcl/init.c:108"
    )
    assert runtime._rcl_reason(RuntimeError(text)) == (
        "Couldn't parse parameter override rule: '-p x'"
    )


# --------------------------------------------------------------------------- run_nodes
class _StopsItself(Node):
    """A node that sends its own process SIGTERM once spinning (as a supervisor would)."""

    closed = 0

    def __init__(self) -> None:
        super().__init__("stops_itself", start_parameter_services=False)
        self._handler = signal.getsignal(signal.SIGTERM)
        self._sent = False
        every(self, 0.02, self._tick)

    def _tick(self) -> None:
        if not self._sent:
            self._sent = True
            _kill_self(signal.SIGTERM, self._handler)

    def close(self) -> None:
        type(self).closed += 1


@pytest.fixture
def runtime_env(monkeypatch, restore_signals):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv(PROFILES_ENV, str(PROFILE))
    yield
    gc.unfreeze()  # run_nodes freezes what exists (a process-lifetime setting)
    rclpy.try_shutdown()


def test_run_nodes_exits_2_for_a_bad_params_file_without_initialising(
    tmp_path: Path, capsys, runtime_env
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("- not\n- a mapping\n")
    made: list[int] = []
    code = run_nodes(
        [lambda: made.append(1)], ["n", "--ros-args", "--params-file", str(bad)], prog="tool"
    )
    assert code == 2 and made == []
    err = capsys.readouterr().err
    assert err.startswith(f"tool: params file '{bad}': ") and err.count("\n") == 1
    assert not rclpy.ok()


def test_run_nodes_exits_2_naming_a_bad_parameter_and_cleans_up(
    capsys, runtime_env, restore_signals
) -> None:
    def factory():
        raise ParameterError("parameter 'rate_hz' = 0.0 is outside [1, 1000] Hz")

    assert run_nodes([factory], [], prog="tool") == 2
    assert capsys.readouterr().err == ("tool: parameter 'rate_hz' = 0.0 is outside [1, 1000] Hz\n")
    assert not rclpy.ok()
    for s, handler in restore_signals.items():
        assert signal.getsignal(s) == handler


def test_sigterm_ends_run_nodes_cleanly_with_code_0(runtime_env, restore_signals) -> None:
    _StopsItself.closed = 0
    made: list[Node] = []

    def factory() -> Node:
        made.append(_StopsItself())
        return made[-1]

    t0 = time.monotonic()
    assert run_nodes([factory], [], prog="tool") == 0
    assert time.monotonic() - t0 < 10.0
    assert _StopsItself.closed == 1 and len(made) == 1
    assert not rclpy.ok()
    for s, handler in restore_signals.items():
        assert signal.getsignal(s) == handler


# --------------------------------------------------------------------------- clock, samples
def test_fast_clock_reads_the_system_clock_without_sim_time(ros_context) -> None:
    clock = FastClock(_node(ros_context, "fast_clock"))
    assert not clock.sim_time
    before = time.time_ns()
    assert before <= clock.now_ns() <= time.time_ns()


def test_fast_clock_follows_sim_time(ros_context) -> None:
    clock = FastClock(_node(ros_context, "fast_clock_sim", sim_time=True))
    assert clock.sim_time
    assert clock.now_ns() == 0  # no /clock message yet


def _wait(predicate, timeout: float = 5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.01)
    return predicate()


def test_latest_sample_takes_the_newest_message_and_drains_in_order(ros_context) -> None:
    node = _node(ros_context, "latest_reader")
    writer = _node(ros_context, "latest_writer")
    pub = writer.create_publisher(String, "/runtime_test/chatter", RELIABLE)
    latest = LatestSample(node, String, "/runtime_test/chatter", RELIABLE)
    assert _wait(lambda: pub.get_subscription_count() >= 1)
    assert latest.take() is None
    for text in ("a", "b", "c"):
        pub.publish(String(data=text))
    # Each take() gives the newest message so far and drops the older ones unread.
    taken: list[str] = []

    def newest() -> bool:
        msg = latest.take()
        if msg is not None:
            taken.append(msg.data)
        return bool(taken) and taken[-1] == "c"

    assert _wait(newest), taken
    assert taken == sorted(set(taken)) and len(taken) <= 3
    assert latest.received == 3 and latest.take() is None
    for text in ("d", "e"):
        pub.publish(String(data=text))
    drained: list[str] = []
    assert _wait(lambda: drained.extend(m.data for m in latest.drain()) or len(drained) >= 2)
    assert drained == ["d", "e"] and latest.received == 5
    LatestSample.close(node)
    assert "_latest_samples" not in node.__dict__


@pytest.mark.parametrize("executor", ["events", "single"])
def test_latest_sample_is_a_reader_of_its_node_that_no_executor_takes_from(
    ros_context, monkeypatch, executor: str
) -> None:
    """No helper node in the graph: the reader is listed under the owning node, and
    spinning that node (either executor) leaves every message to take()."""
    monkeypatch.setenv("GRASP_EXECUTOR", executor)
    node = _node(ros_context, f"owner_{executor}")
    writer = _node(ros_context, f"writer_{executor}")
    topic = f"/runtime_test/owned_{executor}"
    pub = writer.create_publisher(String, topic, RELIABLE)
    latest = LatestSample(node, String, topic, QoSProfile(depth=50))
    assert _wait(lambda: pub.get_subscription_count() >= 1)
    (info,) = writer.get_subscriptions_info_by_topic(topic)
    assert (info.node_name, info.node_namespace) == (f"owner_{executor}", "/")
    names = writer.get_node_names()
    assert f"owner_{executor}" in names and not [n for n in names if "sampler" in n], names
    assert not list(node.subscriptions)  # not one of the node's entities: no executor sees it
    for i in range(20):
        pub.publish(String(data=str(i)))
    stop = time.monotonic() + 0.5
    spin_nodes(
        [node, writer], timeout_sec=0.05, until=lambda: time.monotonic() > stop, real_time=False
    )
    got = [m.data for m in latest.drain()]
    assert got == [str(i) for i in range(20)]
    LatestSample.close(node)


def test_latest_sample_declares_the_qos_override_parameters(ros_context) -> None:
    node = rclpy.create_node(
        "override_reader",
        start_parameter_services=False,
        parameter_overrides=[
            Parameter(
                "qos_overrides./runtime_test/over.subscription.reliability", value="best_effort"
            ),
            Parameter("qos_overrides./runtime_test/over.subscription.depth", value=7),
        ],
    )
    ros_context.append(node)
    latest = LatestSample(node, String, "/runtime_test/over", RELIABLE)
    assert latest.qos.reliability == ReliabilityPolicy.BEST_EFFORT and latest.qos.depth == 7
    assert RELIABLE.reliability == ReliabilityPolicy.RELIABLE  # the shared profile untouched
    (info,) = node.get_subscriptions_info_by_topic("/runtime_test/over")
    assert info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    param = node.get_parameter("qos_overrides./runtime_test/over.subscription.durability")
    assert param.value == "volatile"
    plain = LatestSample(node, String, "/runtime_test/plain", RELIABLE, overrides=False)
    assert plain.qos.reliability == ReliabilityPolicy.RELIABLE
    assert not node.has_parameter("qos_overrides./runtime_test/plain.subscription.depth")
    LatestSample.close(node)


def test_health_publishes_the_report_only_when_someone_reads(ros_context) -> None:
    node = _node(ros_context, "health_node")
    reader = _node(ros_context, "health_reader")
    report = (1, "stream late", {"age_s": 0.123456789, "count": 3})
    health = Health(node, lambda: report, rate_hz=2.0, hardware_id="test_hw")
    health.publish()  # no reader yet: nothing is built or sent
    diagnostics = LatestSample(reader, DiagnosticArray, "/diagnostics", RELIABLE)
    assert _wait(lambda: health._pub.has_readers())
    health.publish()
    msg = _wait(diagnostics.take)
    assert msg is not None
    (status,) = msg.status
    assert status.name == "health_node" and status.hardware_id == "test_hw"
    assert status.level == b"\x01" and status.message == "stream late"  # a byte field
    assert {v.key: v.value for v in status.values} == {"age_s": "0.123457", "count": "3"}
    assert diagnostics.received == 1
    LatestSample.close(reader)
