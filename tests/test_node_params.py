"""Every node executable rejects bad parameters: at start-up (exit 2, message naming the
parameter) and at run time (SetParameters answers unsuccessful with a reason)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph import RosClient, ros_env, running, start_process

pytestmark = pytest.mark.graph

BIN = Path(sys.executable).parent
# (executable, parameter, bad value as given on the command line)
BAD = [
    ("gripper_sim", "object", "no_such_object"),  # unknown choice
    ("gripper_sim", "lift_speed", "5.0"),  # out of range
    ("gripper_driver", "max_force", "500.0"),
    ("gripper_driver", "watchdog_timeout", "fast"),  # wrong type
    ("fsr_driver", "source", "replay"),  # replay without a bag
    ("fsr_driver", "adc_bits", "99"),
    ("slip_sensor", "dpi", "-1.0"),
    ("slip_filter", "cutoff_hz", "0.0"),
    ("grasp_controller", "law", "pid"),
    ("grasp_controller", "k1", "-400.0"),
    ("grasp_supervisor", "timeout_s", "0.0"),
    ("grasp_supervisor", "stale_s", "true"),
]


@pytest.mark.parametrize(("exe", "param", "value"), BAD)
def test_bad_start_up_value_exits_non_zero_naming_the_parameter(
    exe: str, param: str, value: str, domain_id: int
) -> None:
    proc = start_process(
        [BIN / exe, "--ros-args", "-p", f"{param}:={value}"], env=ros_env(domain_id), name=exe
    )
    with running(proc):
        code = proc.wait(timeout=30)
    assert code not in (None, 0), proc.text()
    assert f"'{param}'" in proc.text(), proc.text()
    assert "Traceback" not in proc.text(), proc.text()


def _double(name: str, value: float) -> Parameter:
    return Parameter(
        name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    )


@pytest.mark.parametrize(
    ("exe", "param", "bad", "good"),
    [
        ("grasp_controller", "k3", 1000.0, 1.2),
        ("gripper_driver", "max_force", 200.0, 25.0),
    ],
)
def test_run_time_out_of_range_is_rejected_with_a_reason(
    exe: str, param: str, bad: float, good: float, domain_id: int
) -> None:
    proc = start_process([BIN / exe], env=ros_env(domain_id), name=exe)
    with running(proc), RosClient(domain_id) as client:
        srv = f"/{exe}/set_parameters"
        res = client.call(
            SetParameters, srv, SetParameters.Request(parameters=[_double(param, bad)]), timeout=20
        ).results[0]
        assert not res.successful and param in res.reason, res
        res = client.call(
            SetParameters, srv, SetParameters.Request(parameters=[_double(param, good)]), timeout=10
        ).results[0]
        assert res.successful, res.reason
        assert proc.alive()
