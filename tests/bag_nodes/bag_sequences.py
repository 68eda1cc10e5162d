"""Known message sequences for the bag tests: the values of message ``i`` on each topic.

The publisher process builds rclpy messages from :func:`fields`; the tests compare the
decoded bag messages (rosbags or mcap_ros2 objects) against the same dict, so both sides
share one definition of what was sent. Paths are attribute paths; ``status.0.message``
indexes a sequence.
"""

from __future__ import annotations

from typing import Any

from grasp_common import contract

TEST_STATUS_NAME = "bag_test_publisher"


def topic_index(name: str) -> int:
    """Position of ``name`` in the contract (used to make values differ between topics)."""
    return [t.name for t in contract.TOPICS].index(name)


def fields(topic: contract.Topic, i: int) -> dict[str, Any]:
    """Attribute path -> value of message ``i`` on ``topic``."""
    k = topic_index(topic.name)
    stamp = {
        "header.stamp.sec": 1000 + i,
        "header.stamp.nanosec": 1000 * i + k,
        "header.frame_id": f"{topic.name}#{i}",
    }
    kind = topic.type.split("/")[-1]
    if kind == "WrenchStamped":
        return {
            **stamp,
            "wrench.force.x": -float(i),
            "wrench.force.z": k + 0.25 * i,
            "wrench.torque.z": 1e-3 * i,
        }
    if kind == "PointStamped":
        return {**stamp, "point.x": float(i), "point.y": 0.5 * k, "point.z": -1e-6 * i}
    if kind == "TwistStamped":
        return {
            **stamp,
            "twist.linear.x": 1e-3 * i,
            "twist.linear.y": float(k),
            "twist.angular.z": -0.5 * i,
        }
    if kind == "Vector3Stamped":
        return {**stamp, "vector.x": float(i), "vector.y": float(k), "vector.z": 1.5}
    if kind == "JointState":
        return {
            **stamp,
            "name": ["finger"],
            "position": [1e-4 * i],
            "velocity": [float(k)],
            "effort": [0.1 * i],
        }
    if kind == "String":
        return {"data": f"{topic.name}#{i}"}
    if kind == "DiagnosticArray":
        return {
            **stamp,
            "status.0.name": TEST_STATUS_NAME,
            "status.0.message": f"#{i}",
            "status.0.hardware_id": topic.name,
            "status.0.values.0.key": "seq",
            "status.0.values.0.value": str(i),
        }
    raise ValueError(f"no test sequence for {topic.type}")


def get(msg: Any, path: str) -> Any:
    """The value at ``path`` of a message object (numeric parts index sequences)."""
    for part in path.split("."):
        msg = msg[int(part)] if part.isdigit() else getattr(msg, part)
    if isinstance(msg, (str, int, float)):
        return msg
    return [x.item() if hasattr(x, "item") else x for x in msg]


def mismatches(msg: Any, expected: dict[str, Any], rel: float = 1e-12) -> list[str]:
    """Paths whose decoded value differs from ``expected`` (floats to ``rel``)."""
    bad = []
    for path, want in expected.items():
        have = get(msg, path)
        if isinstance(want, float):
            ok = abs(have - want) <= rel * max(1.0, abs(want))
        elif isinstance(want, list) and want and isinstance(want[0], float):
            ok = len(have) == len(want) and all(
                abs(h - w) <= rel * max(1.0, abs(w)) for h, w in zip(have, want, strict=True)
            )
        else:
            ok = have == want
        if not ok:
            bad.append(f"{path}: {have!r} != {want!r}")
    return bad


def sequence_number(topic: contract.Topic, msg: Any) -> int:
    """The ``i`` a decoded message of :func:`fields` carries."""
    if topic.type.endswith("/String"):
        return int(msg.data.rsplit("#", 1)[1])
    return int(msg.header.frame_id.rsplit("#", 1)[1])
