"""Cheap message hops: serialized publishing and raw subscriptions on the fast topics.

rclpy turns every message into a Python object and back through its C type support, which
costs more than the rest of a 1 kHz hop (measured: ``deserialize_message(TwistStamped)``
~12-16 us, a subscription callback with ``raw=True`` ~9 us against ~27 us deserialised,
``publish(msg)`` ~8 us against ``publish(bytes)`` ~3 us). The hot paths of the graph
therefore move CDR bytes:

* :class:`StampedCodec` for the header-plus-float64 types of the fast streams
  (``PointStamped``, ``Vector3Stamped``, ``TwistStamped``, ``WrenchStamped``): a
  precompiled :class:`struct.Struct` packs ``(stamp, frame_id, floats)`` into the bytes
  rclpy would send (~0.4 us against rosbags' ~1.8 us), and unpacks them (~0.5 us); the
  hops of :mod:`grasp_common.hops` publish and take them;
* :class:`CdrPublisher` / :func:`cdr_subscription` for any other type, with rosbags' CDR
  codec (``serialize_cdr`` ~1.8 us, ``deserialize_cdr`` ~3.3 us) and its message classes.

Both produce and accept the standard little-endian CDR encoding of the ROS 2 message
(encapsulation header ``00 01 00 00``), so other stacks see ordinary messages and tests
check every contract type byte for byte against rclpy.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.node import Node
from rosbags.typesys import Stores, get_typestore

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

_CDR_LE = b"\x00\x01\x00\x00"

# The stamped types whose body after the header is a fixed run of float64 fields.
STAMPED_FLOATS: dict[str, int] = {
    "geometry_msgs/msg/PointStamped": 3,  # point.x, .y, .z
    "geometry_msgs/msg/Vector3Stamped": 3,  # vector.x, .y, .z
    "geometry_msgs/msg/TwistStamped": 6,  # linear.x, .y, .z, angular.x, .y, .z
    "geometry_msgs/msg/WrenchStamped": 6,  # force.x, .y, .z, torque.x, .y, .z
}


def ros_type(typename: str) -> type:
    """Return the rclpy message class of ``typename`` (``pkg/msg/Name``)."""
    import importlib

    pkg, kind, name = typename.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def typename_of(msg_type: type) -> str:
    """``pkg/msg/Name`` of an rclpy message class."""
    module = msg_type.__module__.split(".")
    return f"{module[0]}/{module[1]}/{msg_type.__name__}"


def _layout(frame_id: str, count: int) -> struct.Struct:
    """Header (sec, nanosec, frame_id) and ``count`` float64, as CDR little endian."""
    text = frame_id.encode() + b"\x00"
    end = 12 + len(text)  # body offset after sec, nanosec, length and the string
    pad = -end % 8  # float64 are 8-aligned (relative to the body)
    return struct.Struct(f"<4siII{len(text)}s{pad}x{count}d")


class StampedCodec:
    """Encode and decode one header-plus-floats type with a fixed ``frame_id``.

    ``encode(stamp_ns, values)`` gives the CDR bytes; ``decode(data)`` returns
    ``(stamp_ns, values)`` for any frame id (a different one takes a slower path once per
    length, cached).
    """

    def __init__(self, typename: str, frame_id: str = "") -> None:
        if typename not in STAMPED_FLOATS:
            raise ValueError(f"{typename} is not a header-plus-float64 type")
        self.typename = typename
        self.count = STAMPED_FLOATS[typename]
        self.frame_id = frame_id
        self._text = frame_id.encode() + b"\x00"
        self._out = _layout(frame_id, self.count)
        self._in: dict[int, struct.Struct] = {len(self._text): self._out}

    def encode(self, stamp_ns: int, values: Sequence[float]) -> bytes:
        """Serialise a message with header stamp ``stamp_ns`` and ``values`` to CDR bytes."""
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return self._out.pack(_CDR_LE, sec, nanosec, len(self._text), self._text, *values)

    def decode(self, data: bytes) -> tuple[int, tuple[float, ...]]:
        """``(stamp_ns, floats)`` of a message's CDR bytes (ValueError if malformed)."""
        try:
            length = int.from_bytes(data[12:16], "little")
            layout = self._in.get(length)
            if layout is None:
                if not 0 < length <= len(data) - 16:
                    raise ValueError(f"frame_id length {length} does not fit the message")
                layout = self._in[length] = _layout("x" * (length - 1), self.count)
            fields = layout.unpack_from(data)
        except (struct.error, ValueError) as exc:
            raise ValueError(f"malformed {self.typename}: {exc}") from None
        if fields[0] != _CDR_LE:
            raise ValueError(f"{self.typename}: not little-endian CDR")
        return fields[1] * 1_000_000_000 + fields[2], fields[5:]

    def frame_of(self, data: bytes) -> str:
        """Return the ``header.frame_id`` of a message's CDR bytes."""
        length = int.from_bytes(data[12:16], "little")
        return bytes(data[16 : 16 + length - 1]).decode()


def raw_publish(publisher) -> Callable[[bytes], None]:
    """Return a function that publishes CDR bytes on ``publisher`` at the least cost.

    ``Publisher.publish`` enters the handle's context and tests the argument's type against
    the message class (a metaclass check) on every call, about 1.5 us together, measured;
    this calls rclpy's C publisher directly while the handle is held. It falls back to
    ``Publisher.publish`` where that internal is not there.
    """
    inner = getattr(publisher, "_Publisher__publisher", None)
    if inner is None or not hasattr(inner, "publish_raw"):
        return publisher.publish
    handle = publisher.handle
    publish_raw = inner.publish_raw

    def publish(data: bytes) -> None:
        with handle:
            publish_raw(data)

    return publish


MATCH_CHECK_S = 0.1
"""How often a publisher that skips work without readers asks DDS whether one matched."""


class CdrPublisher:
    """A publisher that serializes rosbags message objects with rosbags' CDR codec.

    ``new(**fields)`` builds a message object of the type to fill and keep; ``publish(msg)``
    sends it, and returns at once while no reader is matched (checked every
    :data:`MATCH_CHECK_S`).
    """

    def __init__(
        self, node: Node, typename: str, topic: str, qos: Any, overrides: bool = True
    ) -> None:
        from grasp_common.qos import create_publisher

        self.typename = typename
        self.publisher = create_publisher(node, ros_type(typename), topic, qos, overrides)
        self._serialize = TYPESTORE.serialize_cdr
        self._publish = raw_publish(self.publisher)
        self._next_check_ns = 0
        self._readers = True

    def new(self, **fields: Any) -> Any:
        """Build a rosbags message object of this publisher's type (see :func:`message`)."""
        return message(self.typename, **fields)

    def has_readers(self) -> bool:
        """Whether any DDS reader is matched (cached for :data:`MATCH_CHECK_S`)."""
        now = time.monotonic_ns()
        if now >= self._next_check_ns:
            self._next_check_ns = now + int(MATCH_CHECK_S * 1e9)
            self._readers = self.publisher.get_subscription_count() > 0
        return self._readers

    def publish(self, msg: Any) -> None:
        """Serialize and publish ``msg``, only while a reader is matched."""
        if self.has_readers():
            self._publish(bytes(self._serialize(msg, self.typename)))


def cdr_subscription(
    node: Node,
    typename: str,
    topic: str,
    qos: Any,
    callback: Callable[[Any], None],
    on_error: Callable[[Exception], None] | None = None,
    overrides: bool = True,
):
    """Subscribe with rosbags' decoder: ``callback(msg)`` gets a rosbags message object.

    ``overrides``: the QoS override parameters of :func:`grasp_common.qos.overriding`.
    """
    from grasp_common.qos import create_subscription

    deserialize = TYPESTORE.deserialize_cdr

    def on_bytes(data: bytes) -> None:
        try:
            msg = deserialize(data, typename)
        except Exception as exc:  # rosbags raises several kinds on bad bytes
            if on_error is not None:
                on_error(exc)
            return
        callback(msg)

    return create_subscription(node, ros_type(typename), topic, on_bytes, qos, overrides, raw=True)


def message(typename: str, **fields: Any) -> Any:
    """Build a rosbags message object of ``typename`` with defaults for every field not given.

    The defaults are zero/empty; nested messages are built the same way.
    """
    cls = TYPESTORE.types[typename]
    values = {}
    for name, (kind, sub) in _fields(typename):
        if name in fields:
            values[name] = fields[name]
        else:
            values[name] = _default(kind, sub)
    return cls(**values)


def _fields(typename: str):
    return TYPESTORE.fielddefs[typename][1]


_BASE_DEFAULTS = {"bool": False, "string": "", "wstring": "", "float32": 0.0, "float64": 0.0}


def _default(kind, sub):
    # rosbags field descriptors: (Nodetype, detail); 1 BASE, 2 NAME (message),
    # 3 ARRAY (fixed), 4 SEQUENCE.
    import numpy as np

    if kind == 1:
        base = sub[0]
        return _BASE_DEFAULTS.get(base, 0)
    if kind == 2:
        return message(sub)
    if kind == 3:
        (ekind, esub), size = sub
        if ekind == 1 and esub[0] not in ("string", "wstring", "bool"):
            return np.zeros(size, dtype=_NUMPY.get(esub[0], "float64"))
        return [_default(ekind, esub) for _ in range(size)]
    if kind == 4:
        (ekind, esub), _ = sub
        if ekind == 1 and esub[0] not in ("string", "wstring", "bool"):
            return np.zeros(0, dtype=_NUMPY.get(esub[0], "float64"))
        return []
    raise ValueError(f"unknown field kind {kind!r}")


_NUMPY = {
    "float32": "float32",
    "float64": "float64",
    "int8": "int8",
    "uint8": "uint8",
    "int16": "int16",
    "uint16": "uint16",
    "int32": "int32",
    "uint32": "uint32",
    "int64": "int64",
    "uint64": "uint64",
    "byte": "uint8",
    "char": "uint8",
    "octet": "uint8",
}
