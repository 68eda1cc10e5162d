"""Fast DDS loads the project's participant profile: a lone participant announces itself
once a second with it, once every 3 s (Fast DDS' default) without it.

The announcements are counted on a UDP socket bound to the discovery port of participant
3 of the test's domain, one of the localhost peers every participant announces itself to.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import pytest

from grasp_common.dds_profile import PROFILES_ENV

pytestmark = [pytest.mark.graph]

PROBE = """
import time, rclpy
from grasp_common.runtime import init_for_stop_request
stop = init_for_stop_request()
node = rclpy.create_node("profile_probe")
print("up", flush=True)
time.sleep(12.0)
node.destroy_node(); rclpy.shutdown(); stop.restore()
"""
SKIP_S = 3.0  # past the initial announcements (10 x 200 ms with the profile)
COUNT_S = 6.0


def metatraffic_port(domain_id: int, participant_id: int) -> int:
    """The RTPS well-known metatraffic unicast port (d0=7400, dg=250, pg=2, d1=10)."""
    return 7400 + 250 * domain_id + 10 + 2 * participant_id


def announcements_per_s(env: dict[str, str], domain_id: int) -> float:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", metatraffic_port(domain_id, 3)))
    sock.settimeout(0.2)
    proc = subprocess.Popen(
        [sys.executable, "-c", PROBE],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout.readline().strip() == "up"
        start = time.monotonic()
        count = 0
        while time.monotonic() - start < SKIP_S + COUNT_S:
            try:
                data = sock.recv(65536)
            except TimeoutError:
                continue
            if data[:4] == b"RTPS" and time.monotonic() - start >= SKIP_S:
                count += 1
        return count / COUNT_S
    finally:
        sock.close()
        proc.terminate()
        out, _ = proc.communicate(timeout=20)
        assert "XMLPARSER" not in out, out


def test_the_profile_makes_a_participant_announce_itself_every_second(
    ros_env: dict[str, str], domain_id: int
) -> None:
    env = {k: v for k, v in ros_env.items() if k != PROFILES_ENV}
    with_profile = announcements_per_s({**env, "GRASP_FASTDDS_PROFILE": "1"}, domain_id)
    without = announcements_per_s({**env, "GRASP_FASTDDS_PROFILE": "0"}, domain_id)
    print(f"announcements/s: {with_profile:.2f} with the profile, {without:.2f} without")
    assert 0.8 <= with_profile <= 1.5, with_profile  # one per second
    assert 0.15 <= without <= 0.5, without  # one per 3 s


TALKER = """
import time, rclpy
from std_msgs.msg import String
from grasp_common.runtime import init_for_stop_request
stop = init_for_stop_request()
node = rclpy.create_node("profile_talker")
pub = node.create_publisher(String, "profile_probe", 10)
print("up", flush=True)
for _ in range(300):
    pub.publish(String(data="probe"))
    time.sleep(0.05)
node.destroy_node(); rclpy.shutdown(); stop.restore()
"""


def test_a_graph_process_uses_no_shared_memory_and_reaches_a_plain_localhost_peer(
    ros_env: dict[str, str], domain_id: int
) -> None:
    """With LOCALHOST a graph process runs on the UDP-only localhost profile: it maps no
    Fast DDS shared-memory file, and a participant with rmw_fastrtps' own LOCALHOST set-up
    (this test's client: shared memory and UDP) still receives its messages."""
    from rosgraph import RosClient, wait_for
    from std_msgs.msg import String

    env = {k: v for k, v in ros_env.items() if k != PROFILES_ENV}
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    proc = subprocess.Popen(
        [sys.executable, "-c", TALKER],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout.readline().strip() == "up"
        with open(f"/proc/{proc.pid}/maps") as f:
            shm = sorted({line.split()[-1] for line in f if "/dev/shm/fastrtps" in line})
        assert shm == [], shm
        with RosClient(domain_id) as client:
            got = client.subscribe("profile_probe", String, 10)
            assert wait_for(lambda: len(got.messages) >= 3, 10), "no message arrived"
    finally:
        proc.terminate()
        out, _ = proc.communicate(timeout=20)
        assert "XMLPARSER" not in out, out
