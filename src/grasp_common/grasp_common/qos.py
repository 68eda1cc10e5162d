"""QoS profiles of the contract, with per-topic overrides.

Reliable writers of the streams (read best effort by the graph), reliable commands, latched state,
deep queues for services; per-topic overrides.

Every publisher of the graph is reliable, so a reader with rclpy's default profile
(``QoSProfile(depth=10)``: reliable, volatile) receives every topic; a reliable writer
serves best-effort readers too. The graph's own readers of the streams stay best effort
(:func:`reader_for`): a 1 kHz control loop has no use for a sample repaired late, a
best-effort reader costs its writer no acknowledgements or heartbeats, and a best-effort
publisher of another stack (a driver, a test injecting samples) still reaches them.

Each publisher and subscription of the graph declares rclpy's QoS override parameters
(:data:`OVERRIDABLE`, :func:`overriding`): ``qos_overrides./<topic>.publisher.<policy>``
and ``qos_overrides./<topic>.subscription.<policy>``, read-only, set at start-up with
``-p`` or a params file.
"""

from __future__ import annotations

import copy as _copy

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSPolicyKind,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.qos_overriding_options import QoSOverridingOptions

SENSOR_DATA = qos_profile_sensor_data
"""rclpy's sensor-data profile (best effort, volatile, keep last 5): how the graph's own
nodes read the streams (:func:`reader_for`)."""
STREAM = QoSProfile(
    depth=5,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
"""What the writer of a stream offers: reliable, volatile, keep last 5 (the depth of
:data:`SENSOR_DATA`). Reliable so a default (reliable) reader matches; keep-last, so a slow
reliable reader never blocks the writer: the oldest unacknowledged sample is replaced."""
RELIABLE = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST
)
TRANSIENT_LOCAL = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)

STATE_HISTORY = 1000
STATE_PUBLISHER = QoSProfile(
    depth=STATE_HISTORY,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
"""The writer of latched state (``grasp/state``): it keeps the last :data:`STATE_HISTORY`
states, so a reader that fell behind (a recorder starved of CPU, whose shared-memory queue
overflowed) gets the ones it missed re-sent; with a history of 1 a newer state replaced an
undelivered one and the transition was lost for good. A reader keeps what its own depth
says: one of depth 1 (:data:`TRANSIENT_LOCAL`) joining late gets the current state, last;
its executor may take one of the states before it first, while the history is still on
the way."""

BY_NAME = {"stream": STREAM, "reliable": RELIABLE, "transient_local": TRANSIENT_LOCAL}
"""The contract's profiles by the name a :class:`grasp_common.contract.Topic` gives."""

READER_BY_NAME = {"stream": SENSOR_DATA, "reliable": RELIABLE, "transient_local": TRANSIENT_LOCAL}
"""The profile the graph's own readers (and the recorder) use for each contract profile."""


def for_topic(topic) -> QoSProfile:
    """Return the QoS profile the publisher of a :class:`grasp_common.contract.Topic` offers.

    That is the named profile, with the topic's own KEEP_LAST depth where the contract gives one
    (``grasp/event``: a latched history of :data:`grasp_common.contract.EVENT_HISTORY`, so a late
    joiner asking for that depth gets the last transitions, not only the newest).
    """
    profile = BY_NAME[topic.qos]
    return profile if topic.depth is None else deep(profile, topic.depth)


def reader_for(topic) -> QoSProfile:
    """Return the QoS profile the graph's own nodes read a contract topic with.

    Best effort (:data:`SENSOR_DATA`) for the streams, the offered profile otherwise.
    """
    profile = READER_BY_NAME[topic.qos]
    return profile if topic.depth is None else deep(profile, topic.depth)


OVERRIDABLE = (
    QoSPolicyKind.HISTORY,
    QoSPolicyKind.DEPTH,
    QoSPolicyKind.RELIABILITY,
    QoSPolicyKind.DURABILITY,
)
"""The policies every publisher and subscription of the graph lets parameters override
(rclpy's defaults, history, depth and reliability, and durability)."""


def overriding(entity_id: str | None = None) -> QoSOverridingOptions:
    """Return the rclpy QoS overriding options for :data:`OVERRIDABLE`.

    The entity declares the read-only parameters
    ``qos_overrides./<topic>.<publisher|subscription>[_<entity_id>].<policy>`` whose start-up values
    replace the profile's.
    """
    return QoSOverridingOptions(OVERRIDABLE, entity_id=entity_id)


def copy(profile: QoSProfile) -> QoSProfile:
    """Return a copy of ``profile``, to hand to rclpy.

    rclpy applies QoS overrides to the profile it is given, in place, so a shared profile (a module
    constant) must not be handed to it.
    """
    return _copy.copy(profile)


BURST_DEPTH = 100
"""Reader depth of the graph's own subscriptions to its 1 kHz hops: a burst of samples (a
simulator catching up, a process scheduled late) is queued rather than dropped, up to
0.1 s of it. Depth is the reader's own setting: the contract QoS is unchanged."""


def deep(profile: QoSProfile, depth: int = BURST_DEPTH) -> QoSProfile:
    """``profile`` with a KEEP_LAST history of ``depth``."""
    return QoSProfile(
        depth=depth,
        history=HistoryPolicy.KEEP_LAST,
        reliability=profile.reliability,
        durability=profile.durability,
    )


SERVICE_DEPTH = 1000
SERVICE = QoSProfile(
    depth=SERVICE_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
"""The graph's services (``grasp/start``, ``grasp/release``, ``sim/lift``, ``sim/reset``):
the request reader queues, and the response writer keeps until delivered, up to
:data:`SERVICE_DEPTH` calls. rclpy's default of 10 drops the rest of a burst: of 50
concurrent ``grasp/start`` calls 40 were never answered."""


def create_publisher(
    node, msg_type: type, topic: str, profile: QoSProfile, overrides: bool = True, **kwargs
):
    """Call ``node.create_publisher`` with a copy of ``profile`` and the QoS override parameters.

    The override parameters of :func:`overriding` are declared unless ``overrides`` is False.
    """
    return node.create_publisher(
        msg_type,
        topic,
        copy(profile),
        qos_overriding_options=overriding() if overrides else None,
        **kwargs,
    )


def create_subscription(
    node,
    msg_type: type,
    topic: str,
    callback,
    profile: QoSProfile,
    overrides: bool = True,
    **kwargs,
):
    """Call ``node.create_subscription`` with a copy of ``profile`` and the QoS override parameters.

    The override parameters of :func:`overriding` are declared unless ``overrides`` is False.
    """
    return node.create_subscription(
        msg_type,
        topic,
        callback,
        copy(profile),
        qos_overriding_options=overriding() if overrides else None,
        **kwargs,
    )


def compatible(offered: QoSProfile, requested: QoSProfile) -> bool:
    """Whether a writer offering ``offered`` matches a reader requesting ``requested``."""
    from rclpy.qos import QoSCompatibility, qos_check_compatible

    return qos_check_compatible(offered, requested)[0] != QoSCompatibility.ERROR
