"""QoS profiles of the contract: sensor data for streams, reliable for commands, latched state."""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

SENSOR_DATA = qos_profile_sensor_data
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST)
TRANSIENT_LOCAL = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             history=HistoryPolicy.KEEP_LAST)

BY_NAME = {"sensor_data": SENSOR_DATA, "reliable": RELIABLE, "transient_local": TRANSIENT_LOCAL}


def for_topic(topic) -> QoSProfile:
    """The QoS profile of a :class:`grasp_common.contract.Topic`."""
    return BY_NAME[topic.qos]
