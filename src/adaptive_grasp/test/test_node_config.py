"""The controller's and the supervisor's cross-checks of a parameter snapshot (no DDS)."""

from __future__ import annotations

import pytest

from adaptive_grasp import controller_node, supervisor_node
from grasp_common.params import ParameterError

# The node modules import rclpy (no node is made here).
pytestmark = pytest.mark.ros


def defaults(node_class) -> dict:
    return {spec.name: spec.default for spec in node_class.PARAMS}


CONTROLLER = defaults(controller_node.GraspControllerNode)
SUPERVISOR = defaults(supervisor_node.GraspSupervisorNode)


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({"hardware_force": 30.0}, r"hardware_force must be in \(0, max_force = 25\] N, got 30"),
        ({"close_speed": 0.06}, r"close_speed must be in \(0, max_speed = 0.05\] m/s"),
        ({"law": "fixed", "fixed_force": 40.0}, r"fixed force must be in \(0, max_force = 25\]"),
    ],
)
def test_controller_rejects_inconsistent_values(change: dict, reason: str) -> None:
    controller_node.config_from_params(CONTROLLER)  # the defaults pass
    with pytest.raises(ParameterError, match=reason):
        controller_node.config_from_params({**CONTROLLER, **change})


def test_supervisor_rejects_release_min_above_release_max_and_no_lift_service() -> None:
    supervisor_node.check_params(SUPERVISOR)  # the defaults pass
    with pytest.raises(ParameterError, match=r"release_min_s .* must not exceed release_max_s"):
        supervisor_node.config_from_params({**SUPERVISOR, "release_min_s": 4.0})
    with pytest.raises(ParameterError, match="'lift_service' must name a service"):
        supervisor_node.check_params({**SUPERVISOR, "lift_service": ""})
