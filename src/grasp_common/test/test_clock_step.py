"""ClockStepWatch: steps of the system clock against the steady clock.

The step tests step this machine's system clock (CLOCK_REALTIME) by 50 ms and back, which
needs CAP_SYS_TIME (root); without it they are skipped, saying so.
"""

from __future__ import annotations

import time

import pytest

from grasp_common.clock_step import ClockStepWatch, clock_offset_ns


def can_step_clock() -> bool:
    """Whether this process may set CLOCK_REALTIME (a package test: no repository helper)."""
    try:
        time.clock_settime_ns(time.CLOCK_REALTIME, time.time_ns())
    except PermissionError:
        return False
    return True


def step_clock(step_ns: int) -> None:
    time.clock_settime_ns(time.CLOCK_REALTIME, time.time_ns() + step_ns)


needs_clock = pytest.mark.skipif(
    not can_step_clock(), reason="stepping the system clock needs CAP_SYS_TIME"
)


def test_no_step_reads_as_none() -> None:
    watch = ClockStepWatch()
    for _ in range(2000):
        assert watch.check() == 0
    assert watch.steps == 0


def test_the_offset_reads_the_same_twice() -> None:
    assert abs(clock_offset_ns() - clock_offset_ns()) < 1_000_000


def test_threshold_must_be_positive() -> None:
    with pytest.raises(ValueError, match="threshold_s"):
        ClockStepWatch(threshold_s=0.0)


@needs_clock
@pytest.mark.parametrize("step_ms", [50, -50])
def test_a_step_is_reported_once_with_its_size(step_ms: int) -> None:
    watch = ClockStepWatch()
    step_clock(step_ms * 1_000_000)
    try:
        seen = watch.check()
        again = watch.check()
    finally:
        step_clock(-step_ms * 1_000_000)
    assert abs(seen - step_ms * 1_000_000) < 2_000_000, seen
    assert again == 0
    assert watch.steps == 1 and watch.last_step_ns == seen
    assert abs(watch.check() + seen) < 2_000_000  # the step back
