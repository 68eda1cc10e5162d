"""``grasp_graph GRAPH --record DIR``: the graph run recorded to a rosbag2 MCAP bag.

The runs use tests/graphs/chatter.yaml (a 20 Hz talker and a listener on
``/remapped/chatter``). The recorder starts before the nodes and is stopped after them, so
the bag holds every message up to the last one the listener heard; the bag opens with the
project's reader and with the independent ``mcap`` + ``mcap_ros2`` reader.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from grasp_bag.reader import open_bag

pytestmark = [pytest.mark.graph]

REPO = Path(__file__).resolve().parents[1]
CHATTER = REPO / "tests" / "graphs" / "chatter.yaml"
RUNNER = [sys.executable, "-m", "grasp_bringup.graph_runner"]
TOPIC = "/remapped/chatter"
TALKER_HZ = 20.0  # rate_hz of the talker in chatter.yaml
DURATION_S = 3.0
HEARD = re.compile(r"^\[listener\] .*heard: \S+ (\d+)$", re.M)


def run_cli(
    *args: str, env: dict[str, str] | None = None, timeout: float = 60.0
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*RUNNER, *args], capture_output=True, text=True, timeout=timeout, cwd=REPO, env=env
    )


def sequence(texts: list[str]) -> list[int]:
    """The sequence numbers of the talker's "<message> <n>" messages."""
    return [int(t.rsplit(" ", 1)[1]) for t in texts]


def test_dry_run_puts_the_recorder_first_in_the_graph_namespace(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    out = run_cli(
        str(CHATTER), "--record", str(bag), "--record-zstd", "--namespace", "robot1", "--dry-run"
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "# recorder (not required)"
    cmd = lines[1]
    assert re.search(
        r"grasp_bag record -o \S+/bag --all --compression zstd "
        r"--ros-args -r __ns:=/robot1$",
        cmd,
    ), cmd
    assert [line for line in lines if line.startswith("#")] == [
        "# recorder (not required)",
        "# talker",
        "# listener",
    ]
    assert not bag.exists()  # a dry run creates nothing


@pytest.mark.parametrize(
    "args, message",
    [
        (["--record-zstd"], "--record-zstd needs --record DIR"),
        (["--record", "{existing}"], "exists and is not an empty directory"),
    ],
)
def test_bad_record_options_give_exit_2(tmp_path: Path, args: list[str], message: str) -> None:
    existing = tmp_path / "full"
    existing.mkdir()
    (existing / "keep.txt").write_text("not a bag")
    args = [a.format(existing=existing) for a in args]
    out = run_cli(str(CHATTER), *args, "--dry-run")
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr + out.stdout
    assert (existing / "keep.txt").read_text() == "not a bag"


@pytest.mark.slow
@pytest.mark.timeout(90)
def test_record_a_run_for_its_duration(tmp_path: Path, ros_env: dict[str, str]) -> None:
    bag = tmp_path / "chatter_bag"
    out = run_cli(
        str(CHATTER),
        "--record",
        str(bag),
        "--record-zstd",
        "--namespace",
        "robot1",
        "--duration",
        str(DURATION_S),
        env=ros_env,
    )
    text = out.stdout
    assert out.returncode == 0, text[-3000:] + out.stderr
    # the recorder was started first and stopped last, cleanly (SIGINT -> bag closed)
    table = re.findall(r"^\s+(recorder|talker|listener)\s+\d+\s", text, re.M)
    assert table == ["recorder", "talker", "listener"], text[:2000]
    assert re.search(r"\[recorder\] grasp_bag record: wrote \d+ messages .*; 0 dropped", text)
    assert "stopped (recorder code 0, talker code 0, listener code 0)" in text
    heard = [int(n) for n in HEARD.findall(text)]
    assert heard, "the listener heard nothing"

    # the project's reader
    reader = open_bag(bag)
    assert reader.topics()[TOPIC] == "std_msgs/msg/String"
    assert reader.compression == "zstd"
    ours = sequence([m.data for _, _, m in reader.messages([TOPIC])])
    # A plausible count: at most the talker's output over the run (+1 for the edge), at
    # least 1.5 s of it. The recorder finds this non-contract topic by its 0.25 s discovery
    # poll, the nodes need ~1 s to start, and a lost first discovery exchange is repaired
    # by the next announcement (1 s with the project's Fast DDS profile, 3 s without), so
    # up to ~1.5 s of the 3 s may be missing.
    assert 1.5 * TALKER_HZ <= len(ours) <= DURATION_S * TALKER_HZ + 1, len(ours)
    assert ours == list(range(ours[0], ours[0] + len(ours))), "gaps in the recording"
    # stopped last: the bag holds everything up to the last message the listener heard
    assert ours[-1] >= heard[-1], (ours[-1], heard[-1])
    # the recorder ran in the graph's namespace (its own /diagnostics are in the bag)
    names = {s.name for _, _, m in reader.messages(["/diagnostics"]) for s in m.status}
    assert "robot1/grasp_bag_recorder" in names, names

    # an independent MCAP reader agrees, message for message
    files = sorted(bag.glob("*.mcap"))
    assert len(files) == 1
    with files[0].open("rb") as f:
        decoded = [
            (c.topic, s.name, m.data)
            for s, c, _, m in make_reader(
                f, decoder_factories=[DecoderFactory()]
            ).iter_decoded_messages(topics=[TOPIC])
        ]
    assert {(t, n) for t, n, _ in decoded} == {(TOPIC, "std_msgs/msg/String")}
    assert sequence([d for _, _, d in decoded]) == ours
