"""Steps of the system clock, seen against the steady clock.

Header stamps and the node clock are the system clock (ROS time without simulated time); an
NTP correction or a virtual machine's clock sync steps it, forwards or back, while the steady
clock (``CLOCK_MONOTONIC``) goes on. Timeouts are therefore measured on the steady clock
(:meth:`grasp_common.runtime.FastClock.steady_ns`), and a node that keeps stamps of its own
making (the simulator's step stamps, on the steady clock plus an offset) asks
:class:`ClockStepWatch` whether the clock stepped, to move the offset with it.
"""

from __future__ import annotations

import time

STEP_THRESHOLD_S = 0.005
"""A change of the system clock against the steady clock by more than this is a step
(slewing by NTP moves it by at most 0.5 ms per second)."""

_READ_WINDOW_NS = 50_000
"""A reading of both clocks counts only if the steady clock moved less than this while the
system clock was read (the thread was not preempted in between)."""


def clock_offset_ns() -> int:
    """Return the system clock minus the steady clock, ns, read without a preemption between.

    Up to four readings; the first is taken when none was free of a preemption.
    """
    offsets = []
    for _ in range(4):
        before = time.monotonic_ns()
        wall = time.time_ns()
        after = time.monotonic_ns()
        offset = wall - (before + after) // 2
        if after - before < _READ_WINDOW_NS:
            return offset
        offsets.append(offset)
    return offsets[0]


class ClockStepWatch:
    """Reports each step of the system clock since the previous :meth:`check`.

    ``steps`` counts them and ``last_step_ns`` is the newest (positive: forwards).
    """

    __slots__ = ("last_step_ns", "offset_ns", "steps", "threshold_ns")

    def __init__(self, threshold_s: float = STEP_THRESHOLD_S) -> None:
        if not threshold_s > 0:
            raise ValueError(f"threshold_s must be > 0, got {threshold_s!r}")
        self.threshold_ns = round(threshold_s * 1e9)
        self.offset_ns = clock_offset_ns()
        self.steps = 0
        self.last_step_ns = 0

    def check(self) -> int:
        """Return how far the system clock stepped since the last call, ns (0: no step)."""
        offset = clock_offset_ns()
        step = offset - self.offset_ns
        if -self.threshold_ns <= step <= self.threshold_ns:
            return 0
        self.offset_ns = offset
        self.steps += 1
        self.last_step_ns = step
        return step
