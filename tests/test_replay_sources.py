"""``source:=replay`` of ``fsr_driver`` and ``slip_sensor``: bag in, live-like streams out.

* The replay core (:class:`fsr_driver.sources.BagReplay`, :class:`ReplayTimeline`) on small
  bags written by the test: pairing by stamp, exact stamp spacing, offset, rate, loop.
* Bad input (missing bag, bag without the topic, truncated bag) stops either driver at
  start-up with exit code 2 and a message naming the parameter.
* Regression: a grasp of the simulated graph (real time, box1) is recorded with
  ``grasp_bag record --all``; then only the two replay drivers, ``slip_filter`` and
  ``grasp_controller`` run on the bag (``grasp/state`` published by the test at the
  recorded times) and their outputs are recorded again. Samples are matched by stamp (the
  replayed stamps are the recorded ones plus the constant ``stamp_offset_ns`` the replay
  reports), and

  - ``slip/velocity`` equals the recorded one within ``V_TOL`` = 1e-9 m/s (and
    ``W_TOL`` = 1e-7 rad/s, the same bound divided by d = 35 mm): the filter is
    deterministic and gets the recorded positions with the recorded ``dt``. Excluded:
    the first ``TRANSIENT_S`` of the replay (the replayed filter starts from a fresh state,
    the live one had run before) and the ``TRANSIENT_S`` after any pair that one run
    processed and the other did not (a sample lost by DDS); at most 5 % may be excluded.
  - ``grasp/desired_force`` equals the recorded one within ``FD_TOL`` = 0.05 N over the
    regrasp and hold, excluding ``SWITCH_WINDOW`` samples after each mode switch. The
    controller is deterministic for identical inputs, but the mode switches arrive from a
    different process (the test, at the recorded receive times) and may land a few slip
    samples away from the live ones: in regrasp each sample of shift changes a_hat g by
    gamma1 g v dt (35 * 9.81 * 0.005 * 1e-3 = 1.7 mN at 5 mm/s); the held force is frozen
    from the latest fsr/force at the switch, whose 62.5 Hz samples may also fall a few ms
    differently. The measured differences are printed.
"""

from __future__ import annotations

import shutil
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, WrenchStamped
from rclpy.serialization import serialize_message
from rosgraph import RosClient, ros_env, running, start_process
from std_msgs.msg import String
from std_srvs.srv import Trigger

from fsr_driver.sources import BagReplay, ReplayTimeline
from grasp_bringup.bag.writer import BagWriter
from grasp_bringup.graph_runner import start_graph
from grasp_common import contract
from grasp_common.bag_reader import open_bag
from grasp_common.qos import RELIABLE, TRANSIENT_LOCAL

BIN = Path(sys.executable).parent
PARAMS = Path(__file__).resolve().parents[1] / "ros2_ws" / "params"
POINT = contract.MOUSE1_POSITION.type
WRENCH = contract.FSR_FORCE.type

V_TOL = 1e-9  # m/s
W_TOL = V_TOL / 0.035  # rad/s: w = (v2 - v1) / d
FD_TOL = 0.05  # N
TRANSIENT_S = 0.15
SWITCH_WINDOW = 20  # slip samples (20 ms) after each mode switch
LEAD_S = 1.0  # replay starts this long before the grasp/start


# --------------------------------------------------------------------------- bag helpers
def _point(stamp_ns: int, y: float) -> PointStamped:
    m = PointStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    m.point.y = y
    return m


def _wrench(stamp_ns: int, f: float) -> WrenchStamped:
    m = WrenchStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    m.wrench.force.z = f
    return m


def write_bag(path: Path, streams: dict[str, tuple[str, list[tuple[int, object]]]]) -> Path:
    """A bag with ``{topic: (type, [(log_ns, msg), ...])}``, messages in log-time order."""
    writer = BagWriter(path)
    items = []
    for topic, (msgtype, msgs) in streams.items():
        cid = writer.add_topic(topic, msgtype)
        items += [(log, cid, msg) for log, msg in msgs]
    for log, cid, msg in sorted(items, key=lambda x: x[0]):
        writer.write(cid, log, serialize_message(msg), log)
    writer.close()
    return path


def _series(bag_path: Path, topic: str, value) -> tuple[np.ndarray, np.ndarray]:
    """Header stamps (ns) and values of one topic of a bag, in stamp order."""
    bag = open_bag(bag_path)
    name = next(t for t in bag.topics() if t.lstrip("/") == topic)
    stamps, values = [], []
    for _, _, msg in bag.messages([name]):
        stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
        values.append(value(msg))
    order = np.argsort(stamps, kind="stable")
    return np.asarray(stamps, dtype=np.int64)[order], np.asarray(values)[order]


# --------------------------------------------------------------------------- replay core
def test_bag_replay_pairs_the_mouse_streams_by_stamp(tmp_path: Path) -> None:
    t0 = 1_700_000_000_000_000_000
    stamps = [t0 + k * 1_000_000 for k in range(6)]
    m1 = [(s + 200_000, _point(s, 1e-3 * k)) for k, s in enumerate(stamps)]
    m2 = [(s + 300_000, _point(s, -1e-3 * k)) for k, s in enumerate(stamps) if k != 3]
    bag = write_bag(tmp_path / "b", {
        "/other": (WRENCH, [(t0 - 50_000_000, _wrench(t0, 1.0))]),  # the bag starts here
        "/slip_sensor/sensor1/position": (POINT, m1),
        "/slip_sensor/sensor2/position": (POINT, m2)})
    r = BagReplay.load(str(bag), [("replay_topic1", "slip_sensor/sensor1/position"),
                                  ("replay_topic2", "slip_sensor/sensor2/position")],
                       POINT, lambda m: m.point.y)
    kept = [0, 1, 2, 4, 5]
    assert r.unpaired == 1  # mouse 1's sample 3 has no partner
    assert r.stamps_ns.tolist() == [stamps[k] for k in kept]
    np.testing.assert_array_equal(r.values[:, 0], [1e-3 * k for k in kept])
    np.testing.assert_array_equal(r.values[:, 1], [-1e-3 * k for k in kept])
    # bag time: stamp spacing, anchored at the first sample's log time after the bag start
    assert r.positions_ns.tolist() == [50_200_000 + s - stamps[0]
                                       for s in r.stamps_ns.tolist()]


def test_timeline_keeps_the_stamp_spacing_and_honours_offset_rate_loop() -> None:
    pos = np.array([10, 13, 17, 30], dtype=np.int64) * 1_000_000
    tl = ReplayTimeline(pos, start_offset_s=0.012)
    tl.start(5_000_000_000)
    idx, stamps = tl.due(5_000_000_000 + 5_000_000)  # 17 ms is due at t0 + 5 ms
    assert idx.tolist() == [1, 2]
    assert (stamps - 5_000_000_000).tolist() == [1_000_000, 5_000_000]
    assert tl.due(5_000_000_000 + 5_000_000)[0].size == 0  # each sample once
    idx, stamps = tl.due(10**10)
    assert idx.tolist() == [3] and tl.finished
    fast = ReplayTimeline(pos, rate=2.0)
    fast.start(0)
    assert fast.due(10**9)[1].tolist() == [5_000_000, 6_500_000, 8_500_000, 15_000_000]
    looped = ReplayTimeline(pos, loop=True)
    looped.start(0)
    idx, stamps = looped.due(60_000_000)
    # pass length = last sample + median spacing (4 ms): the second pass starts at 34 ms
    assert idx.tolist() == [0, 1, 2, 3, 0, 1, 2]
    assert stamps.tolist()[4:] == [44_000_000, 47_000_000, 51_000_000]
    assert looped.passes == 1 and not looped.finished
    late = ReplayTimeline(pos)
    late.start(0, now_ns=15_000_000)  # joining late skips what is already past
    assert late.due(15_000_000)[0].size == 0 and late.skipped == 2
    with pytest.raises(ValueError, match="beyond the last sample"):
        ReplayTimeline(pos, start_offset_s=0.031)


# --------------------------------------------------------------------------- bad input
@pytest.fixture(scope="module")
def bad_bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("bad_bags")
    t0 = 1_700_000_000_000_000_000
    state = String(data="idle")
    no_topic = write_bag(base / "no_topic", {"/grasp/state": ("std_msgs/msg/String",
                                                             [(t0, state)])})
    good = write_bag(base / "good", {
        "/fsr/force": (WRENCH, [(t0 + k * 16_000_000, _wrench(t0 + k * 16_000_000, 1.0))
                                for k in range(200)]),
        "/slip_sensor/sensor1/position": (POINT, [(t0 + k * 1_000_000,
                                                   _point(t0 + k * 1_000_000, 0.0))
                                                  for k in range(200)])})
    truncated = base / "truncated"
    shutil.copytree(good, truncated)
    mcap = next(truncated.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    return {"missing": base / "does_not_exist", "no_topic": no_topic,
            "truncated": truncated}


@pytest.mark.parametrize("exe", ["fsr_driver", "slip_sensor"])
@pytest.mark.parametrize(("case", "param"), [("missing", "bag"), ("no_topic", "replay_topic"),
                                             ("truncated", "bag")])
def test_bad_bag_exits_2_naming_the_parameter(exe: str, case: str, param: str,
                                              bad_bags: dict[str, Path],
                                              domain_id: int) -> None:
    proc = start_process([BIN / exe, "--ros-args", "-p", "source:=replay",
                          "-p", f"bag:={bad_bags[case]}"], env=ros_env(domain_id), name=exe)
    with running(proc):
        code = proc.wait(timeout=30)
    text = proc.text()
    assert code == 2, text
    assert f"'{param}" in text, text  # 'bag', 'replay_topic' or 'replay_topic1'
    assert "Traceback" not in text, text
    if case == "truncated":
        assert "truncated" in text, text


# --------------------------------------------------------------------------- regression
def _diag_values(messages: list, hardware_prefix: str) -> dict[str, str]:
    """Key/values of the newest /diagnostics status whose hardware_id starts with a prefix."""
    for msg in reversed(messages):
        for status in msg.status:
            if status.hardware_id.startswith(hardware_prefix):
                return {kv.key: kv.value for kv in status.values}
    return {}


def _received(diag: list, topic: str) -> int:
    values = _diag_values(diag, "grasp_bag")
    return max([int(v) for k, v in values.items()
                if k in (f"received {topic}", f"received /{topic}")] or [0])


def _node(name: str, plugin: str, params_file: str, extra: dict | None = None) -> dict:
    return {"name": name, "package": name, "executable": name, "plugin": plugin,
            "parameters": [params_file, *([extra] if extra else [])]}


def _replay(bag_dir: Path, offset_s: float, states: list[tuple[int, str]], out_dir: Path,
            graph_file: Path, domain_id: int) -> tuple[dict, dict]:
    """Run the replay drivers, filter and controller (composed) on ``bag_dir`` from
    ``offset_s``, publish ``states`` at their recorded times, record the outputs to
    ``out_dir``; return the final diagnostics of the mouse replay and of the filter."""
    bag = open_bag(bag_dir)
    env = ros_env(domain_id)
    start_time = time.time() + 5.0
    replay = {"source": "replay", "bag": str(bag_dir), "start_offset": offset_s,
              "start_time": start_time}
    graph_file.write_text(yaml.safe_dump({"nodes": [
        _node("fsr_driver", "fsr_driver.driver_node:FsrDriverNode", "fsr.yaml", replay),
        _node("slip_sensor", "slip_sensor.sensor_node:SlipSensorNode", "slip_sensor.yaml",
              replay),
        _node("slip_filter", "slip_sensor.filter_node:SlipFilterNode", "slip_filter.yaml"),
        _node("grasp_controller", "adaptive_grasp.controller_node:GraspControllerNode",
              "controller.yaml")]}))
    recorder = start_process([BIN / "grasp_bag", "record", "-o", out_dir, "slip/velocity",
                              "grasp/desired_force"], env=env, name="recorder")
    nodes = start_graph(graph_file, composed=True, env=env)
    try:
        with running(recorder), RosClient(domain_id) as client:
            diag = client.subscribe("/diagnostics", DiagnosticArray, RELIABLE)
            pub = client.node.create_publisher(String, "grasp/state", TRANSIENT_LOCAL)
            # the recorder must be subscribed to both outputs before the replay starts
            assert diag.wait_until(
                lambda m: int(_diag_values(m, "grasp_bag").get("topics", 0)) >= 2,
                start_time - time.time() - 0.5), recorder.text()
            # grasp/state at the recorded receive times, on the replay's timeline
            offset_ns = round(offset_s * 1e9)
            t_bag = start_time - offset_s  # wall time at which the bag's start would play
            current = [s for log, s in states if log - bag.start_ns <= offset_ns][-1:]
            schedule = [(start_time, s) for s in current]
            schedule += [(t_bag + (log - bag.start_ns) * 1e-9, s) for log, s in states
                         if log - bag.start_ns > offset_ns]
            for when, s in schedule:
                time.sleep(max(0.0, when - time.time()))
                pub.publish(String(data=s))
            assert diag.wait_until(
                lambda m: _diag_values(m, "mice/replay").get("end_of_bag") == "True" and
                _diag_values(m, "fsr/replay").get("end_of_bag") == "True",
                t_bag + bag.duration_s + 5.0 - time.time()), nodes.output("composed")[-20:]
            mice = _diag_values(diag.messages, "mice/replay")
            filt = _diag_values(diag.messages, "slip_filter")
            n = int(_diag_values(diag.messages, "grasp_bag").get("received", 0))
            diag.wait_until(lambda m: int(_diag_values(m, "grasp_bag").get("received", 0))
                            > n, 2.0)  # the last outputs reached the recorder
            recorder.send_signal(signal.SIGINT)
            assert recorder.wait(15) == 0, recorder.text()
    finally:
        codes = nodes.stop()
    assert codes == {"composed": 0}, (codes, nodes.output("composed")[-20:])
    return mice, filt


@pytest.fixture
def recorded_grasp(tmp_path: Path, domain_id: int) -> Iterator[Path]:
    """A bag of one grasp of box1 by the simulated graph (real time), up to hold."""
    bag_dir = tmp_path / "grasp"
    env = ros_env(domain_id)
    graph = start_graph("sim_grasp", composed=True, env=env,
                        overrides={"sets": [("gripper_sim", "object", "box1")]})
    try:
        with RosClient(domain_id) as client:
            state = client.subscribe("grasp/state", String, TRANSIENT_LOCAL)
            diag = client.subscribe("/diagnostics", DiagnosticArray, RELIABLE)
            assert state.wait_until(lambda m: m and m[-1].data == "idle", 30), \
                graph.output("composed")[-20:]
            recorder = start_process([BIN / "grasp_bag", "record", "-o", bag_dir, "--all"],
                                     env=env, name="recorder")
            with running(recorder):
                topics = ("slip/velocity", "grasp/desired_force", "fsr/force",
                          "slip_sensor/sensor2/position")
                assert diag.wait_until(lambda m: all(_received(m, t) > 0 for t in topics),
                                       20), recorder.text()
                assert client.call(Trigger, "grasp/start", timeout=10).success
                assert state.wait_until(lambda m: m[-1].data in ("hold", "fault", "timeout"),
                                        30), [m.data for m in state.messages]
                assert state.messages[-1].data == "hold", [m.data for m in state.messages]
                n = _received(diag.messages, "slip/velocity")
                assert diag.wait_until(lambda m: _received(m, "slip/velocity") > n + 300, 5)
                recorder.send_signal(signal.SIGINT)
                assert recorder.wait(15) == 0, recorder.text()
    finally:
        graph.stop()
    yield bag_dir


def test_replay_reproduces_slip_velocity_and_desired_force(
        recorded_grasp: Path, tmp_path: Path, other_domain_id: int) -> None:
    bag = open_bag(recorded_grasp)
    state_topic = next(t for t in bag.topics() if t.lstrip("/") == "grasp/state")
    states = [(log, msg.data) for _, log, msg in bag.messages([state_topic])]
    closing = next(log for log, s in states if s == "closing")
    offset_s = max(0.0, (closing - bag.start_ns) * 1e-9 - LEAD_S)

    out_dir = tmp_path / "replayed"
    mice, filt = _replay(recorded_grasp, offset_s, states, out_dir, tmp_path / "replay.yaml",
                         other_domain_id)
    shift = int(mice["stamp_offset_ns"])
    assert int(mice["skipped_late_start"]) == 0, mice

    # --- slip/velocity: identical filter, identical inputs
    vel = lambda m: (m.twist.linear.y, m.twist.angular.z)  # noqa: E731
    rec_t, rec_vw = _series(recorded_grasp, "slip/velocity", vel)
    rep_t, rep_vw = _series(out_dir, "slip/velocity", vel)
    rep_t = rep_t - shift  # back on the recorded stamps
    common, i_rec, i_rep = np.intersect1d(rec_t, rep_t, return_indices=True)
    assert common.size > 0.9 * rep_t.size, (common.size, rep_t.size)
    usable = np.ones(common.size, bool)
    usable &= common >= rep_t[0] + TRANSIENT_S * 1e9
    # pairs that only one of the two runs processed
    odd = np.setxor1d(rec_t[(rec_t >= rep_t[0]) & (rec_t <= rep_t[-1])], rep_t)
    for t in odd:
        usable &= ~((common >= t) & (common < t + TRANSIENT_S * 1e9))
    assert odd.size <= 0.01 * common.size and usable.sum() >= 1000, (
        usable.sum(), odd.size, filt, mice)
    dv = np.abs(rec_vw[i_rec, 0] - rep_vw[i_rep, 0])[usable]
    dw = np.abs(rec_vw[i_rec, 1] - rep_vw[i_rep, 1])[usable]
    print(f"slip/velocity: {usable.sum()} samples compared, max |dv| = {dv.max():.3g} m/s, "
          f"max |dw| = {dw.max():.3g} rad/s, {odd.size} unmatched pairs")
    assert np.abs(rec_vw[i_rec, 0][usable]).max() > 1e-3  # the grasp slipped: not trivial
    assert dv.max() <= V_TOL and dw.max() <= W_TOL

    # --- grasp/desired_force: identical controller, mode switches from the test
    fd = lambda m: m.wrench.force.z  # noqa: E731
    rec_ft, rec_f = _series(recorded_grasp, "grasp/desired_force", fd)
    rep_ft, rep_f = _series(out_dir, "grasp/desired_force", fd)
    rep_ft = rep_ft - shift
    common, i_rec, i_rep = np.intersect1d(rec_ft, rep_ft, return_indices=True)
    regrasp = next(log for log, s in states if s == "regrasp")
    hold = [log for log, s in states if s == "hold"][-1]
    # samples from the regrasp on, except just after each switch (stamps ~ receive times)
    usable = common >= regrasp + SWITCH_WINDOW * 1_000_000
    usable &= ~((common >= hold) & (common < hold + SWITCH_WINDOW * 1_000_000))
    diff = np.abs(rec_f[i_rec] - rep_f[i_rep])
    phases = {}
    for name in ("closing", "lifting", "regrasp", "hold"):
        starts = [log for log, s in states if s == name]
        if starts:
            later = [log for log, _ in states if log > starts[0]]
            in_phase = (common >= starts[0]) & (common < min(later, default=2**63 - 1))
            phases[name] = (int(in_phase.sum()), float(diff[in_phase].max(initial=0.0)),
                            float(diff[in_phase & usable].max(initial=0.0)))
    print(f"grasp/desired_force |dF_d| per phase (samples, max, max after the switch "
          f"window) {phases}; final recorded {rec_f[i_rec][-1]:.4f} N, replayed "
          f"{rep_f[i_rep][-1]:.4f} N")
    diff = diff[usable]
    assert usable.sum() > 200
    assert diff.max() <= FD_TOL
    assert abs(rec_f[i_rec][-1] - rep_f[i_rep][-1]) <= FD_TOL
