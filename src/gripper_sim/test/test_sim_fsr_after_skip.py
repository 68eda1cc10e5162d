"""The simulator's FSR samples across a skipped stall (in-process, no other process).

Every ``fsr_every``-th step normally (the harness's sampling, unchanged); when a stall
longer than ``max_catch_up_steps`` is skipped, an FSR instant skipped with it is taken at
the first step run after the skip, so the force stream never lags the mice's by the stall.
"""

from __future__ import annotations

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node

from grasp_common import contract
from grasp_common.hops import stamped_subscription
from grasp_common.qos import for_topic
from gripper_sim.sim_node import DT_NS, GripperSimNode

pytestmark = pytest.mark.ros


@pytest.fixture
def sim_and_fsr():
    context = Context()
    rclpy.init(context=context, domain_id=232)
    sim = GripperSimNode(context=context)
    probe = Node("fsr_probe", context=context)
    stamps: list[int] = []
    stamped_subscription(
        probe,
        contract.SIM_FSR_FORCE.type,
        contract.SIM_FSR_FORCE.name,
        for_topic(contract.SIM_FSR_FORCE),
        lambda ns, _v: stamps.append(ns),
    )
    try:
        yield sim, stamps
    finally:
        probe.destroy_node()
        sim.destroy_node()
        rclpy.shutdown(context=context)


def _steps_of(sim: GripperSimNode, stamps: list[int]) -> list[int]:
    return [(ns - sim._t0_ns) // DT_NS for ns in stamps]


def test_fsr_every_16th_step_without_skips(sim_and_fsr) -> None:
    sim, stamps = sim_and_fsr
    assert sim.fsr_every == 16
    for _ in range(100):
        sim._step()
    assert _steps_of(sim, stamps) == [16, 32, 48, 64, 80, 96]


def test_a_skipped_fsr_instant_is_taken_at_the_first_step_after_the_skip(sim_and_fsr) -> None:
    sim, stamps = sim_and_fsr
    for _ in range(20):
        sim._step()
    sim.steps += 90  # a 90 ms stall skipped (as _tick does): instants 32 ... 96 are gone
    for _ in range(30):
        sim._step()
    # 16 before the stall; 111, the first step after it; then the grid again (112, 128)
    assert _steps_of(sim, stamps) == [16, 111, 112, 128]
