"""Stepping this machine's system clock in tests (needs CAP_SYS_TIME; ROS-free)."""

from __future__ import annotations

import time


def can_step_clock() -> bool:
    """Whether this process may set CLOCK_REALTIME (setting it to itself tells)."""
    try:
        time.clock_settime_ns(time.CLOCK_REALTIME, time.time_ns())
    except PermissionError:
        return False
    return True


def step_clock(step_ns: int) -> None:
    """Step the system clock by ``step_ns`` (positive: forwards)."""
    time.clock_settime_ns(time.CLOCK_REALTIME, time.time_ns() + step_ns)
