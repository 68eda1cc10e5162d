"""The driver's cross-check of its limits, told in parameter names (no DDS)."""

from __future__ import annotations

import pytest

from grasp_common.params import ParameterError
from gripper_sim.driver_node import GripperDriverNode

# gripper_sim.driver_node imports rclpy (no node is made here).
pytestmark = pytest.mark.ros

DRIVER = {spec.name: spec.default for spec in GripperDriverNode.PARAMS}


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({"min_gap": 0.1}, "need 0 <= min_gap < max_gap, got min_gap = 0.1 m, max_gap = 0.09 m"),
        (
            {"max_force": 1.0, "force_margin": 2.0},
            r"force_margin \(2 N\) must be below max_force \(1 N\)",
        ),
    ],
)
def test_driver_rejects_inconsistent_limits_in_parameter_names(change: dict, reason: str) -> None:
    assert GripperDriverNode._limits(DRIVER).max_force_n == 30.0  # the defaults pass
    with pytest.raises(ParameterError, match=reason):
        GripperDriverNode._limits({**DRIVER, **change})
