"""The CDR hop codecs encode and decode every contract type exactly as rclpy does."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from grasp_common import contract
from grasp_common.cdr import (
    STAMPED_FLOATS,
    TYPESTORE,
    StampedCodec,
    message,
    ros_type,
    typename_of,
)

# rclpy's serialization in this process: the reference the codecs are checked against.
pytestmark = pytest.mark.ros

CONTRACT_TYPES = sorted(
    {t.type for t in contract.TOPICS} | {contract.CLOCK.type, contract.ROLL.type}
)

_FIELDS = {
    "geometry_msgs/msg/PointStamped": ("point", ("x", "y", "z")),
    "geometry_msgs/msg/Vector3Stamped": ("vector", ("x", "y", "z")),
    "geometry_msgs/msg/TwistStamped": (
        "twist",
        ("linear.x", "linear.y", "linear.z", "angular.x", "angular.y", "angular.z"),
    ),
    "geometry_msgs/msg/WrenchStamped": (
        "wrench",
        ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z"),
    ),
}
VALUES = (1.5, -2.25e-3, 3.0e9, -0.0, 7.125, math.pi)


def _rclpy_stamped(typename: str, stamp_ns: int, frame: str, values) -> object:
    msg = ros_type(typename)()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id = frame
    _set_floats(msg, typename, values)
    return msg


def _set_floats(msg, typename: str, values) -> None:
    """Set the float64 fields of a stamped message (either library's object), in order."""
    body_name, paths = _FIELDS[typename]
    body = getattr(msg, body_name)
    for path, value in zip(paths, values, strict=False):
        obj = body
        *parents, leaf = path.split(".")
        for p in parents:
            obj = getattr(obj, p)
        setattr(obj, leaf, value)


def test_every_contract_type_is_known_to_both_codecs():
    for typename in CONTRACT_TYPES:
        assert typename in TYPESTORE.types, typename
        assert typename_of(ros_type(typename)) == typename


@pytest.mark.parametrize("typename", sorted(STAMPED_FLOATS))
@pytest.mark.parametrize("frame", ["", "slip_finger", "left/fsr_finger", "abcdefg"])
def test_stamped_codec_matches_rclpy_byte_for_byte(typename, frame):
    count = STAMPED_FLOATS[typename]
    values = VALUES[:count]
    stamp_ns = 1_797_000_123_456_789_012 % (2**31 * 1_000_000_000)
    expected = serialize_message(_rclpy_stamped(typename, stamp_ns, frame, values))
    codec = StampedCodec(typename, frame)
    # Equal byte for byte but for the alignment padding before the float64 fields, whose
    # content CDR leaves unspecified (rclpy's holds whatever its buffer held; ours zeros).
    start = 16 + len(frame) + 1
    pad = -(start - 4) % 8
    expected_zero_pad = expected[:start] + b"\x00" * pad + expected[start + pad :]
    assert codec.encode(stamp_ns, values) == expected_zero_pad
    # Decoding rclpy's bytes gives the stamp and floats back, whatever codec's own frame.
    got_stamp, got_values = StampedCodec(typename, "other").decode(expected)
    assert got_stamp == stamp_ns
    assert got_values == pytest.approx(values, abs=0.0)
    assert codec.frame_of(expected) == frame
    back = deserialize_message(codec.encode(stamp_ns, values), ros_type(typename))
    assert back.header.frame_id == frame


def test_stamped_codec_rejects_malformed_bytes():
    codec = StampedCodec("geometry_msgs/msg/TwistStamped", "f")
    good = codec.encode(5, (0.0,) * 6)
    for bad in (b"", good[:20], b"\x00\x00\x00\x00" + good[4:], good[:12] + b"\xff" * 4):
        with pytest.raises(ValueError):
            codec.decode(bad)
    with pytest.raises(ValueError):
        StampedCodec("sensor_msgs/msg/JointState")


def _sample_rosbags(typename: str):
    """A rosbags message of ``typename`` with non-default values where the type has them."""
    m = message(typename)
    if hasattr(m, "header"):
        m.header.stamp.sec, m.header.stamp.nanosec = 12, 345
        m.header.frame_id = "gripper"
    if typename == "sensor_msgs/msg/JointState":
        m.name = ["finger_gap"]
        m.position = np.array([0.042])
        m.velocity = np.array([-0.001])
        m.effort = np.array([5.5])
    elif typename == "std_msgs/msg/String":
        m.data = "hold"
    elif typename == "std_msgs/msg/Float64":
        m.data = 0.25
    elif typename == "rosgraph_msgs/msg/Clock":
        m.clock.sec, m.clock.nanosec = 3, 4
    elif typename == "diagnostic_msgs/msg/DiagnosticArray":
        status = message(
            "diagnostic_msgs/msg/DiagnosticStatus",
            level=bytes([1])[0],
            name="gripper_driver",
            message="ok",
            hardware_id="sim",
        )
        status.values = [message("diagnostic_msgs/msg/KeyValue", key="k", value="v")]
        m.status = [status]
    elif typename in STAMPED_FLOATS:
        _set_floats(m, typename, VALUES)
    return m


@pytest.mark.parametrize("typename", CONTRACT_TYPES)
def test_rosbags_codec_matches_rclpy_for_every_contract_type(typename):
    msg = _sample_rosbags(typename)
    data = bytes(TYPESTORE.serialize_cdr(msg, typename))
    # rclpy reads the rosbags bytes; rosbags reads what rclpy writes of that message back
    # to the same message (rosbags zeroes the padding, so its bytes compare exactly).
    decoded = deserialize_message(data, ros_type(typename))
    again = TYPESTORE.deserialize_cdr(serialize_message(decoded), typename)
    assert bytes(TYPESTORE.serialize_cdr(again, typename)) == data
    if hasattr(decoded, "header"):
        assert (decoded.header.stamp.sec, decoded.header.frame_id) == (12, "gripper")
