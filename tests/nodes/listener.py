"""Test node: subscribes to ``chatter`` and logs "heard: <data>" for every message."""

from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from grasp_common.params import ParamSpec, declare
from grasp_common.runtime import node_main


class ListenerNode(Node):
    """Logs what it hears, prefixed with its ``tag`` parameter."""

    PARAMS = (ParamSpec("tag", "heard", "word logged before each message"),)

    def __init__(self, **kwargs) -> None:
        super().__init__("listener", **kwargs)
        self.p = declare(self, self.PARAMS)
        qos = QoSProfile(
            depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
        )
        self.sub = self.create_subscription(String, "chatter", self.on_message, qos)
        self.get_logger().info(f"listening on {self.sub.topic_name}")

    def on_message(self, msg: String) -> None:
        self.get_logger().info(f"{self.p['tag']}: {msg.data}")


main = node_main(ListenerNode)

if __name__ == "__main__":
    main()
