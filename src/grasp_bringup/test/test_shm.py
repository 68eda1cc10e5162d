"""Stale Fast DDS shared-memory files: which are removed, which are kept (no DDS needed).

The files are made in a temporary directory with the names Fast DDS uses; a live owner is a
child process holding the lock file's flock (as a Fast DDS participant does), or a mapping
of the file in this process.
"""

from __future__ import annotations

import mmap
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from grasp_bringup.shm import clean_stale, is_fastdds_name, is_locked, main, stale_files

HOLD = (
    "import fcntl, os, sys, time\n"
    "fd = os.open(sys.argv[1], os.O_RDONLY)\n"
    "fcntl.flock(fd, fcntl.LOCK_SH if sys.argv[2] == 'shared' else fcntl.LOCK_EX)\n"
    "print('locked', flush=True)\n"
    "time.sleep(60)\n"
)


def _make(d: Path, *names: str, age_s: float = 10.0) -> None:
    then = time.time() - age_s
    for name in names:
        (d / name).write_bytes(b"\0" * 64)
        os.utime(d / name, (then, then))


def _hold(path: Path, mode: str = "exclusive") -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(path), mode], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "locked"
    return proc


@pytest.fixture
def owners():
    procs: list[subprocess.Popen] = []
    yield procs
    for p in procs:
        p.kill()
        p.wait()


def test_names():
    assert is_fastdds_name("fastrtps_0cf973aa0633b0b1_el")
    assert is_fastdds_name("sem.fastrtps_port7411_mutex")
    assert is_fastdds_name("fast_datasharing_01.0f.aa_el")
    assert not is_fastdds_name("lttng-ust-wait-6") and not is_fastdds_name("sem.other")


def test_only_files_of_dead_owners_are_removed(tmp_path: Path, owners) -> None:
    dead = ("fastrtps_00000000000000aa", "fastrtps_00000000000000aa_el")
    live = ("fastrtps_00000000000000bb", "fastrtps_00000000000000bb_el")
    dead_port = ("fastrtps_port7411", "fastrtps_port7411_el", "sem.fastrtps_port7411_mutex")
    shared_port = ("fastrtps_port7400", "fastrtps_port7400_sl", "sem.fastrtps_port7400_mutex")
    young = ("fastrtps_00000000000000cc", "fastrtps_00000000000000cc_el")
    other = ("lttng-ust-wait-6", "fastrtps_00000000000000dd", "fastrtps_00000000000000dd_el")
    _make(tmp_path, *dead, *live, *dead_port, *shared_port, *other)
    _make(tmp_path, *young, age_s=0.0)  # a participant that is starting
    owners.append(_hold(tmp_path / live[1]))
    owners.append(_hold(tmp_path / shared_port[1], "shared"))
    owners.append(_hold(tmp_path / other[2]))
    assert is_locked(tmp_path / live[1]) and not is_locked(tmp_path / dead[1])
    assert is_locked(tmp_path / "nothing_el") is None
    # min_age 5 s: the "young" files stay young however slowly this test runs
    assert stale_files(tmp_path, min_age_s=5.0) == sorted(dead + dead_port)
    # limited to what a graph created: the others stay
    assert stale_files(tmp_path, min_age_s=5.0, only=[dead[0]]) == sorted(dead)
    assert clean_stale(tmp_path, min_age_s=5.0) == sorted(dead + dead_port)
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted(live + shared_port + young + other)
    assert stale_files(tmp_path, min_age_s=0.0) == sorted(young)  # no lock held on it


def test_young_files_are_judged_once_old_enough_when_waiting(tmp_path: Path, owners) -> None:
    killed = ("fastrtps_00000000000000aa", "fastrtps_00000000000000aa_el")
    starting = ("fastrtps_00000000000000bb", "fastrtps_00000000000000bb_el")
    _make(tmp_path, *killed, *starting, age_s=0.0)
    assert clean_stale(tmp_path, min_age_s=2.0) == []  # too young to be judged
    owners.append(_hold(tmp_path / starting[1]))  # its owner locks it meanwhile
    t0 = time.monotonic()
    assert clean_stale(tmp_path, min_age_s=2.0, wait=True) == sorted(killed)
    assert time.monotonic() - t0 < 2.5
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(starting)


def test_a_port_without_lock_file_is_removed_only_when_nobody_maps_it(tmp_path: Path) -> None:
    _make(tmp_path, "fastrtps_port7000", "sem.fastrtps_port7000_mutex", "fastrtps_port7001")
    with open(tmp_path / "fastrtps_port7001", "r+b") as f, mmap.mmap(f.fileno(), 0):
        assert stale_files(tmp_path, min_age_s=5.0) == [
            "fastrtps_port7000",
            "sem.fastrtps_port7000_mutex",
        ]
    assert stale_files(tmp_path, min_age_s=5.0) == [
        "fastrtps_port7000",
        "fastrtps_port7001",
        "sem.fastrtps_port7000_mutex",
    ]


def test_command_line_dry_run_and_clean(tmp_path: Path, capsys) -> None:
    _make(tmp_path, "fastrtps_00000000000000aa", "fastrtps_00000000000000aa_el")
    assert main(["--dir", str(tmp_path), "--dry-run"]) == 0
    assert capsys.readouterr().out.split() == [
        "fastrtps_00000000000000aa",
        "fastrtps_00000000000000aa_el",
    ]
    assert len(list(tmp_path.iterdir())) == 2
    assert main(["--dir", str(tmp_path)]) == 0
    assert not list(tmp_path.iterdir())
