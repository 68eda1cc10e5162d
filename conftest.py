"""Test tiers for every test of the repository (src/*/test and tests/): see tests/tiers.py.

A test with neither the ``ros`` nor the ``graph`` marker is marked ``unit``; every test is
then checked against its tier, and one whose code does not fit it fails with the reason.

Before each ``ros`` or ``graph`` test the test process's heap is frozen out of the garbage
collector (``gc.freeze``): by the graph tests a full collection of the suite's heap took up
to 270 ms (measured with ``gc.callbacks``), a stall of the in-test subscribers that stamp
arrivals and of the clients that answer within a deadline.
"""

from __future__ import annotations

import gc
import sys
from pathlib import Path

import pytest

TESTS_DIR = Path(__file__).resolve().parent / "tests"
if str(TESTS_DIR) not in sys.path:  # --import-mode=importlib does not add it
    sys.path.insert(0, str(TESTS_DIR))

import tiers  # noqa: E402  (needs the path above)

_MISMARKED = pytest.StashKey[str]()


@pytest.hookimpl(tryfirst=True)  # before -m deselects by marker
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        marked = {m.name for m in item.iter_markers() if m.name in tiers.TIERS}
        if not marked & {"ros", "graph"}:
            item.add_marker(pytest.mark.unit)
            marked.add("unit")
        function = getattr(item, "function", None)
        if function is None or item.path.suffix != ".py":
            continue
        qualname = getattr(item, "originalname", None) or item.name
        if getattr(item, "cls", None) is not None:
            qualname = f"{item.cls.__qualname__}.{qualname}"
        problem = tiers.check(item.path, qualname, marked)
        if problem is not None:
            item.stash[_MISMARKED] = problem


@pytest.hookimpl(tryfirst=True)  # before any fixture is set up
def pytest_runtest_setup(item: pytest.Item) -> None:
    problem = item.stash.get(_MISMARKED, None)
    if problem is not None:
        pytest.fail(f"{item.nodeid} {problem} (test tiers: tests/tiers.py)", pytrace=False)
    if item.get_closest_marker("ros") or item.get_closest_marker("graph"):
        gc.collect()
        gc.freeze()  # later collections skip everything allocated so far
