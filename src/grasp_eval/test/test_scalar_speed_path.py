"""One object runs the cores' float versions (grasp_common.arrays.float_methods), many not.

The harness's single-object speed rests on them; the dual-mode tests of each package check
that the numbers are those of the array path.
"""

from __future__ import annotations

import pytest

from adaptive_grasp.controller import GraspController, SampleLoop
from adaptive_grasp.laws import SwitchedAdaptiveLaw
from adaptive_grasp.supervisor import Supervisor
from gripper_sim.objects import CATALOG
from gripper_sim.plant import GripperPlant
from slip_sensor.mouse_model import MousePair
from slip_sensor.slip_filter import SlipFilter


def _cores(n):
    ctrl = GraspController(n=n)
    return {
        "plant": (GripperPlant([CATALOG["box3"]] * (n or 1), scalar=n is None), ("step",)),
        "law": (SwitchedAdaptiveLaw(n), ("step", "inner")),
        "controller": (ctrl, ("step",)),
        "loop": (SampleLoop(ctrl, 0.05), ("step",)),
        "mice": (MousePair(n=n, seed=0), ("measure_pair",)),
        "filter": (SlipFilter(n=n), ("update_pair",)),
        "supervisor": (Supervisor(n=n), ("update",)),
    }


@pytest.mark.parametrize(
    "core", ["plant", "law", "controller", "loop", "mice", "filter", "supervisor"]
)
def test_scalar_cores_run_their_float_versions_and_array_cores_the_methods(core):
    scalar, names = _cores(None)[core]
    array, _ = _cores(3)[core]
    for name in names:
        assert name in vars(scalar), f"{core}.{name} has no float version"
        assert name not in vars(array)


def test_driver_limits_on_floats_run_the_float_version():
    from gripper_sim import driver_core

    assert driver_core._limit_floats is not driver_core._limit
