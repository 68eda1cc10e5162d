"""``grasp_bag play`` as a real process: timing, rate factor, remapping, latched topics, /clock.

The bag is written offline with known log times, played at ``--rate 2`` with a remap, and
received by an in-test subscriber that stamps each arrival with its own clock.
"""

from __future__ import annotations

import itertools
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import rosgraph
from rosbags.typesys import Stores, get_typestore

from grasp_bag.writer import CONTRACT_QOS, BagWriter, qos_profile

GRASP_BAG = str(Path(sys.executable).parent / "grasp_bag")
STORE = get_typestore(Stores.ROS2_JAZZY)
T0_NS = 1_700_000_000_000_000_000
GAPS_MS = (20, 50, 10, 35, 5, 80)  # irregular on purpose
N_FORCE = 40
RATE = 2.0
STATES = ("OPEN", "CLOSING", "HOLD")
# Tolerances: the player sleeps to an absolute schedule, so errors do not accumulate;
# each arrival may be late by the OS wake-up and DDS delivery latency (typically < 1 ms,
# tens of ms on a loaded 2-core machine). Median interval error < 3 ms; every interval
# within 25 ms; total span within 5 %.
MEDIAN_TOL_S, MAX_TOL_S, SPAN_REL_TOL = 3e-3, 25e-3, 0.05


def _wrench(i: int, t_ns: int) -> bytes:
    types = STORE.types
    msg = types["geometry_msgs/msg/WrenchStamped"](
        types["std_msgs/msg/Header"](
            types["builtin_interfaces/msg/Time"](*divmod(t_ns, 10**9)), "fsr_finger"
        ),
        types["geometry_msgs/msg/Wrench"](
            types["geometry_msgs/msg/Vector3"](0.0, 0.0, float(i)),
            types["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0),
        ),
    )
    return bytes(STORE.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped"))


def _string(text: str) -> bytes:
    return bytes(
        STORE.serialize_cdr(STORE.types["std_msgs/msg/String"](text), "std_msgs/msg/String")
    )


def make_bag(path: Path) -> list[int]:
    """A bag with /fsr/force at irregular log times and latched /grasp/state; the times."""
    writer = BagWriter(path)
    force = writer.add_topic(
        "/fsr/force", "geometry_msgs/msg/WrenchStamped", [qos_profile("best_effort", "volatile", 5)]
    )
    state = writer.add_topic(
        "/grasp/state", "std_msgs/msg/String", [CONTRACT_QOS["transient_local"]]
    )
    times, t = [], T0_NS
    for i in range(N_FORCE):
        times.append(t)
        if i % 15 == 0:
            writer.write(state, t, _string(STATES[i // 15]))
        writer.write(force, t, _wrench(i, t))
        t += GAPS_MS[i % len(GAPS_MS)] * 1_000_000
    writer.close()
    return times


@pytest.mark.graph
def test_play_timing_rate_remap_latched_and_clock(
    tmp_path: Path, ros_env: dict, domain_id: int
) -> None:
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    bag = tmp_path / "timed"
    log_times = make_bag(bag)
    arrivals: list[tuple[float, float]] = []
    lock = threading.Lock()

    def on_force(msg: WrenchStamped) -> None:
        with lock:
            arrivals.append((time.monotonic(), msg.wrench.force.z))

    best_effort = QoSProfile(
        depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT
    )
    latched = QoSProfile(
        depth=10,
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    with rosgraph.RosClient(domain_id, "bag_play_watch") as client:
        client.node.create_subscription(WrenchStamped, "/replayed/force", on_force, best_effort)
        original = client.subscribe("/fsr/force", WrenchStamped, best_effort)
        states = client.subscribe("/grasp/state", String, latched)
        clock = client.subscribe("/clock", Clock, best_effort)
        player = rosgraph.start_process(
            [
                GRASP_BAG,
                "play",
                str(bag),
                "--rate",
                str(RATE),
                "--remap",
                "fsr/force:=/replayed/force",
                "--clock",
                "50",
                "--wait-for-subscribers",
                "20",
            ],
            ros_env,
            name="grasp_bag_play",
        )
        with rosgraph.running(player):
            assert player.wait(60.0) == 0, player.text()
            assert rosgraph.wait_for(lambda: len(arrivals) >= N_FORCE, 5.0), len(arrivals)
            assert states.wait_for_count(len(STATES), 5.0), states.messages
    assert f"published {N_FORCE + len(STATES)} messages" in player.text(), player.text()
    assert len(original) == 0, "the remapped topic was also published under its old name"
    assert [round(v) for _, v in arrivals] == list(range(N_FORCE))
    assert [m.data for m in states.messages] == list(STATES)

    want = [(b - a) * 1e-9 / RATE for a, b in itertools.pairwise(log_times)]
    have = [b - a for (a, _), (b, _) in itertools.pairwise(arrivals)]
    errors = [abs(h - w) for h, w in zip(have, want, strict=True)]
    print(
        f"interval error median {statistics.median(errors) * 1e3:.2f} ms, "
        f"max {max(errors) * 1e3:.2f} ms over {len(errors)} intervals"
    )
    assert statistics.median(errors) < MEDIAN_TOL_S, errors
    assert max(errors) < MAX_TOL_S, errors
    span_want, span_have = sum(want), arrivals[-1][0] - arrivals[0][0]
    assert abs(span_have - span_want) < SPAN_REL_TOL * span_want, (span_have, span_want)

    ticks = [m.clock.sec * 10**9 + m.clock.nanosec for m in clock.messages]
    assert len(ticks) >= 0.5 * 50 * span_want, len(ticks)  # 50 Hz for the playback time
    assert ticks == sorted(ticks)
    assert ticks[0] >= T0_NS and ticks[-1] <= log_times[-1] + int(RATE * 0.1 * 1e9)


def test_play_rejects_unknown_topic_and_bad_remap(tmp_path: Path) -> None:
    bag = tmp_path / "small"
    make_bag(bag)
    for extra, needle in (
        (["--topics", "/nope"], "no topic /nope"),
        (["--remap", "fsr/force"], "FROM:=TO"),
    ):
        run = subprocess.run(
            [GRASP_BAG, "play", str(bag), *extra], capture_output=True, text=True, timeout=60
        )
        assert run.returncode == 2, run.stderr
        assert needle in run.stderr and "Traceback" not in run.stderr, run.stderr


@pytest.mark.ros
def test_player_start_offset_skips_the_beginning(tmp_path: Path, domain_id: int) -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from grasp_bag.play import Player
    from grasp_bag.reader import open_bag

    bag = tmp_path / "offset"
    log_times = make_bag(bag)
    offset_s = 0.3
    context = Context()
    rclpy.init(
        args=[],
        context=context,
        domain_id=domain_id,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    node = rclpy.create_node("bag_offset_test", context=context)
    try:
        player = Player(
            node, open_bag(bag), rate=20.0, start_offset_s=offset_s, topics=["fsr/force"]
        )
        stats = player.run()
    finally:
        node.destroy_node()
        context.try_shutdown()
    expected = sum(1 for t in log_times if t >= log_times[0] + int(offset_s * 1e9))
    assert 0 < expected < N_FORCE
    assert stats.per_topic == {"/fsr/force": expected} and stats.loops == 1
