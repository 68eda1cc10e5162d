"""A rogue grasp/state publisher: the supervisor node's own publisher, flipped quickly.

Builds the real :class:`adaptive_grasp.supervisor_node.GraspSupervisorNode` (so the QoS is
the product's), waits for ``--subscribers`` subscribers of ``grasp/state`` besides the
node's own readers, then publishes ``--count`` states cycling through every supervisor
state, one every ``1 / --rate`` s (as fast as it can with ``--rate 0``), prints
``DONE <count>`` and stays up until SIGINT. The sequence it sent is every state in
``State`` order, over and over, after the ``idle`` published at start-up.
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException

from adaptive_grasp.supervisor import State
from adaptive_grasp.supervisor_node import GraspSupervisorNode
from grasp_common import contract


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--count", type=int, default=500)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--subscribers", type=int, default=1)
    parser.add_argument("--timeout", type=float, default=30.0)
    ns = parser.parse_args()
    rclpy.init()
    node = None
    try:
        node = GraspSupervisorNode()
        publisher = node._pub_state.publisher
        deadline = time.monotonic() + ns.timeout
        while publisher.get_subscription_count() < ns.subscribers:
            if time.monotonic() > deadline:
                print(f"NO SUBSCRIBER on {contract.GRASP_STATE.name}", flush=True)
                sys.exit(3)
            time.sleep(0.02)
        time.sleep(0.5)  # matching both ways
        print("READY", flush=True)
        states = list(State)
        period = 1.0 / ns.rate if ns.rate > 0 else 0.0
        next_time = time.monotonic()
        for i in range(ns.count):
            node._publish_state(states[i % len(states)])
            if period:
                next_time += period
                time.sleep(max(0.0, next_time - time.monotonic()))
        print(f"DONE {ns.count}", flush=True)
        while rclpy.ok():
            time.sleep(0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
