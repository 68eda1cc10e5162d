"""Bag files without ROS: writer format, reader core, recovery of cut files, plotting.

Bags are written with :class:`grasp_bag.writer.BagWriter` from messages serialised
by rosbags, read back by :mod:`grasp_bag.reader` and by the independent
``rosbags`` reader.
"""

from __future__ import annotations

import json
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore

from grasp_bag import plot as bag_plot
from grasp_bag.reader import BagError, open_bag
from grasp_bag.recover import recover
from grasp_bag.writer import CONTRACT_QOS, BagWriteError, BagWriter, qos_profile

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
T0 = 1_700_000_000_000_000_000
N = 300  # messages per topic


def twist(i: int) -> bytes:
    msg = T["geometry_msgs/msg/TwistStamped"](
        T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](i, 7), f"f{i}"),
        T["geometry_msgs/msg/Twist"](
            T["geometry_msgs/msg/Vector3"](0.0, 1e-3 * i, 0.0),
            T["geometry_msgs/msg/Vector3"](0.0, 0.0, -0.01 * i),
        ),
    )
    return bytes(STORE.serialize_cdr(msg, "geometry_msgs/msg/TwistStamped"))


def wrench(z: float) -> bytes:
    msg = T["geometry_msgs/msg/WrenchStamped"](
        T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](0, 0), ""),
        T["geometry_msgs/msg/Wrench"](
            T["geometry_msgs/msg/Vector3"](0.0, 0.0, z),
            T["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0),
        ),
    )
    return bytes(STORE.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped"))


def string(text: str) -> bytes:
    return bytes(STORE.serialize_cdr(T["std_msgs/msg/String"](text), "std_msgs/msg/String"))


def write_bag(path: Path, compression: str = "none", chunk_size: int = 4096) -> Path:
    """/slip/velocity and /grasp/state, N messages each 1 ms apart; chunks of 4 KiB."""
    w = BagWriter(path, compression=compression, chunk_size=chunk_size)
    vel = w.add_topic(
        "/slip/velocity",
        "geometry_msgs/msg/TwistStamped",
        [qos_profile("best_effort", "volatile", 5)],
    )
    state = w.add_topic("/grasp/state", "std_msgs/msg/String", [CONTRACT_QOS["transient_local"]])
    for i in range(N):
        w.write(vel, T0 + i * 1_000_000, twist(i))
        w.write(state, T0 + i * 1_000_000 + 1, string(f"s{i}"))
    w.close()
    return path


# --------------------------------------------------------------------------- writer format
@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_writer_output_is_a_rosbag2_v9_mcap_bag(tmp_path: Path, compression: str) -> None:
    from rosbags.rosbag2 import Reader

    bag = write_bag(tmp_path / "b", compression)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["b_0.mcap"]
    assert meta["message_count"] == 2 * N
    assert meta["duration"]["nanoseconds"] == (N - 1) * 1_000_000 + 1
    assert meta["starting_time"]["nanoseconds_since_epoch"] == T0
    with (bag / "b_0.mcap").open("rb") as f:
        reader = make_reader(f)
        header, summary = reader.get_header(), reader.get_summary()
    assert header.profile == "ros2"
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert len(summary.chunk_indexes) > 5  # 4 KiB chunks
    assert {c.compression for c in summary.chunk_indexes} == {
        "" if compression == "none" else "zstd"
    }
    with Reader(bag) as r:  # rosbags parses the QoS and counts
        assert r.message_count == 2 * N
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in r.connections}
        assert qos["/grasp/state"].durability.name == "TRANSIENT_LOCAL"
        assert qos["/slip/velocity"].reliability.name == "BEST_EFFORT"


def test_writer_refuses_existing_bag_and_bad_options(tmp_path: Path) -> None:
    write_bag(tmp_path / "b")
    with pytest.raises(BagWriteError, match="exists already"):
        BagWriter(tmp_path / "b")
    with pytest.raises(BagWriteError, match="compression"):
        BagWriter(tmp_path / "c", compression="gzip")
    with pytest.raises(BagWriteError, match="no message definition"):
        BagWriter(tmp_path / "d").add_topic("/x", "nope_msgs/msg/Nope")


def test_writer_closes_chunks_by_age(tmp_path: Path) -> None:
    now = [0.0]
    w = BagWriter(tmp_path / "aged", chunk_size=1 << 30, chunk_duration_s=0.5, clock=lambda: now[0])
    ch = w.add_topic("/slip/velocity", "geometry_msgs/msg/TwistStamped")
    for i in range(10):  # one message every 0.2 s -> a chunk every 3 messages
        w.write(ch, T0 + i, twist(i))
        now[0] += 0.2
        w.poll()
    assert w.chunk_count == 3
    w.close()


# --------------------------------------------------------------------------- reader core
def test_reader_topics_counts_and_decoded_messages(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "b", "zstd")
    for target in (bag, bag / "b_0.mcap"):
        reader = open_bag(target)
        assert reader.topics() == {
            "/slip/velocity": "geometry_msgs/msg/TwistStamped",
            "/grasp/state": "std_msgs/msg/String",
        }
        assert reader.count("/slip/velocity") == N and reader.count() == 2 * N
        assert reader.duration_s == pytest.approx(((N - 1) * 1_000_000 + 1) * 1e-9)
        msgs = list(reader.messages(["/slip/velocity"]))
        assert [t for _, t, _ in msgs] == [T0 + i * 1_000_000 for i in range(N)]
        _, _, last = msgs[-1]
        assert last.header.stamp.sec == N - 1 and last.header.frame_id == f"f{N - 1}"
        assert last.twist.linear.y == pytest.approx(1e-3 * (N - 1))
        states = [m.data for _, _, m in reader.messages(["/grasp/state"])]
        assert states == [f"s{i}" for i in range(N)]
    with pytest.raises(BagError, match="no topic /nope"):
        open_bag(bag).count("/nope")


def test_reader_registers_types_defined_only_in_the_bag(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / "custom")
    ch = w.add_topic(
        "/custom", "my_msgs/msg/Pair", msgdef="float64 a\nint32 b\n", type_hash="RIHS01_" + "0" * 64
    )
    w.write(ch, T0, struct.pack("<4sdi", b"\x00\x01\x00\x00", 2.5, -3))
    w.close()
    ((_, _, msg),) = open_bag(tmp_path / "custom").messages()
    assert (msg.a, msg.b) == (2.5, -3)


def _truncated(tmp_path: Path) -> Path:
    bag = write_bag(tmp_path / "cut")
    mcap = bag / "cut_0.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    return bag


def _random_bytes(tmp_path: Path) -> Path:
    path = tmp_path / "noise.mcap"
    path.write_bytes(np.random.default_rng(1).bytes(5000))
    return path


def _no_metadata(tmp_path: Path) -> Path:
    bag = write_bag(tmp_path / "nometa")
    (bag / "metadata.yaml").unlink()
    return bag


def _unknown_type(tmp_path: Path) -> Path:
    w = BagWriter(tmp_path / "unknown")
    ch = w.add_topic("/mystery", "mystery_msgs/msg/Thing", msgdef="")
    w.write(ch, T0, b"\x00\x01\x00\x00\x01\x02\x03\x04")
    w.close()
    return tmp_path / "unknown"


BAD_BAGS = {
    "truncated": (
        _truncated,
        r"cut_0\.mcap is truncated after byte \d+: no summary section; "
        r"run 'grasp_bag recover'",
    ),
    "random_bytes": (_random_bytes, r"noise\.mcap is not an MCAP file"),
    "missing_metadata": (
        _no_metadata,
        r"has no metadata\.yaml; if the recorder was killed, "
        r"run 'grasp_bag recover",
    ),
    "unknown_type": (
        _unknown_type,
        r"topic /mystery has type 'mystery_msgs/msg/Thing' and no "
        r"message definition",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_BAGS))
def test_reader_bad_input_raises_bag_error(tmp_path: Path, case: str) -> None:
    make, pattern = BAD_BAGS[case]
    with pytest.raises(BagError, match=pattern):
        open_bag(make(tmp_path))


def test_reader_missing_path_and_bad_metadata(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="does not exist"):
        open_bag(tmp_path / "nowhere")
    bag = write_bag(tmp_path / "b")
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed")
    with pytest.raises(BagError, match="not valid YAML"):
        open_bag(bag)
    (bag / "metadata.yaml").write_text(
        yaml.safe_dump(
            {
                "rosbag2_bagfile_information": {
                    "storage_identifier": "sqlite3",
                    "relative_file_paths": ["b_0.db3"],
                }
            }
        )
    )
    with pytest.raises(BagError, match="storage 'sqlite3' is not supported"):
        open_bag(bag)


# --------------------------------------------------------------------------- recovery
def _chunks(mcap: Path) -> list[tuple[int, list[int]]]:
    """(end offset, message log times) of each chunk record of a complete file."""
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    out = []
    with mcap.open("rb") as f:
        for record in StreamReader(f, emit_chunks=True).records:
            if isinstance(record, Chunk):
                times = [r.log_time for r in breakup_chunk(record) if isinstance(r, Message)]
                out.append((f.tell(), times))
    return out


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_recover_keeps_every_complete_chunk(tmp_path: Path, compression: str) -> None:
    bag = write_bag(tmp_path / "full", compression)
    mcap = bag / "full_0.mcap"
    chunks = _chunks(mcap)
    data = mcap.read_bytes()
    k = len(chunks) // 2
    cut = chunks[k][0] - 10  # inside chunk k: chunks 0..k-1 come back, nothing of chunk k
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "broken_0.mcap").write_bytes(data[:cut])
    report = recover(broken)
    assert not report.was_complete and report.chunks == k
    reader = open_bag(broken)
    kept = [t for _, t, _ in reader.messages()]
    assert kept == sorted(t for _, times in chunks[:k] for t in times)
    assert reader.compression == ("none" if compression == "none" else "zstd")
    assert (broken / "broken_0.mcap.orig").read_bytes() == data[:cut]
    meta = yaml.safe_load((broken / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == len(kept)
    assert {
        t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"][0]["durability"]
        for t in meta["topics_with_message_count"]
    } == {"/slip/velocity": "volatile", "/grasp/state": "transient_local"}


def test_recover_in_place_twice_never_loses_the_original(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "twice")
    mcap = bag / "twice_0.mcap"
    data = mcap.read_bytes()
    cut = data[: _chunks(mcap)[2][0] - 10]
    mcap.write_bytes(cut)
    first = recover(bag)
    recovered = mcap.read_bytes()
    assert (bag / "twice_0.mcap.orig").read_bytes() == cut
    with pytest.raises(BagError, match=r"twice_0\.mcap\.orig exists: .* -o OUT"):
        recover(bag)
    run = subprocess.run(
        [GRASP_BAG, "recover", str(bag)], capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr
    assert run.stderr.startswith("grasp_bag recover: error: twice_0.mcap.orig exists")
    assert len(run.stderr.strip().splitlines()) == 1, run.stderr
    with pytest.raises(BagError, match="the original kept by an earlier recovery"):
        recover(bag / "twice_0.mcap.orig")
    # nothing was touched: the original, the repaired bag, no staging directory left
    assert (bag / "twice_0.mcap.orig").read_bytes() == cut
    assert mcap.read_bytes() == recovered
    assert sorted(p.name for p in bag.iterdir()) == [
        "metadata.yaml",
        "twice_0.mcap",
        "twice_0.mcap.orig",
    ]
    assert open_bag(bag).count() == first.messages
    # the original can still be recovered elsewhere
    again = recover(bag / "twice_0.mcap.orig", tmp_path / "copy")
    assert again.messages == first.messages


def test_recover_to_new_directory_and_nothing_to_recover(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "ok")
    report = recover(bag / "ok_0.mcap", tmp_path / "copy")
    assert report.was_complete and report.messages == 2 * N
    assert open_bag(tmp_path / "copy").count() == 2 * N
    header_only = tmp_path / "empty"
    header_only.mkdir()
    (header_only / "empty_0.mcap").write_bytes((bag / "ok_0.mcap").read_bytes()[:40])
    with pytest.raises(BagError, match="holds no complete chunk"):
        recover(header_only)
    with pytest.raises(BagError, match="not an MCAP file"):
        recover(_random_bytes(tmp_path))


# --------------------------------------------------------------------------- plotting
def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_plot_grasp_draws_all_panels_and_notes_missing(tmp_path: Path) -> None:
    t = np.linspace(0.0, 6.0, 600)
    series = {
        "F_a": (t, np.minimum(5.0, t)),
        "F_d": (t, np.full_like(t, 5.0)),
        "v": (t, np.exp(-t) * 3.0),
        "w": (t, np.zeros_like(t)),
    }
    states = [(0.0, "CLOSE"), (2.0, "LIFT"), (3.0, "REGRASP"), (5.0, "HOLD")]
    out = tmp_path / "fig.png"
    notes = bag_plot.plot_grasp(series, states, out, "synthetic")
    assert notes == ["not in the data: F_d^v, F_d^w"]
    assert _png_size(out) == (960, 900)  # 8 x 7.5 in at 120 dpi
    assert out.stat().st_size > 30_000


def test_plot_bag_extracts_series_and_phases(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / "grasp")
    fa = w.add_topic("/fsr/force", "geometry_msgs/msg/WrenchStamped")
    vel = w.add_topic("/slip/velocity", "geometry_msgs/msg/TwistStamped")
    st = w.add_topic("/grasp/state", "std_msgs/msg/String")
    for i in range(100):
        t = T0 + i * 10_000_000
        if i in (0, 40, 70):
            w.write(st, t, string({0: "CLOSE", 40: "LIFT", 70: "HOLD"}[i]))
        w.write(fa, t, wrench(0.05 * i))
        w.write(vel, t, twist(i))
    w.close()
    series, states, notes = bag_plot.series_from_bag(open_bag(tmp_path / "grasp"))
    assert [name for _, name in states] == ["CLOSE", "LIFT", "HOLD"]
    assert states[1][0] == pytest.approx(0.4)
    assert series["F_a"][1][-1] == pytest.approx(0.05 * 99)
    assert series["v"][1][10] == pytest.approx(1e-3 * 10 * 1e3)  # m/s -> mm/s
    assert series["w"][1][10] == pytest.approx(-0.1)
    assert "F_d" not in series and notes == []
    out = tmp_path / "grasp.png"
    shown = bag_plot.plot_bag(tmp_path / "grasp", out)
    assert shown == ["not in the data: F_d, F_d^v, F_d^w"]
    assert _png_size(out) == (960, 900)


# --------------------------------------------------------------------------- command line
GRASP_BAG = str(Path(sys.executable).parent / "grasp_bag")


@pytest.mark.parametrize("command", ["info", "play", "plot"])
@pytest.mark.parametrize("case", sorted(BAD_BAGS))
def test_cli_bad_input_exits_2_with_the_reason(tmp_path: Path, case: str, command: str) -> None:
    make, pattern = BAD_BAGS[case]
    path = make(tmp_path)
    extra = ["-o", str(tmp_path / "x.png")] if command == "plot" else []
    run = subprocess.run(
        [GRASP_BAG, command, str(path), *extra], capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 2, (run.returncode, run.stdout, run.stderr)
    assert re.search(pattern, run.stderr), run.stderr
    assert run.stderr.startswith(f"grasp_bag {command}: error: ")
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "x.png").exists()


def test_cli_info_text_and_json_agree(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "b", "zstd")
    text = subprocess.run([GRASP_BAG, "info", str(bag)], capture_output=True, text=True, timeout=60)
    assert text.returncode == 0, text.stderr
    assert "Compression:       zstd" in text.stdout
    duration = ((N - 1) * 1_000_000 + 1) * 1e-9
    assert re.search(
        r"/slip/velocity\s+geometry_msgs/msg/TwistStamped\s+count\s+300\s+"
        + re.escape(f"{N / duration:.1f} Hz"),
        text.stdout,
    ), text.stdout
    js = subprocess.run(
        [GRASP_BAG, "info", str(bag), "--json"], capture_output=True, text=True, timeout=60
    )
    info = json.loads(js.stdout)
    assert info["message_count"] == 2 * N and info["version"] == 9
    assert {t["name"]: t["count"] for t in info["topics"]} == {
        "/slip/velocity": N,
        "/grasp/state": N,
    }
    rate = next(t["rate_hz"] for t in info["topics"] if t["name"] == "/slip/velocity")
    assert rate == pytest.approx(N / info["duration_s"])


def test_reader_orders_overlapping_chunks_by_log_time(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / "shuffled", chunk_size=1024)
    ch = w.add_topic("/slip/velocity", "geometry_msgs/msg/TwistStamped")
    times = [T0 + ((i * 37) % 200) * 1000 for i in range(200)]  # a permutation of 0..199
    for i, t in enumerate(times):
        w.write(ch, t, twist(i))
    w.close()
    reader = open_bag(tmp_path / "shuffled")
    assert reader.chunk_count > 3
    got = [t for _, t, _ in reader.messages()]
    assert got == sorted(times)
