"""Shared fixtures: private ROS domain IDs, localhost discovery, shared-memory clean-up.

``scripts/run_tests.sh`` exports a random ``ROS_DOMAIN_ID`` per run; the ``domain_id``
fixture hands out that ID and the ones after it (wrapping within 1..101), one per test, so
tests of one run never hear each other and runs on one machine rarely share a domain.
"""

from __future__ import annotations

import itertools
import os
import random
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

TESTS_DIR = Path(__file__).resolve().parent
if str(TESTS_DIR) not in sys.path:  # --import-mode=importlib does not add it
    sys.path.insert(0, str(TESTS_DIR))

import rosgraph  # noqa: E402  (needs the path above)

DOMAIN_MIN, DOMAIN_MAX = 1, 101

# Every participant of the test process itself stays on this host too.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)


def _domain_base() -> int:
    text = os.environ.get("ROS_DOMAIN_ID", "")
    if text.isdigit() and DOMAIN_MIN <= int(text) <= DOMAIN_MAX:
        return int(text)
    return random.randint(DOMAIN_MIN, DOMAIN_MAX)


_BASE = _domain_base()
_COUNTER = itertools.count()


def next_domain_id() -> int:
    """The next unused domain ID of this session (base, base+1, ... wrapping in 1..101)."""
    span = DOMAIN_MAX - DOMAIN_MIN + 1
    return DOMAIN_MIN + (_BASE - DOMAIN_MIN + next(_COUNTER)) % span


@pytest.fixture
def domain_id() -> int:
    """A ROS_DOMAIN_ID no other test of this session uses."""
    return next_domain_id()


@pytest.fixture
def ros_env(domain_id: int) -> dict[str, str]:
    """The child-process environment for this test's private domain."""
    return rosgraph.ros_env(domain_id)


@pytest.fixture(scope="session", autouse=True)
def _fastdds_shm_cleanup() -> Iterator[None]:
    """Remove the Fast DDS shared-memory files the session's dead processes left behind."""
    before = rosgraph.shm_snapshot()
    yield
    rosgraph.cleanup_shm(before)


@pytest.fixture
def other_domain_id(domain_id: int) -> int:
    """A second private ROS_DOMAIN_ID, different from ``domain_id``."""
    return next_domain_id()
