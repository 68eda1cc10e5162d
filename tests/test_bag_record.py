"""``grasp_bag record`` as a real process: round trip of every contract topic, crash safety.

A test publisher process (tests/bag_nodes/sequence_publisher.py) sends known sequences;
the bag is read back by readers independent of the recorder (``mcap`` with the
``mcap_ros2`` decoder, and ``rosbags``) and compared value by value after decoding (CDR
bytes are not compared: rclpy leaves padding bytes uninitialised).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest
import rosgraph
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from grasp_common import contract

NODES = Path(__file__).resolve().parent / "bag_nodes"
sys.path.insert(0, str(NODES))
import bag_sequences  # noqa: E402

GRASP_BAG = str(Path(sys.executable).parent / "grasp_bag")
PUBLISHER = [sys.executable, str(NODES / "sequence_publisher.py")]
COUNT = 20  # messages per topic


def _recorder_status(messages: list) -> dict[str, str] | None:
    """Key/values of the latest recorder status seen on /diagnostics."""
    for msg in reversed(messages):
        for status in msg.status:
            if status.hardware_id == "grasp_bag":
                return {kv.key: kv.value for kv in status.values}
    return None


def _decode_mcap(mcap_path: Path) -> dict[str, list]:
    """topic -> decoded messages, with the independent mcap_ros2 decoder."""
    out: dict[str, list] = defaultdict(list)
    with mcap_path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages(log_time_order=True):
            out[channel.topic].append(decoded)
    return out


def _decode_rosbags(bag: Path) -> dict[str, list]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    out: dict[str, list] = defaultdict(list)
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            out[conn.topic].append(store.deserialize_cdr(raw, conn.msgtype))
    return out


def _check_sequences(decoded: dict[str, list], reader_name: str) -> None:
    for topic in contract.TOPICS:
        name = "/" + topic.name.lstrip("/")
        msgs = decoded.get(name, [])
        if topic is contract.DIAGNOSTICS:  # the recorder's own statuses are recorded too
            msgs = [
                m for m in msgs if m.status and m.status[0].name == bag_sequences.TEST_STATUS_NAME
            ]
        seqs = [bag_sequences.sequence_number(topic, m) for m in msgs]
        assert seqs == list(range(COUNT)), f"{reader_name}: {name} holds sequence {seqs}"
        for i, msg in enumerate(msgs):
            bad = bag_sequences.mismatches(msg, bag_sequences.fields(topic, i))
            assert not bad, f"{reader_name}: {name} message {i}: {bad}"


@pytest.mark.graph
def test_round_trip_every_contract_topic(tmp_path: Path, ros_env: dict, domain_id: int) -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    bag = tmp_path / "roundtrip"
    with rosgraph.RosClient(domain_id, "bag_roundtrip_watch") as client:
        diagnostics = client.subscribe("/diagnostics", DiagnosticArray)
        recorder = rosgraph.start_process(
            [GRASP_BAG, "record", "-o", str(bag), "--zstd", "--chunk-size", "4096"],
            ros_env,
            name="grasp_bag_record",
        )
        publisher = None
        try:
            assert diagnostics.wait_until(lambda m: _recorder_status(m) is not None, 20.0), (
                f"recorder never reported on /diagnostics:\n{recorder.text()}"
            )
            publisher = rosgraph.start_process(
                [*PUBLISHER, "sequence", "--count", str(COUNT), "--rate", "400"],
                ros_env,
                name="sequence_publisher",
            )
            assert publisher.wait_for_output("DONE", 60.0), publisher.text()

            def all_received(msgs: list) -> bool:
                status = _recorder_status(msgs) or {}
                return all(
                    int(status.get(f"received /{t.name.lstrip('/')}", 0)) >= COUNT
                    for t in contract.TOPICS
                )

            assert diagnostics.wait_until(all_received, 20.0), _recorder_status(
                diagnostics.messages
            )
            recorder.send_signal(signal.SIGINT)
            assert recorder.wait(20.0) == 0, recorder.text()
        finally:
            for proc in (recorder, publisher):
                if proc is not None:
                    proc.stop()
    assert "0 dropped" in recorder.text(), recorder.text()

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    mcap_path = bag / meta["relative_file_paths"][0]
    assert mcap_path.is_file()

    _check_sequences(_decode_mcap(mcap_path), "mcap_ros2")
    _check_sequences(_decode_rosbags(bag), "rosbags")

    by_name = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    for topic in contract.TOPICS:
        entry = by_name["/" + topic.name.lstrip("/")]
        tm = entry["topic_metadata"]
        assert tm["type"] == topic.type and tm["serialization_format"] == "cdr"
        assert tm["type_description_hash"].startswith("RIHS01_")
        # offered QoS are the publisher's: reliable for all, latched where the contract says
        profiles = [p for p in tm["offered_qos_profiles"]]
        assert profiles, topic.name
        assert any(p["reliability"] == "reliable" for p in profiles), (topic.name, profiles)
        if topic.qos == "transient_local":
            assert all(p["durability"] == "transient_local" for p in profiles), topic.name
        if topic is not contract.DIAGNOSTICS:
            assert entry["message_count"] == COUNT, (topic.name, entry["message_count"])
    assert meta["message_count"] == sum(t["message_count"] for t in by_name.values())

    info = subprocess.run(
        [GRASP_BAG, "info", str(bag), "--json"], capture_output=True, text=True, timeout=60
    )
    assert info.returncode == 0, info.stderr
    summary = json.loads(info.stdout)
    assert summary["compression"] == "zstd" and summary["chunk_count"] > 1
    assert {t["name"]: t["count"] for t in summary["topics"]} == {
        n: t["message_count"] for n, t in by_name.items()
    }

    png = tmp_path / "roundtrip.png"
    plot = subprocess.run(
        [GRASP_BAG, "plot", str(bag), "-o", str(png)], capture_output=True, text=True, timeout=120
    )
    assert plot.returncode == 0, plot.stderr
    assert png.stat().st_size > 20_000


@pytest.mark.graph
def test_all_picks_up_late_topics_and_sigterm_closes_the_bag(tmp_path: Path, ros_env: dict) -> None:
    """``grasp_bag record -o DIR --all`` (the graph runner's --record process)."""
    bag = tmp_path / "late"
    recorder = rosgraph.start_process(
        [GRASP_BAG, "record", "-o", str(bag), "--all"], ros_env, name="grasp_bag_record"
    )
    late = None
    try:
        assert rosgraph.wait_for(lambda: (bag / "late_0.mcap").is_file(), 20.0), recorder.text()
        # the topic appears only now, after the recorder started
        late = rosgraph.start_process(
            [*PUBLISHER, "late", "--topic", "/bag_test/late", "--count", "30"],
            ros_env,
            name="late_publisher",
        )
        assert late.wait_for_output("DONE", 30.0), late.text()
        recorder.send_signal(signal.SIGTERM)
        assert recorder.wait(20.0) == 0, recorder.text()
    finally:
        for proc in (recorder, late):
            if proc is not None:
                proc.stop()
    decoded = _decode_mcap(bag / "late_0.mcap")
    assert [m.data for m in decoded["/bag_test/late"]] == [f"late#{i}" for i in range(30)]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    entry = next(
        t
        for t in meta["topics_with_message_count"]
        if t["topic_metadata"]["name"] == "/bag_test/late"
    )
    assert entry["message_count"] == 30
    assert entry["topic_metadata"]["type"] == "std_msgs/msg/String"
    assert entry["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "reliable"


@pytest.mark.ros
def test_queue_overflow_is_counted_and_reported(tmp_path: Path, domain_id: int) -> None:
    """With the writer blocked, callbacks beyond the queue size drop and count messages."""
    import threading

    import rclpy
    from rclpy.context import Context
    from rclpy.serialization import serialize_message
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from grasp_bag.record import Recorder

    context = Context()
    rclpy.init(
        args=[],
        context=context,
        domain_id=domain_id,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    node = rclpy.create_node("bag_drop_test", context=context)
    try:
        recorder = Recorder(node, tmp_path / "drops", ["grasp/state"], queue_size=5)
        release = threading.Event()
        real_write = recorder._writer.write

        def blocked_write(*args, **kwargs):
            release.wait(10.0)
            real_write(*args, **kwargs)

        recorder._writer.write = blocked_write
        callback = recorder._topics["/grasp/state"].subscription.callback
        for i in range(20):
            callback(serialize_message(String(data=f"s{i}")))
        stats = recorder.stats
        assert stats.received == 20
        assert 14 <= stats.dropped <= 15  # 5 queued, and 1 more if the writer took one
        level, message, values = recorder._report()
        assert level == 1 and f"dropped {stats.dropped}" in message
        assert values["dropped /grasp/state"] == stats.dropped
        release.set()
        final = recorder.close()
        assert final.written == 20 - final.dropped
        assert f"DROPPED {final.dropped}" in final.summary()
    finally:
        node.destroy_node()
        context.try_shutdown()
    meta = yaml.safe_load((tmp_path / "drops" / "metadata.yaml").read_text())
    assert meta["rosbag2_bagfile_information"]["message_count"] == 20 - final.dropped


@pytest.mark.ros
def test_close_takes_what_the_reader_holds_at_the_stop(tmp_path: Path, domain_id: int) -> None:
    """Messages delivered to the recorder's reader but not yet taken (the stop ended the
    spinning first) are written, not lost."""
    import rclpy
    from rclpy.context import Context
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from grasp_bag.record import Recorder

    context = Context()
    options = SignalHandlerOptions.NO
    rclpy.init(args=[], context=context, domain_id=domain_id, signal_handler_options=options)
    node = rclpy.create_node("bag_drain_test", context=context)
    talker = rclpy.create_node("bag_drain_talker", context=context)
    try:
        # a contract topic: subscribed at once, with the contract's QoS
        recorder = Recorder(node, tmp_path / "drain", ["grasp/state"])
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=100,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        pub = talker.create_publisher(String, "/grasp/state", qos)
        assert rosgraph.wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
        for i in range(25):
            pub.publish(String(data=f"held#{i}"))
        assert pub.wait_for_all_acked(Duration(seconds=10))  # in the recorder's reader
        assert recorder.stats.received == 0  # nothing spun: nothing taken yet
        stats = recorder.close()
        assert stats.received == 25 and stats.written == 25, stats.summary()
    finally:
        talker.destroy_node()
        node.destroy_node()
        context.try_shutdown()
    decoded = _decode_mcap(tmp_path / "drain" / "drain_0.mcap")
    assert [m.data for m in decoded["/grasp/state"]] == [f"held#{i}" for i in range(25)]


CHUNK_DURATION_S = 0.5
# Messages can be lost only from the chunk being filled (at most CHUNK_DURATION_S old) and
# from the recorder's queue; the margin covers reception and queue latency on a loaded
# 2-core machine.
LATENCY_MARGIN_S = 0.5


@pytest.mark.graph
def test_sigkill_then_recover_keeps_all_but_the_last_chunk(tmp_path: Path, ros_env: dict) -> None:
    shm_before = rosgraph.shm_snapshot()
    bag = tmp_path / "crashed"
    log = tmp_path / "sent.txt"
    recorder = rosgraph.start_process(
        [
            GRASP_BAG,
            "record",
            "-o",
            str(bag),
            "gripper/command",
            "--chunk-size",
            "10000000",
            "--chunk-duration",
            str(CHUNK_DURATION_S),
        ],
        ros_env,
        name="grasp_bag_record",
    )
    publisher = rosgraph.start_process(
        [*PUBLISHER, "stream", "--topic", "gripper/command", "--rate", "500", "--log", str(log)],
        ros_env,
        name="stream_publisher",
    )
    try:
        assert publisher.wait_for_output("READY", 30.0), publisher.text()
        mcap_path = bag / "crashed_0.mcap"
        # wait until about 4 s of messages are on disk (500 Hz x ~130 B per message)
        assert rosgraph.wait_for(
            lambda: mcap_path.is_file() and mcap_path.stat().st_size > 250_000, 60.0
        ), recorder.text()
        kill_ns = time.time_ns()
        os.kill(recorder.pid, signal.SIGKILL)
        assert recorder.wait(10.0) == -signal.SIGKILL
        publisher.send_signal(signal.SIGINT)
        assert publisher.wait(10.0) is not None
    finally:
        recorder.stop()
        publisher.stop()
        rosgraph.cleanup_shm(shm_before)

    before = subprocess.run(
        [GRASP_BAG, "info", str(bag)], capture_output=True, text=True, timeout=60
    )
    assert before.returncode == 2 and "recover" in before.stderr, before.stderr
    assert "Traceback" not in before.stderr

    rec = subprocess.run(
        [GRASP_BAG, "recover", str(bag)], capture_output=True, text=True, timeout=120
    )
    assert rec.returncode == 0, rec.stderr
    after = subprocess.run(
        [GRASP_BAG, "info", str(bag), "--json"], capture_output=True, text=True, timeout=60
    )
    assert after.returncode == 0, after.stderr

    sent = {
        int(i): int(t) for i, t in (line.split() for line in log.read_text().split("\n") if line)
    }
    decoded = _decode_mcap(bag / "crashed_0.mcap")["/gripper/command"]
    seqs = [int(m.header.frame_id) for m in decoded]
    assert len(seqs) == len(set(seqs)), "duplicated messages after recovery"
    for m in decoded:  # every recovered message is one that was sent, with its values
        i = int(m.header.frame_id)
        assert m.twist.linear.x == float(i)
        assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == sent[i]
    cutoff = kill_ns - int((CHUNK_DURATION_S + LATENCY_MARGIN_S) * 1e9)
    must_have = {i for i, t in sent.items() if t < cutoff}
    assert len(must_have) > 500, "the recording was too short to test anything"
    missing = sorted(must_have - set(seqs))
    assert not missing, f"{len(missing)} messages older than the bound were lost: {missing[:10]}"
    newest = max(sent[i] for i in seqs)
    print(
        f"recovered {len(seqs)} of {len(sent)} sent; newest recovered message "
        f"{(kill_ns - newest) * 1e-9:.3f} s before the kill"
    )
    assert json.loads(after.stdout)["message_count"] == len(seqs)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == len(seqs)
    assert (
        meta["topics_with_message_count"][0]["topic_metadata"]["type"]
        == "geometry_msgs/msg/TwistStamped"
    )
    assert (bag / "crashed_0.mcap.orig").is_file()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))
