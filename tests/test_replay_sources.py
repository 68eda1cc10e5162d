"""``source:=replay`` of ``fsr_driver`` and ``slip_sensor``: bag in, live-like streams out.

* The replay core (:class:`fsr_driver.sources.BagReplay`, :class:`ReplayTimeline`) on small
  bags written by the test: pairing by stamp, exact stamp spacing, offset, rate, loop.
* Bad input (missing bag, bag without the topic, truncated bag) stops either driver at
  start-up with exit code 2 and a message naming the parameter.
* Regression: a grasp of the simulated graph (real time, box1, composed) is recorded with
  ``grasp_bag record --all``; then only the two replay drivers, ``slip_filter`` and
  ``grasp_controller`` run on the bag from 1 s before the grasp, the controller switching
  mode on the recorded samples (below), and their outputs are recorded again. Samples are matched by
  stamp: the replayed stamps are the recorded ones plus the constant ``stamp_offset_ns``
  the replay reports on ``/diagnostics``.

  - ``slip/velocity`` equals the recorded one within ``V_TOL`` = 1e-9 m/s (and
    ``W_TOL`` = V_TOL / 35 mm for w): the filter is deterministic and gets the recorded
    positions with the recorded ``dt``. Excluded: the first ``TRANSIENT_S`` = 0.15 s of
    the replay (the replayed filter starts from a fresh state; its slowest pole, of the
    45 Hz Butterworth, decays as exp(-141 t), 7e-10 after 0.15 s) and the same time after
    any pair only one run processed (a mouse message the recorder lost); at most 1 % of
    the pairs may be such. Measured: 0 m/s difference (bit-identical).
  - ``grasp/desired_force`` equals the recorded one within ``FD_TOL`` = 0.1 N over the
    regrasp (adaptive law) and the hold. The controller is deterministic for identical
    inputs and identical mode-switch samples. A ``grasp/state`` from another process lands
    wherever the processes happen to be scheduled (8 samples early once on a loaded
    machine, when the replay process had stalled), so the replayed controller is the real
    node with one change (tests/nodes/scheduled_controller.py): it takes its mode switches
    from a schedule of recorded slip stamps, the first sample of each mode in the
    recorded outputs (:func:`switch_stamps`), and applies each just before that sample.
    The switches found again in the replayed outputs must land on the same samples
    (``MAX_SWITCH_SHIFT_NS``: one sample for the regrasp detection, which looks for the
    first change of F_d). Measured: regrasp bit-identical; the held force is frozen from
    the latest 62.5 Hz ``fsr/force`` at the switch to hold, which the two runs may order
    one sample apart against the mice: the hold is compared within ``FD_TOL`` or the span
    of the recorded ``fsr/force`` samples within ``FSR_WINDOW_NS`` of the switch, whichever
    is larger (seen: 0, one FSR step of 0.08 N, and 0.114 N where consecutive samples
    differed by 0.16 N: max(estimate 5.34 N, 5.29 N) against max(5.34 N, 5.46 N)). Before the
    regrasp F_d is the measured force itself (closing), which differs by up to one FSR
    step where the force rises fast: not compared.

The replay runs composed (one process, one executor), as the recorded graph did: as four
processes on a loaded two-core machine the filter, descheduled for more than 5 ms, lost
mouse samples from its depth-5 sensor-data reader (330 of 2400 in one run), so its inputs
differed from the recorded ones.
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

from grasp_bag.reader import open_bag
from grasp_bag.replay import BagReplay, ReplayTimeline
from grasp_bag.writer import BagWriter
from grasp_bringup.demo import start_when_ready
from grasp_bringup.graph_runner import start_graph
from grasp_common import contract
from grasp_common.qos import RELIABLE, TRANSIENT_LOCAL

BIN = Path(sys.executable).parent
PARAMS = Path(__file__).resolve().parents[1] / "ros2_ws" / "params"
SCHEDULED_CONTROLLER = Path(__file__).resolve().parent / "nodes" / "scheduled_controller.py"
POINT = contract.MOUSE1_POSITION.type
WRENCH = contract.FSR_FORCE.type

V_TOL = 1e-9  # m/s
W_TOL = V_TOL / 0.035  # rad/s: w = (v2 - v1) / d
FD_TOL = 0.1  # N (module docstring)
MAX_SWITCH_SHIFT_NS = 1_000_000  # the replayed mode switches land on the recorded samples
TRANSIENT_S = 0.15
LEAD_S = 1.0  # replay starts this long before the grasp/start
OUTPUTS = ("slip/velocity", "grasp/desired_force", "grasp/desired_force_v", "gripper/command")
FSR_WINDOW_NS = 50_000_000  # around the switches to hold: the fsr/force samples they freeze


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
@pytest.mark.ros
def test_bag_replay_pairs_the_mouse_streams_by_stamp(tmp_path: Path) -> None:
    t0 = 1_700_000_000_000_000_000
    stamps = [t0 + k * 1_000_000 for k in range(6)]
    m1 = [
        (s + 200_000 + 50_000 * (k == 0), _point(s, 1e-3 * k))  # the first one late
        for k, s in enumerate(stamps)
    ]
    m2 = [(s + 300_000, _point(s, -1e-3 * k)) for k, s in enumerate(stamps) if k != 3]
    bag = write_bag(
        tmp_path / "b",
        {
            "/other": (WRENCH, [(t0 - 50_000_000, _wrench(t0, 1.0))]),  # the bag starts here
            "/slip_sensor/sensor1/position": (POINT, m1),
            "/slip_sensor/sensor2/position": (POINT, m2),
        },
    )
    r = BagReplay.load(
        str(bag),
        [
            ("replay_topic1", "slip_sensor/sensor1/position"),
            ("replay_topic2", "slip_sensor/sensor2/position"),
        ],
        POINT,
        lambda m: m.point.y,
    )
    kept = [0, 1, 2, 4, 5]
    assert r.unpaired == 1  # mouse 1's sample 3 has no partner
    assert r.stamps_ns.tolist() == [stamps[k] for k in kept]
    np.testing.assert_array_equal(r.values[:, 0], [1e-3 * k for k in kept])
    np.testing.assert_array_equal(r.values[:, 1], [-1e-3 * k for k in kept])
    # bag time: stamps moved by the smallest receive delay (0.2 ms), from the bag start
    assert r.positions_ns.tolist() == [50_200_000 + s - stamps[0] for s in r.stamps_ns.tolist()]


@pytest.mark.ros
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
    no_topic = write_bag(
        base / "no_topic", {"/grasp/state": ("std_msgs/msg/String", [(t0, state)])}
    )
    good = write_bag(
        base / "good",
        {
            "/fsr/force": (
                WRENCH,
                [(t0 + k * 16_000_000, _wrench(t0 + k * 16_000_000, 1.0)) for k in range(200)],
            ),
            "/slip_sensor/sensor1/position": (
                POINT,
                [(t0 + k * 1_000_000, _point(t0 + k * 1_000_000, 0.0)) for k in range(200)],
            ),
        },
    )
    truncated = base / "truncated"
    shutil.copytree(good, truncated)
    mcap = next(truncated.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    return {"missing": base / "does_not_exist", "no_topic": no_topic, "truncated": truncated}


@pytest.mark.graph
@pytest.mark.parametrize("exe", ["fsr_driver", "slip_sensor"])
@pytest.mark.parametrize(
    ("case", "param"), [("missing", "bag"), ("no_topic", "replay_topic"), ("truncated", "bag")]
)
def test_bad_bag_exits_2_naming_the_parameter(
    exe: str, case: str, param: str, bad_bags: dict[str, Path], domain_id: int
) -> None:
    proc = start_process(
        [BIN / exe, "--ros-args", "-p", "source:=replay", "-p", f"bag:={bad_bags[case]}"],
        env=ros_env(domain_id),
        name=exe,
    )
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
    return max(
        [int(v) for k, v in values.items() if k in (f"received {topic}", f"received /{topic}")]
        or [0]
    )


def _node(name: str, plugin: str, params_file: str, extra: dict | None = None) -> dict:
    return {
        "name": name,
        "package": name,
        "executable": name,
        "plugin": plugin,
        "parameters": [params_file, *([extra] if extra else [])],
    }


def _replay(
    bag_dir: Path,
    offset_s: float,
    switches: list[tuple[int, str]],
    out_dir: Path,
    graph_file: Path,
    domain_id: int,
) -> tuple[dict, dict]:
    """Run the replay drivers, filter and controller (composed) on ``bag_dir`` from
    ``offset_s``, the controller switching to each state of ``switches`` (recorded slip
    stamp, state) on that slip sample, record the outputs to ``out_dir``; return the final
    diagnostics of the mouse replay and of the filter."""
    bag = open_bag(bag_dir)
    env = ros_env(domain_id)
    # the recorder, the composed replay graph and this client start within this (about
    # 1.5 s on a quiet 2-core machine, up to 5 s beside other heavy processes)
    start_time = time.time() + 8.0
    replay = {
        "source": "replay",
        "bag": str(bag_dir),
        "start_offset": offset_s,
        "start_time": start_time,
    }
    graph_file.write_text(
        yaml.safe_dump(
            {
                "nodes": [
                    _node("fsr_driver", "fsr_driver.driver_node:FsrDriverNode", "fsr.yaml", replay),
                    _node(
                        "slip_sensor",
                        "slip_sensor.sensor_node:SlipSensorNode",
                        "slip_sensor.yaml",
                        replay,
                    ),
                    _node(
                        "slip_filter", "slip_sensor.filter_node:SlipFilterNode", "slip_filter.yaml"
                    ),
                    _node(
                        "grasp_controller",
                        f"{SCHEDULED_CONTROLLER}:ScheduledModeController",
                        "controller.yaml",
                        # the schedule, not grasp/state, sets the mode here: a stall must not hold
                        # the replayed controller still until a state that never comes
                        {
                            "mode_schedule": [f"{stamp} {state}" for stamp, state in switches],
                            "stall_timeout": 10.0,
                        },
                    ),
                ]
            }
        )
    )
    recorder = start_process(
        [BIN / "grasp_bag", "record", "-o", out_dir, *OUTPUTS], env=env, name="recorder"
    )
    nodes = start_graph(graph_file, composed=True, env=env)
    try:
        with running(recorder), RosClient(domain_id) as client:
            diag = client.subscribe("/diagnostics", DiagnosticArray, RELIABLE)
            # the recorder must be subscribed to both outputs before the replay starts
            assert diag.wait_until(
                lambda m: int(_diag_values(m, "grasp_bag").get("topics", 0)) >= len(OUTPUTS),
                start_time - time.time() - 0.5,
            ), recorder.text()
            print(f"recorder ready {start_time - time.time():.2f} s before the replay start")
            assert diag.wait_until(
                lambda m: "stamp_offset_ns" in _diag_values(m, "mice/replay"),
                start_time - time.time(),
            ), nodes.output("composed")[-20:]
            t_bag = start_time - offset_s  # wall time at which the bag's start would play
            assert diag.wait_until(
                lambda m: (
                    _diag_values(m, "mice/replay").get("end_of_bag") == "True"
                    and _diag_values(m, "fsr/replay").get("end_of_bag") == "True"
                ),
                t_bag + bag.duration_s + 5.0 - time.time(),
            ), nodes.output("composed")[-20:]
            mice = _diag_values(diag.messages, "mice/replay")
            filt = _diag_values(diag.messages, "slip_filter")
            n = int(_diag_values(diag.messages, "grasp_bag").get("received", 0))
            diag.wait_until(
                lambda m: int(_diag_values(m, "grasp_bag").get("received", 0)) > n, 2.0
            )  # the last outputs reached the recorder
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
    graph = start_graph(
        "sim_grasp", composed=True, env=env, overrides={"sets": [("gripper_sim", "object", "box1")]}
    )
    try:
        with RosClient(domain_id) as client:
            state = client.subscribe("grasp/state", String, TRANSIENT_LOCAL)
            events = client.subscribe("grasp/event", String, TRANSIENT_LOCAL)
            diag = client.subscribe("/diagnostics", DiagnosticArray, RELIABLE)
            assert state.wait_until(lambda m: m and m[-1].data == "idle", 30), graph.output(
                "composed"
            )[-20:]
            recorder = start_process(
                [BIN / "grasp_bag", "record", "-o", bag_dir, "--all"], env=env, name="recorder"
            )
            with running(recorder):
                topics = (
                    "slip/velocity",
                    "grasp/desired_force",
                    "fsr/force",
                    "slip_sensor/sensor2/position",
                )
                assert diag.wait_until(lambda m: all(_received(m, t) > 0 for t in topics), 20), (
                    recorder.text()
                )
                resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
                assert resp.success, resp.message
                assert state.wait_until(lambda m: m[-1].data in ("hold", "fault", "timeout"), 30), [
                    m.data for m in state.messages
                ]
                if state.messages[-1].data != "hold":
                    print(
                        "\n".join(
                            [m.data for m in events.messages] + graph.output("composed")[-20:]
                        )
                    )
                assert state.messages[-1].data == "hold", [m.data for m in events.messages]
                n = _received(diag.messages, "slip/velocity")
                assert diag.wait_until(lambda m: _received(m, "slip/velocity") > n + 300, 5)
                recorder.send_signal(signal.SIGINT)
                assert recorder.wait(15) == 0, recorder.text()
    finally:
        graph.stop()
    yield bag_dir


@pytest.mark.graph
def test_replay_reproduces_slip_velocity_and_desired_force(
    recorded_grasp: Path, tmp_path: Path, other_domain_id: int
) -> None:
    bag = open_bag(recorded_grasp)
    state_topic = next(t for t in bag.topics() if t.lstrip("/") == "grasp/state")
    states = [(log, msg.data) for _, log, msg in bag.messages([state_topic])]
    assert {"closing", "regrasp", "hold"} <= {s for _, s in states}, states
    closing = next(log for log, s in states if s == "closing")
    offset_s = max(0.0, (closing - bag.start_ns) * 1e-9 - LEAD_S)

    out_dir = tmp_path / "replayed"
    switches = switch_stamps(recorded_grasp)
    mice, filt = _replay(
        recorded_grasp, offset_s, switches, out_dir, tmp_path / "replay.yaml", other_domain_id
    )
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
        usable.sum(),
        odd.size,
        filt,
        mice,
    )
    dv = np.abs(rec_vw[i_rec, 0] - rep_vw[i_rep, 0])[usable]
    dw = np.abs(rec_vw[i_rec, 1] - rep_vw[i_rep, 1])[usable]
    print(
        f"slip/velocity: {usable.sum()} samples compared, max |dv| = {dv.max():.3g} m/s, "
        f"max |dw| = {dw.max():.3g} rad/s, {odd.size} unmatched pairs"
    )
    assert np.abs(rec_vw[i_rec, 0][usable]).max() > 1e-3  # the grasp slipped: not trivial
    assert dv.max() <= V_TOL and dw.max() <= W_TOL

    # --- grasp/desired_force: identical controller, mode switches from the test
    fd = lambda m: m.wrench.force.z  # noqa: E731
    rec_ft, rec_f = _series(recorded_grasp, "grasp/desired_force", fd)
    rep_ft, rep_f = _series(out_dir, "grasp/desired_force", fd)
    rep_ft = rep_ft - shift
    common, i_rec, i_rep = np.intersect1d(rec_ft, rep_ft, return_indices=True)
    diff = np.abs(rec_f[i_rec] - rep_f[i_rep])
    # where each run switched: the slip stamp of its first sample in the new mode
    replayed_switches = dict((st, t - shift) for t, st in switch_stamps(out_dir))
    recorded_switches = dict((st, t) for t, st in switches)
    close = [recorded_switches["closing"], replayed_switches["closing"]]
    adapt = [recorded_switches["regrasp"], replayed_switches["regrasp"]]
    # HOLD freezes F_d to the end: each run's final constant stretch starts at its switch
    # (or earlier, when F_d was already at rest and the switch did not change it)
    final = [_final_constant_start(rec_ft, rec_f), _final_constant_start(rep_ft, rep_f)]
    in_regrasp = (common >= max(adapt)) & (common < min(final))
    in_hold = common >= max(final)
    fsr_t, fsr_f = _series(recorded_grasp, "fsr/force", fd)
    near = (fsr_t >= min(final) - FSR_WINDOW_NS) & (fsr_t <= max(final) + FSR_WINDOW_NS)
    fsr_span = float(np.ptp(fsr_f[near])) if near.any() else 0.0
    print(
        f"grasp/desired_force: switch shifts (replayed - recorded) CLOSE "
        f"{(close[1] - close[0]) * 1e-6:+.0f} ms, ADAPTIVE {(adapt[1] - adapt[0]) * 1e-6:+.0f}"
        f" ms; regrasp {int(in_regrasp.sum())} samples, max |dF_d| "
        f"{diff[in_regrasp].max(initial=0):.3g} N; hold {int(in_hold.sum())} samples, "
        f"max |dF_d| {diff[in_hold].max(initial=0):.3g} N (fsr/force span at the switch "
        f"{fsr_span:.3g} N); final recorded {rec_f[i_rec][-1]:.4f} N, replayed "
        f"{rep_f[i_rep][-1]:.4f} N"
    )
    assert in_regrasp.sum() > 200 and in_hold.sum() > 100, (in_regrasp.sum(), in_hold.sum())
    assert max(abs(close[1] - close[0]), abs(adapt[1] - adapt[0])) <= MAX_SWITCH_SHIFT_NS
    assert diff[in_regrasp].max() <= FD_TOL
    # The held force is max(the law's estimate, the latest fsr/force): each run froze one of
    # the fsr/force samples around the switch, so they differ by at most their span.
    hold_tol = max(FD_TOL, fsr_span)
    assert diff[in_hold].max() <= hold_tol, (diff[in_hold].max(), hold_tol)


def switch_stamps(bag_dir: Path) -> list[tuple[int, str]]:
    """Slip stamps of the first sample the recorded controller computed in each mode.

    closing: first non-zero command (close speed); lifting: first command after it that
    is not the close speed (the force hold takes over); regrasp: first F_d that leaves the
    lifting plateau, found near the first non-zero F_d^v (published on every n-th sample
    only); hold: start of the final constant F_d.
    """
    cmd_t, cmd = _series(bag_dir, "gripper/command", lambda m: m.twist.linear.x)
    fd = lambda m: m.wrench.force.z  # noqa: E731
    f_t, f = _series(bag_dir, "grasp/desired_force", fd)
    fv_t, fv = _series(bag_dir, "grasp/desired_force_v", fd)
    k_close = int(np.flatnonzero(cmd != 0.0)[0])
    k_lift = k_close + int(np.flatnonzero(cmd[k_close:] != cmd[k_close])[0])
    first_v = int(fv_t[np.flatnonzero(fv != 0.0)[0]])
    period = int(np.median(np.diff(fv_t)))
    near = np.flatnonzero((f_t > first_v - period) & (f_t <= first_v))
    k_adapt = next((k for k in near if f[k] != f[k - 1]), near[-1])
    return [
        (int(cmd_t[k_close]), "closing"),
        (int(cmd_t[k_lift]), "lifting"),
        (int(f_t[k_adapt]), "regrasp"),
        (_final_constant_start(f_t, f), "hold"),
    ]


def _final_constant_start(t: np.ndarray, x: np.ndarray) -> int:
    """Stamp from which ``x`` keeps its last value exactly."""
    changed = np.flatnonzero(x != x[-1])
    return int(t[changed[-1] + 1]) if changed.size else int(t[0])
