"""Test publisher for the bag tests: known message sequences on contract topics.

``sequence`` mode: once every listed topic has a subscriber, publish messages 0..N-1 of
:func:`bag_sequences.fields` on every topic (round robin, ``--rate`` messages/s in
total) with the topic's real type, print ``DONE <count>`` once the subscribers have
acknowledged them, and stay up until SIGINT.

``late`` mode: std_msgs/String ``late#i`` on ``--topic`` (a name outside the contract)
once a subscriber appears, ``--count`` messages, then stay up until SIGINT.

``stream`` mode: publish geometry_msgs/TwistStamped on ``--topic`` at ``--rate`` Hz with
``header.stamp`` = wall time of publication and ``header.frame_id`` = sequence number
until SIGINT/SIGTERM; on exit write ``seq stamp_ns`` lines to ``--log``.

Every publisher is reliable (depth 1000; transient local for latched contract topics),
so what reaches a matched subscriber's DDS reader is everything that was sent.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import bag_sequences
import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from grasp_common import contract


def _qos(topic: contract.Topic) -> QoSProfile:
    latched = topic.qos == "transient_local"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1000,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE),
    )


def _msg_class(msgtype: str):
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def build(topic: contract.Topic, i: int):
    """The rclpy message ``i`` of ``topic``."""
    msg = _msg_class(topic.type)()
    values = bag_sequences.fields(topic, i)
    if topic.type.endswith("DiagnosticArray"):
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        msg.status = [DiagnosticStatus(values=[KeyValue()])]
    for path, value in values.items():
        target = msg
        parts = path.split(".")
        for part in parts[:-1]:
            target = target[int(part)] if part.isdigit() else getattr(target, part)
        setattr(target, parts[-1], value)
    return msg


def run_sequence(
    node, topics: list[contract.Topic], count: int, rate: float, timeout: float
) -> None:
    pubs = [node.create_publisher(_msg_class(t.type), t.name, _qos(t)) for t in topics]
    deadline = time.monotonic() + timeout
    while not all(p.get_subscription_count() > 0 for p in pubs):
        if time.monotonic() > deadline:
            missing = [
                t.name for t, p in zip(topics, pubs, strict=True) if not p.get_subscription_count()
            ]
            print(f"NO SUBSCRIBER on {missing}", flush=True)
            sys.exit(3)
        time.sleep(0.05)
    print("READY", flush=True)
    period = 1.0 / rate
    next_time = time.monotonic()
    sent = 0
    for i in range(count):
        for topic, pub in zip(topics, pubs, strict=True):
            pub.publish(build(topic, i))
            sent += 1
            next_time += period
            time.sleep(max(0.0, next_time - time.monotonic()))
    # DONE once the readers have them (reliable: acknowledged), not when they are sent
    acked = all(pub.wait_for_all_acked(Duration(seconds=10)) for pub in pubs)
    print(f"DONE {sent}" if acked else f"NOT ACKED {sent}", flush=True)
    while rclpy.ok():
        time.sleep(0.05)


def run_stream(node, name: str, rate: float, log: Path) -> None:
    from geometry_msgs.msg import TwistStamped

    topic = contract.topic(name)
    pub = node.create_publisher(TwistStamped, name, _qos(topic))
    while pub.get_subscription_count() == 0 and rclpy.ok():
        time.sleep(0.02)
    print("READY", flush=True)
    sent: list[tuple[int, int]] = []
    period = 1.0 / rate
    next_time = time.monotonic()
    msg = TwistStamped()
    try:
        while rclpy.ok():
            now = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
            msg.header.frame_id = str(len(sent))
            msg.twist.linear.x = float(len(sent))
            pub.publish(msg)
            sent.append((len(sent), now))
            next_time += period
            time.sleep(max(0.0, next_time - time.monotonic()))
    finally:
        log.write_text("".join(f"{i} {t}\n" for i, t in sent))


def run_late(node, name: str, count: int, timeout: float) -> None:
    """std_msgs/String ``late#i`` on a topic outside the contract, once it is subscribed."""
    from std_msgs.msg import String

    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE
    )
    pub = node.create_publisher(String, name, qos)
    deadline = time.monotonic() + timeout
    while pub.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            print(f"NO SUBSCRIBER on {name}", flush=True)
            sys.exit(3)
        time.sleep(0.02)
    print("READY", flush=True)
    for i in range(count):
        pub.publish(String(data=f"late#{i}"))
        time.sleep(0.005)
    # DONE once the reader has them (reliable: acknowledged), not when they are sent
    acked = pub.wait_for_all_acked(Duration(seconds=10))
    print(f"DONE {count}" if acked else f"NOT ACKED {count}", flush=True)
    while rclpy.ok():
        time.sleep(0.05)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("mode", choices=("sequence", "stream", "late"))
    parser.add_argument("--topics", nargs="*", default=None)
    parser.add_argument("--topic", default="gripper/command")
    parser.add_argument("--count", type=int, default=10)
    parser.add_argument("--rate", type=float, default=200.0)
    parser.add_argument("--timeout", type=float, default=30.0)
    parser.add_argument("--log", type=Path, default=None)
    ns = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("bag_test_publisher")
    try:
        if ns.mode == "sequence":
            topics = [contract.topic(n) for n in ns.topics] if ns.topics else list(contract.TOPICS)
            run_sequence(node, topics, ns.count, ns.rate, ns.timeout)
        elif ns.mode == "late":
            run_late(node, ns.topic, ns.count, ns.timeout)
        else:
            run_stream(node, ns.topic, ns.rate, ns.log)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
