"""The controller after a stall (in-process, its callbacks called directly): the first slip
sample after a silence longer than ``stall_timeout`` gives command 0 until ``grasp/state``
comes again; in between the fingers hold still whatever the mode."""

from __future__ import annotations

import time

import pytest

from adaptive_grasp.controller_node import GraspControllerNode

pytestmark = pytest.mark.ros

SLIP = (0.0, 0.004, 0.0, 0.0, 0.0, 0.0)  # 4 mm/s of slip: the regrasp closes


@pytest.fixture
def ctrl(in_process_node):
    return in_process_node(GraspControllerNode, domain_id=230)


def _sample(node: GraspControllerNode, age_s: float = 0.0) -> None:
    now = time.time_ns()
    node._on_fsr(now, (0.0, 0.0, 2.0))
    node._on_slip(now - int(age_s * 1e9), SLIP)


def test_a_silence_holds_the_fingers_until_the_state_comes_again(ctrl) -> None:
    ctrl._on_state("regrasp")
    for _ in range(5):
        _sample(ctrl)
        time.sleep(0.001)
    assert not ctrl.stalled and ctrl.stalled_commands == 0
    moving = ctrl.commands
    time.sleep(ctrl.params["stall_timeout"] + 0.05)  # the process was stopped
    _sample(ctrl)  # a fresh sample, the first after the silence
    _sample(ctrl)
    assert ctrl.stalled and ctrl.stalls == 1 and ctrl.stalled_commands == 2
    assert ctrl.commands == moving + 2  # commands still go out: 0
    ctrl._on_state("regrasp")  # the supervisor's word
    _sample(ctrl)
    assert not ctrl.stalled and ctrl.stalled_commands == 2


def test_old_samples_at_start_up_are_no_stall(ctrl) -> None:
    """A backlog delivered before the first sample was taken is start-up, not a stall: the
    state that came before it stays in force (else the controller would wait for a state
    the supervisor has no reason to send again)."""
    ctrl._on_state("regrasp")
    _sample(ctrl, age_s=ctrl.params["stall_timeout"] + 0.05)
    _sample(ctrl)
    assert not ctrl.stalled and ctrl.stalled_commands == 0
