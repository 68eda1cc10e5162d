"""Throughput of the bag tools: offline write and read, and live recording at graph rates.

Run: ``.venv/bin/python benchmarks/bag_throughput.py [--messages N] [--live-seconds S]``

1. Offline write: N pre-serialised geometry_msgs/TwistStamped CDR blobs through
   :class:`grasp_bag.writer.BagWriter` (no compression and zstd), msg/s.
2. Read back: raw iteration with the ``mcap`` reader (file order and log-time order),
   :meth:`BagReader.raw_messages`, and decoding with :meth:`BagReader.messages`, msg/s.
3. Live: a publisher process at the graph's rates (mouse positions 2 x 1 kHz PointStamped,
   slip velocity and gripper command 2 x 1 kHz TwistStamped, FSR 62.5 Hz WrenchStamped,
   desired forces 3 x 1 kHz WrenchStamped) and ``grasp_bag record`` as a separate process:
   messages sent vs recorded, recorder queue drops, recorder CPU share and peak RSS.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LIVE_STREAMS = (  # (contract topic, rate Hz)
    ("slip_sensor/sensor1/position", 1000.0),
    ("slip_sensor/sensor2/position", 1000.0),
    ("slip/velocity", 1000.0),
    ("gripper/command", 1000.0),
    ("fsr/force", 62.5),
    ("grasp/desired_force", 1000.0),
    ("grasp/desired_force_v", 1000.0),
    ("grasp/desired_force_w", 1000.0),
)


def _twist_blobs(n: int) -> list[bytes]:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    v3, out = t["geometry_msgs/msg/Vector3"], []
    for i in range(n):
        msg = t["geometry_msgs/msg/TwistStamped"](
            t["std_msgs/msg/Header"](
                t["builtin_interfaces/msg/Time"](i // 1000, i % 1000), "slip_finger"
            ),
            t["geometry_msgs/msg/Twist"](v3(0.0, 1e-6 * i, 0.0), v3(0.0, 0.0, -1e-6 * i)),
        )
        out.append(bytes(store.serialize_cdr(msg, "geometry_msgs/msg/TwistStamped")))
    return out


def offline(n: int, workdir: Path) -> None:
    from mcap.reader import make_reader

    from grasp_bag.reader import open_bag
    from grasp_bag.writer import BagWriter

    blobs = _twist_blobs(n)
    print(f"offline: {n} TwistStamped messages of {len(blobs[0])} B")
    for compression in ("none", "zstd"):
        path = workdir / f"offline_{compression}"
        t0 = time.perf_counter()
        writer = BagWriter(path, compression=compression, chunk_duration_s=None)
        ch = writer.add_topic("/slip/velocity", "geometry_msgs/msg/TwistStamped")
        base = 1_700_000_000_000_000_000
        for i, blob in enumerate(blobs):
            writer.write(ch, base + i * 1_000_000, blob)
        summary = writer.close()
        dt = time.perf_counter() - t0
        size = summary.mcap_path.stat().st_size
        print(
            f"  write {compression:>4}: {n / dt:>9.0f} msg/s  ({size / 1e6:.1f} MB, "
            f"{summary.chunk_count} chunks)"
        )
        mcap_file = summary.mcap_path
        for order in (False, True):
            t0 = time.perf_counter()
            with mcap_file.open("rb") as f:
                count = sum(1 for _ in make_reader(f).iter_messages(log_time_order=order))
            dt = time.perf_counter() - t0
            label = "log-time order" if order else "file order"
            print(f"  read  {compression:>4}: {count / dt:>9.0f} msg/s  raw mcap reader, {label}")
        reader = open_bag(path)
        t0 = time.perf_counter()
        count = sum(1 for _ in reader.raw_messages())
        dt = time.perf_counter() - t0
        print(f"  read  {compression:>4}: {count / dt:>9.0f} msg/s  BagReader.raw_messages")
        t0 = time.perf_counter()
        count = sum(1 for _ in reader.messages())
        dt = time.perf_counter() - t0
        print(f"  read  {compression:>4}: {count / dt:>9.0f} msg/s  BagReader.messages (decoded)")


# --------------------------------------------------------------------------- live part
def publisher_main(seconds: float) -> None:
    """Child process: publish LIVE_STREAMS for ``seconds`` once all are subscribed."""
    import importlib

    import rclpy
    from rclpy.serialization import serialize_message

    from grasp_common import contract
    from grasp_common.qos import for_topic

    rclpy.init()
    node = rclpy.create_node("bag_benchmark_publisher")
    streams = []
    for name, rate in LIVE_STREAMS:
        topic = contract.topic(name)
        pkg, kind, cls = topic.type.split("/")
        msg_class = getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
        pub = node.create_publisher(msg_class, name, for_topic(topic))
        msg = msg_class()
        msg.header.frame_id = "bench"
        streams.append([name, rate, pub, serialize_message(msg), 0])
    deadline = time.monotonic() + 30.0
    while not all(s[2].get_subscription_count() for s in streams):
        if time.monotonic() > deadline:
            print("NO SUBSCRIBER", flush=True)
            sys.exit(3)
        time.sleep(0.05)
    print("READY", flush=True)
    start = time.monotonic()
    tick = 0
    while True:
        now = time.monotonic() - start
        if now >= seconds:
            break
        for s in streams:
            due = int(now * s[1]) + 1
            while s[4] < due:
                s[2].publish(s[3])
                s[4] += 1
        tick += 1
        time.sleep(max(0.0, start + tick * 1e-3 - time.monotonic()))
    for name, _, _, _, sent in streams:
        print(f"SENT {name} {sent}", flush=True)
    print("DONE", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _peak_rss_mb(pid: int) -> float:
    text = Path(f"/proc/{pid}/status").read_text()
    return int(re.search(r"VmHWM:\s+(\d+) kB", text).group(1)) / 1024


def live(seconds: float, workdir: Path, executor: str, compression: str) -> None:
    from grasp_bag.reader import open_bag

    env = dict(
        os.environ,
        ROS_DOMAIN_ID=os.environ.get("BENCH_DOMAIN_ID", "59"),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONUNBUFFERED="1",
        GRASP_EXECUTOR=executor,
    )
    env.pop("ROS_LOCALHOST_ONLY", None)
    bag = workdir / f"live_{executor}_{compression}"
    grasp_bag = str(Path(sys.executable).parent / "grasp_bag")
    rec_cmd = [grasp_bag, "record", "-o", str(bag), *[n for n, _ in LIVE_STREAMS]]
    if compression == "zstd":
        rec_cmd.append("--zstd")
    rec = subprocess.Popen(
        rec_cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    pub = subprocess.Popen(
        [sys.executable, __file__, "--publisher", str(seconds)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        line = pub.stdout.readline()
        if "READY" not in line:
            raise RuntimeError(f"publisher did not start: {line}{pub.stdout.read()}")
        cpu0, wall0 = _cpu_seconds(rec.pid), time.monotonic()
        pub_out = pub.communicate(timeout=seconds + 60)[0]
        cpu1, wall1 = _cpu_seconds(rec.pid), time.monotonic()
        time.sleep(1.0)  # let the recorder drain its DDS readers and queue
        peak = _peak_rss_mb(rec.pid)
        rec.send_signal(signal.SIGINT)
        rec_out = rec.communicate(timeout=60)[0]
    finally:
        for p in (pub, rec):
            if p.poll() is None:
                p.kill()
                p.wait()
    sent = {m[0]: int(m[1]) for m in re.findall(r"SENT (\S+) (\d+)", pub_out)}
    reader = open_bag(bag)
    recorded = {n.lstrip("/"): reader.count(n) for n in reader.topics()}
    dropped = re.search(r"(\d+) dropped|DROPPED (\d+)", rec_out)
    drops = int(next(g for g in dropped.groups() if g)) if dropped else -1
    total_sent, total_rec = sum(sent.values()), sum(recorded.get(n, 0) for n in sent)
    print(
        f"live ({executor} executor, compression {compression}, {seconds:g} s, "
        f"{total_sent / seconds:.0f} msg/s offered):"
    )
    print(
        f"  sent {total_sent}, recorded {total_rec} "
        f"({total_sent - total_rec} lost before the recorder's queue), queue drops {drops}"
    )
    for name in sent:
        print(f"    {name:<30} sent {sent[name]:>6}  recorded {recorded.get(name, 0):>6}")
    print(
        f"  recorder CPU {100 * (cpu1 - cpu0) / (wall1 - wall0):.0f} % of one core, "
        f"peak RSS {peak:.0f} MB, bag {reader.size_bytes / 1e6:.1f} MB"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=200_000)
    parser.add_argument("--live-seconds", type=float, default=10.0)
    parser.add_argument(
        "--executors",
        default="single,events",
        help="comma separated GRASP_EXECUTOR values for the live part",
    )
    parser.add_argument("--compression", default="zstd", choices=("none", "zstd"))
    parser.add_argument("--skip-offline", action="store_true")
    parser.add_argument("--skip-live", action="store_true")
    parser.add_argument("--publisher", type=float, default=None, help=argparse.SUPPRESS)
    ns = parser.parse_args()
    if ns.publisher is not None:
        publisher_main(ns.publisher)
        return
    with tempfile.TemporaryDirectory(prefix="bag_bench_") as tmp:
        if not ns.skip_offline:
            offline(ns.messages, Path(tmp))
        if not ns.skip_live:
            for executor in ns.executors.split(","):
                live(ns.live_seconds, Path(tmp), executor, ns.compression)


if __name__ == "__main__":
    main()
