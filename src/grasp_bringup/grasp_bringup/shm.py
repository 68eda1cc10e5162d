"""Fast DDS shared-memory files left in /dev/shm by processes that are gone.

Fast DDS' shared-memory transport (on by default in the rmw_fastrtps of the ros-jazzy
wheels, and always with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) keeps in /dev/shm:

* one segment per participant, ``fastrtps_<16 hex digits>``, with its lock file
  ``fastrtps_<...>_el``;
* one file per listening port, ``fastrtps_port<N>``, with a lock file ``..._el`` (one
  listener) or ``..._sl`` (shared by the listeners of a domain's discovery port) and a
  named semaphore ``sem.fastrtps_port<N>_mutex``;
* data-sharing segments ``fast_datasharing_<...>`` (with an ``_el`` lock where used).

Every owner holds an ``flock`` on its lock file while it lives; the kernel drops it when
the process ends, however it ends. A process that exits cleanly removes its files; one
that is SIGKILLed or crashes leaves them, and they pile up.

:func:`stale_files` finds the files whose owner is gone, with the test Fast DDS' own
``fastdds shm clean`` makes: a lock file nobody holds (``flock(LOCK_EX | LOCK_NB)``
succeeds) marks its file, lock and semaphore stale. A Fast DDS file left without any lock
file (a port whose listeners are gone, an orphan semaphore) is stale when no live process
has it mapped (``/proc/*/maps``, of the processes whose maps can be read). Files younger
than ``min_age_s`` (by their last write) are never touched, not even tested: a participant
that is starting creates its files just before it locks them (``clean_stale(wait=True)``
waits until they are old enough). Testing a lock takes it for an instant, as
Fast DDS' own tool does: a process opening that very port in the same microseconds could
fail to lock it, so the graph runner only tests the files its graph created.

:func:`clean_stale` removes them; ``python -m grasp_bringup.shm [--dry-run]`` does the
same from a shell. The graph runner calls it when a process of its graph died by a signal
or with an error.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import os
import sys
import time
from collections.abc import Iterable
from pathlib import Path

SHM_DIR = Path("/dev/shm")
PREFIXES = ("fastrtps_", "fast_datasharing_")
LOCK_SUFFIXES = ("_el", "_sl")
SEM_PREFIX = "sem."
SEM_SUFFIX = "_mutex"
MIN_AGE_S = 0.5


def is_fastdds_name(name: str) -> bool:
    """Whether ``name`` is a Fast DDS file of /dev/shm (segment, port, lock or semaphore)."""
    if name.startswith(SEM_PREFIX):
        name = name[len(SEM_PREFIX) :]
    return name.startswith(PREFIXES)


def fastdds_files(shm_dir: Path = SHM_DIR) -> set[str]:
    """Names of the Fast DDS files in ``shm_dir`` now."""
    try:
        return {n for n in os.listdir(shm_dir) if is_fastdds_name(n)}
    except FileNotFoundError:
        return set()


def is_locked(path: Path) -> bool | None:
    """Whether a live process holds the lock file ``path`` (None: the file is gone).

    A file that cannot be opened for another reason counts as locked (kept).
    """
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return None
    except OSError:
        return True
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    finally:
        os.close(fd)


def _base(name: str) -> str:
    """Return the segment or port a lock file or semaphore belongs to."""
    if name.startswith(SEM_PREFIX) and name.endswith(SEM_SUFFIX):
        return name[len(SEM_PREFIX) : -len(SEM_SUFFIX)]
    if name.endswith(LOCK_SUFFIXES):
        return name[:-3]
    return name


def _family(base: str, names: set[str]) -> set[str]:
    """Return the files of one segment or port that exist among ``names``."""
    return {
        n
        for n in (base, f"{base}_el", f"{base}_sl", f"{SEM_PREFIX}{base}{SEM_SUFFIX}")
        if n in names
    }


def mapped_names(shm_dir: Path = SHM_DIR) -> set[str]:
    """Return names of ``shm_dir`` files some live process maps.

    Processes whose maps cannot be read, such as init in a container, are skipped.
    """
    mapped: set[str] = set()
    prefix = f"{shm_dir}/"
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/maps") as f:
                for line in f:
                    at = line.find(prefix)
                    if at >= 0:
                        mapped.add(line[at + len(prefix) :].strip().removesuffix(" (deleted)"))
        except OSError:  # the process ended meanwhile, or its maps are not ours to read
            continue
    return mapped


def _age_s(path: Path, now: float) -> float | None:
    """Return seconds since ``path`` was last written (a lock file: since it was made).

    None when it is gone.
    """
    try:
        return now - path.stat().st_mtime
    except FileNotFoundError:
        return None


def stale_files(
    shm_dir: Path = SHM_DIR, min_age_s: float = MIN_AGE_S, only: Iterable[str] | None = None
) -> list[str]:
    """Fast DDS files of ``shm_dir`` whose owners are gone (see the module docstring).

    ``only`` limits the answer to segments and ports with a file among these names (e.g.
    those created since a snapshot). Files younger than ``min_age_s`` are kept.
    """
    return sorted(_scan(shm_dir, min_age_s, only)[0])


def _scan(shm_dir: Path, min_age_s: float, only: Iterable[str] | None) -> tuple[set[str], float]:
    """Return the stale files, and how long until the youngest file kept can be judged.

    The wait is until the youngest file kept for its age is old enough to be judged (0: none).
    """
    names = fastdds_files(shm_dir)
    wanted = None if only is None else {_base(n) for n in only}
    now = time.time()
    stale: set[str] = set()
    held: set[str] = set()
    wait_s = 0.0
    for lock in sorted(
        n for n in names if n.endswith(LOCK_SUFFIXES) and not n.startswith(SEM_PREFIX)
    ):
        base = _base(lock)
        if wanted is not None and base not in wanted:
            continue
        age = _age_s(shm_dir / lock, now)
        if age is None:
            continue
        if age < min_age_s:  # not tested: its owner may be about to lock it
            held.add(base)
            wait_s = max(wait_s, min(min_age_s - age, min_age_s))
            continue
        locked = is_locked(shm_dir / lock)
        if locked is False:
            stale |= _family(base, names)
        elif locked:
            held.add(base)
    for base in held:  # one live lock (_el or _sl) keeps the whole family
        stale -= _family(base, names)
    lockless = sorted(
        n
        for n in names - stale
        if _base(n) not in held
        and not n.endswith(LOCK_SUFFIXES)
        and (wanted is None or _base(n) in wanted)
        and not ({f"{_base(n)}_el", f"{_base(n)}_sl"} & names)
    )
    old = []
    for name in lockless:
        age = _age_s(shm_dir / name, now)
        if age is None:
            continue
        if age >= min_age_s:
            old.append(name)
        else:
            wait_s = max(wait_s, min(min_age_s - age, min_age_s))
    if old:
        mapped = mapped_names(shm_dir)
        for name in old:
            family = _family(_base(name), names)
            if not family & mapped:
                stale |= family
    return stale, wait_s


def clean_stale(
    shm_dir: Path = SHM_DIR,
    min_age_s: float = MIN_AGE_S,
    only: Iterable[str] | None = None,
    wait: bool = False,
) -> list[str]:
    """Remove the files :func:`stale_files` finds; the names removed.

    With ``wait``, files kept only for their age are waited for (at most ``min_age_s``)
    and judged then: right after a process was killed, its files are all found.
    """
    stale, wait_s = _scan(shm_dir, min_age_s, only)
    if wait and wait_s > 0.0:
        time.sleep(wait_s + 0.01)
        stale, _ = _scan(shm_dir, min_age_s, only)
    removed = []
    for name in sorted(stale):
        with contextlib.suppress(FileNotFoundError, PermissionError):
            (shm_dir / name).unlink()
            removed.append(name)
    return removed


def main(argv: list[str] | None = None) -> int:
    """``python -m grasp_bringup.shm``: remove (or list) stale Fast DDS files."""
    parser = argparse.ArgumentParser(
        prog="python -m grasp_bringup.shm",
        description="Remove the Fast DDS shared-memory files in /dev/shm whose owner process "
        "is gone (left by SIGKILLed or crashed ROS 2 processes).",
    )
    parser.add_argument("--dry-run", action="store_true", help="list them, remove nothing")
    parser.add_argument("--dir", type=Path, default=SHM_DIR, help="default: %(default)s")
    parser.add_argument(
        "--min-age",
        type=float,
        default=MIN_AGE_S,
        metavar="S",
        help="leave files younger than this (default %(default)s s)",
    )
    args = parser.parse_args(argv)
    if args.dry_run:
        names = stale_files(args.dir, args.min_age)
    else:
        names = clean_stale(args.dir, args.min_age)
    for name in names:
        print(name)
    sys.stdout.flush()
    verb = "stale" if args.dry_run else "removed"
    print(f"{len(names)} Fast DDS file(s) {verb}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
