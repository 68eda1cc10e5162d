"""The offline node run once in a subprocess; a test subscriber gets the latched summary."""

from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402

pytestmark = pytest.mark.graph

ENV = {**os.environ, "ROS_DOMAIN_ID": "97", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
NODE = [sys.executable, "-c", "import sys; from hf_analysis.node import main; sys.exit(main())"]


@pytest.fixture
def ros_context(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", "97")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


def _wait_for_line(proc: subprocess.Popen, text: str, timeout: float) -> bool:
    """Read the process' stderr until a line containing ``text`` or the timeout."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([proc.stderr], [], [], 0.2)
        if ready:
            line = proc.stderr.readline()
            if text in line:
                return True
            if not line and proc.poll() is not None:
                return False
    return False


def test_node_publishes_transient_local_summary_and_exits_0(ros_context, tmp_path):
    proc = subprocess.Popen(
        [*NODE, "--ros-args", "-p", f"output_dir:={tmp_path}", "-p", "linger_s:=30.0"],
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    node = None
    executor = None
    try:
        # subscribe only after the node has published: a late subscriber
        assert _wait_for_line(proc, "PCA keeps", 60), "node did not report its analysis"
        node = rclpy.create_node("hf_summary_listener", context=ros_context)
        received: list[str] = []
        qos = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        node.create_subscription(
            String, "hf_analysis/summary", lambda m: received.append(m.data), qos
        )
        executor = rclpy.executors.SingleThreadedExecutor(context=ros_context)
        executor.add_node(node)
        deadline = time.monotonic() + 30
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert received, "no summary received"
        assert proc.wait(timeout=30) == 0
    finally:
        _stop(proc)
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
    digest = json.loads(received[0])
    assert digest["rows_used"] == 93 and digest["n_components"] == 6
    assert digest["groups"][0] == ["SpO", "SpV", "VP"]
    assert (tmp_path / "results.json").exists() and (tmp_path / "report.md").exists()


def test_node_bad_input_exits_nonzero(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("RT,SpO\n1,2\n")
    proc = subprocess.Popen(
        [*NODE, "--ros-args", "-p", f"input_csv:={bad}", "-p", "linger_s:=0.0"],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        _stop(proc)
    assert proc.returncode == 2
    assert "missing column" in err and "Traceback" not in err
