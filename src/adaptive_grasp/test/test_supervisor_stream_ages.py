"""The supervisor node judges the force and controller ages at a slip sample by stamps.

In-process (rclpy, no other process): the node's stream callbacks are called directly with
stamped samples, as its subscriptions would call them.

* A backlog: the node was starved for 0.3 s (no callback ran), then gets the slip sample
  taken 10 ms after the newest force sample, ahead of the force samples queued behind it.
  The force is not stale: the grasp goes on (with ages by arrival it would fault, 300 ms).
* A force stream that stops while slip samples go on is stale after ``stale_s`` of data
  time: FAULT naming the force stream.
* A step of the stamps: from one slip sample on, every stamp is 150 ms later (the clock
  the stamps are taken on stepped forwards to the node's, an NTP correction), while the
  force and controller samples go on arriving. Their newest stamps are 150 ms behind the
  slip sample's until their next sample, and neither stream is stale: the grasp goes on.
* The node's process did not run for 150 ms right after it took the newest samples (a
  paused virtual machine): its first timer run after that comes before the samples that
  waited and is held back; the grasp goes on once they come. If none come, the next timer
  run faults the grasp.
"""

from __future__ import annotations

import time
from dataclasses import replace

import pytest
from std_srvs.srv import Trigger

from adaptive_grasp.supervisor_node import GraspSupervisorNode

# A supervisor node in this process, driven without DDS traffic from other processes.
pytestmark = pytest.mark.ros

STEP_NS = 10_000_000  # slip/velocity_slow: 100 Hz
FORCE_N = 1.5  # with no surface motion at the mice: no contact, CLOSING goes on


@pytest.fixture
def node(in_process_node):
    return in_process_node(GraspSupervisorNode, domain_id=231)


def _feed(sup: GraspSupervisorNode, stamp_ns: int, force: bool = True) -> None:
    """One 10 ms step of the streams, stamped ``stamp_ns``: force, controller output, slip."""
    if force:
        sup._on_fsr(stamp_ns, (0.0, 0.0, FORCE_N))
    sup._fd.deliver(stamp_ns, (0.0, 0.0, FORCE_N, 0.0, 0.0, 0.0))
    sup._on_slip(stamp_ns, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0))


def _closing(sup: GraspSupervisorNode, behind_ns: int = 0) -> int:
    """Fresh streams stamped ``behind_ns`` before now, then grasp/start: the grasp is
    CLOSING; the last stamp fed."""
    stamp = time.time_ns() - behind_ns
    for _ in range(5):
        _feed(sup, stamp)
        stamp += STEP_NS
        time.sleep(STEP_NS * 1e-9)
    resp = sup._on_start(Trigger.Request(), Trigger.Response())
    assert resp.success, resp.message
    _feed(sup, stamp)
    assert sup.sup.state.value == "closing", sup.last_event
    return stamp


def test_a_delivered_backlog_is_not_a_stale_force_stream(node: GraspSupervisorNode) -> None:
    stamp = _closing(node)
    time.sleep(0.3)  # the process was starved: nothing ran, samples queued
    arrival_age_s = node._age_s(node._force_ns)
    # the queued slip sample is handled before the force sample taken with it
    node._fd.deliver(stamp + STEP_NS, (0.0, 0.0, FORCE_N, 0.0, 0.0, 0.0))
    node._on_slip(stamp + STEP_NS, (0.0,) * 6)
    node._on_fsr(stamp + STEP_NS, (0.0, 0.0, FORCE_N))
    assert node.sup.state.value == "closing", node.last_event
    assert arrival_age_s > node.sup.config.stale_s  # by arrival it would have been stale


def test_a_force_stream_that_stops_while_slip_goes_on_is_stale(node: GraspSupervisorNode) -> None:
    stamp = _closing(node)
    stale_s = node.sup.config.stale_s
    steps = 0
    while node.sup.state.value == "closing" and steps < 100:
        time.sleep(STEP_NS * 1e-9)  # in real time: the stamps must not run ahead
        stamp += STEP_NS
        steps += 1
        _feed(node, stamp, force=False)
    assert node.sup.state.value == "fault", node.last_event
    assert "force stream stale" in node.last_event, node.last_event
    # within stale_s of data time (plus the step that crossed it)
    assert steps * STEP_NS * 1e-9 <= stale_s + STEP_NS * 1e-9 + 1e-9, steps
    assert steps * STEP_NS * 1e-9 > stale_s - 1e-9, steps


def test_a_step_of_the_stamps_is_not_a_stale_stream(node: GraspSupervisorNode) -> None:
    jump_ns = 150_000_000
    assert jump_ns * 1e-9 > node.sup.config.stale_s  # by stamp alone it would fault
    # The stamps were taken on a clock 150 ms behind the node's, which now catches up.
    stamp = _closing(node, behind_ns=jump_ns)
    time.sleep(STEP_NS * 1e-9)
    stamp += STEP_NS + jump_ns
    node._on_slip(stamp, (0.0,) * 6)  # ahead of the force and controller samples
    assert node.sup.state.value == "closing", node.last_event
    for _ in range(5):  # their samples come again, on the stepped clock
        _feed(node, stamp)
        stamp += STEP_NS
        time.sleep(STEP_NS * 1e-9)
    assert node.sup.state.value == "closing", node.last_event


def _stalled_then_timer(sup: GraspSupervisorNode) -> None:
    """The process did not run for 150 ms after the newest samples; then its timer runs."""
    _closing(sup)
    sup._on_timer()  # it runs every 5 ms
    time.sleep(0.15)
    assert sup.sup.config.stale_s < 0.15
    sup._on_timer()


def test_a_stall_of_its_own_process_is_not_a_stale_stream(node: GraspSupervisorNode) -> None:
    _stalled_then_timer(node)
    assert node.sup.state.value == "closing", node.last_event
    assert node.self_stalls == 1
    _feed(node, time.time_ns())  # the samples that waited
    node._on_timer()
    assert node.sup.state.value == "closing", node.last_event


def test_streams_still_silent_after_its_stall_fault_at_the_next_timer_run(
    node: GraspSupervisorNode,
) -> None:
    _stalled_then_timer(node)
    node._on_timer()
    assert node.sup.state.value == "fault", node.last_event
    assert "stale" in node.last_event, node.last_event


def test_a_gap_in_the_controllers_answers_re_announces_the_state_whatever_stale_s_is(
    node: GraspSupervisorNode,
) -> None:
    """The controller commands 0 after a stall (a slip sample more than its stall_timeout,
    at least 60 ms, after the one before) until it hears grasp/state. A gap of 65 ms in its
    answers gets the state published again, with stale_s at 0.5 s as in the fault tests:
    a gap this node did not answer would leave the grasp closing at 0 mm/s for good."""
    from adaptive_grasp.supervisor_node import REANNOUNCE_GAP_S

    node.sup.config = replace(node.sup.config, stale_s=0.5)
    stamp = _closing(node)
    published: list[str] = []
    node._publish_state = lambda state: published.append(state.value)
    _feed(node, stamp + STEP_NS)  # an answer 10 ms after the last: no gap
    assert published == []
    time.sleep(0.065)
    assert REANNOUNCE_GAP_S < 0.065 - 0.01
    _feed(node, stamp + 2 * STEP_NS + 65_000_000)
    assert published == ["closing"], node.last_event
    assert node.sup.state.value == "closing", node.last_event
