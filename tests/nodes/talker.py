"""Test node: publishes ``std_msgs/String`` "<message> <seq>" on ``chatter``.

Run as ``python tests/nodes/talker.py --ros-args -p count:=10``. With ``wait_for_subscribers``
it starts publishing only once that many subscriptions have matched, so a reliable
subscriber sees the whole sequence from 0. After ``count`` messages it stops publishing,
and exits with ``exit_code`` unless that is -1.
"""

from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from grasp_common.params import ParamSpec, declare
from grasp_common.runtime import node_main


class TalkerNode(Node):
    """Publishes a numbered greeting at ``rate_hz``."""

    PARAMS = (
        ParamSpec("message", "hello", "text before the sequence number"),
        ParamSpec("rate_hz", 20.0, "publish rate", min=0.1, max=1000.0, unit="Hz"),
        ParamSpec("count", 0, "messages to publish (0 = no limit)", min=0),
        ParamSpec(
            "exit_code", -1, "exit code after `count` messages (-1 = keep running)", min=-1, max=255
        ),
        ParamSpec("wait_for_subscribers", 0, "matched subscriptions to wait for", min=0),
        ParamSpec("reliable", True, "reliable (else best-effort) QoS"),
        ParamSpec("depth", 100, "history depth", min=1, max=100000),
    )

    def __init__(self, **kwargs) -> None:
        super().__init__("talker", **kwargs)
        self.p = declare(self, self.PARAMS)
        qos = QoSProfile(
            depth=self.p["depth"],
            history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE
            if self.p["reliable"]
            else ReliabilityPolicy.BEST_EFFORT,
        )
        self.pub = self.create_publisher(String, "chatter", qos)
        self.seq = 0
        self.get_logger().info(
            f"params: message={self.p['message']!r} rate_hz={self.p['rate_hz']} "
            f"count={self.p['count']} topic={self.pub.topic_name}"
        )
        self.timer = self.create_timer(1.0 / self.p["rate_hz"], self.tick)

    def tick(self) -> None:
        if self.pub.get_subscription_count() < self.p["wait_for_subscribers"]:
            return
        if self.p["count"] and self.seq >= self.p["count"]:
            if self.p["exit_code"] >= 0:
                self.get_logger().info(f"done; exiting with code {self.p['exit_code']}")
                raise SystemExit(self.p["exit_code"])
            return
        self.pub.publish(String(data=f"{self.p['message']} {self.seq}"))
        self.seq += 1


main = node_main(TalkerNode)

if __name__ == "__main__":
    main()
