"""Two real processes over DDS on a private domain with localhost discovery.

The talker (tests/nodes/talker.py) starts publishing only once a subscription has matched
and keeps every sample in a reliable history deeper than the run, so a reliable
subscriber must see the whole sequence, complete and in order; a subscriber on another
domain must see nothing.
"""

from __future__ import annotations

import re
import signal
import sys
from pathlib import Path

import pytest
from rosgraph import (
    SHM_DIR,
    RosClient,
    cleanup_shm,
    is_locked,
    running,
    shm_snapshot,
    start_process,
    wait_for,
)
from std_msgs.msg import String

pytestmark = [pytest.mark.graph, pytest.mark.timeout(90)]

TALKER = Path(__file__).parent / "nodes" / "talker.py"
LISTENER = Path(__file__).parent / "nodes" / "listener.py"
N = 200  # messages per run: 1 s at 200 Hz, enough to expose loss or reordering


def talker_cmd(count: int, rate_hz: float = 200.0, **params: object) -> list[str]:
    args = [
        sys.executable,
        str(TALKER),
        "--ros-args",
        "-p",
        f"count:={count}",
        "-p",
        f"rate_hz:={rate_hz}",
        "-p",
        "message:=seq",
        "-p",
        "wait_for_subscribers:=1",
        "-p",
        f"depth:={max(count, 1)}",
    ]
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    return args


def test_reliable_sequence_reaches_in_test_subscriber_complete_and_in_order(
    ros_env: dict[str, str], domain_id: int
) -> None:
    with RosClient(domain_id) as client:
        received = client.subscribe("chatter", String)
        with running(start_process(talker_cmd(N), ros_env, name="talker")) as (talker,):
            complete = received.wait_for_count(N, timeout=30.0)
            data = [m.data for m in received.messages]
            assert complete, f"got {len(data)}/{N} messages; talker said:\n{talker.text()}"
    assert data == [f"seq {i}" for i in range(N)]


def test_reliable_sequence_between_two_processes(ros_env: dict[str, str]) -> None:
    listener = start_process([sys.executable, str(LISTENER)], ros_env, name="listener")
    talker = start_process(talker_cmd(N), ros_env, name="talker")
    heard_re = re.compile(r"heard: (seq \d+)$")
    with running(talker, listener):
        assert wait_for(lambda: listener.output.find(f"heard: seq {N - 1}"), timeout=30.0), (
            f"listener output:\n{listener.text()}\ntalker output:\n{talker.text()}"
        )
        heard = [m.group(1) for line in listener.output.lines() if (m := heard_re.search(line))]
    assert heard == [f"seq {i}" for i in range(N)]


def test_subscriber_on_another_domain_receives_nothing(
    ros_env: dict[str, str], domain_id: int, other_domain_id: int
) -> None:
    assert other_domain_id != domain_id
    with (
        RosClient(domain_id, "same_domain") as same,
        RosClient(other_domain_id, "other_domain") as other,
    ):
        heard_same = same.subscribe("chatter", String)
        heard_other = other.subscribe("chatter", String)
        # endless talker at 100 Hz; it waits for the same-domain subscriber
        with running(start_process(talker_cmd(0, rate_hz=100.0), ros_env, name="talker")):
            # the control: the same domain hears 50 messages (0.5 s of traffic) ...
            assert heard_same.wait_for_count(50, timeout=30.0)
            # ... and during all that time the other domain heard and discovered nothing
            assert len(heard_other) == 0
            assert other.publishers("/chatter") == 0
            assert same.publishers("/chatter") == 1


def test_shm_files_of_a_sigkilled_node_are_cleaned_up(ros_env: dict[str, str]) -> None:
    """With Fast DDS' own transports (the project's profiles use no shared memory; a user's
    configuration may): a killed participant's files are left and the harness removes them."""
    before = shm_snapshot()
    talker = start_process(talker_cmd(0), {**ros_env, "GRASP_FASTDDS_PROFILE": "0"}, name="talker")
    with running(talker):
        assert talker.wait_for_output("params:", timeout=30.0), talker.text()
        segment = re.compile(r"^fastrtps_[0-9a-z]{16}$")
        assert wait_for(lambda: any(segment.match(n) for n in shm_snapshot() - before), 10.0)
        talker.send_signal(signal.SIGKILL)
        assert talker.wait(10.0) == -signal.SIGKILL
        killed = {
            n
            for n in shm_snapshot() - before
            if segment.match(n) and not is_locked(SHM_DIR / f"{n}_el")
        }
        # the killed participant's segment and its lock file were left behind ...
        assert killed and all((SHM_DIR / f"{n}_el").exists() for n in killed), killed
    # ... and are gone once the process is stopped (Proc.stop cleans after a signal)
    assert not any((SHM_DIR / n).exists() or (SHM_DIR / f"{n}_el").exists() for n in killed), killed
    cleanup_shm(before)
    # whatever new Fast DDS file is still there belongs to a live process (locked)
    leftovers = [n for n in shm_snapshot() - before if n.endswith(("_el", "_sl"))]
    assert all(is_locked(SHM_DIR / n) for n in leftovers), leftovers
