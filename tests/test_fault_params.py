"""Parameter faults injected into the real node executables over DDS.

* A run-time change that fails a node's own cross-check (driver ``min_gap`` above
  ``max_gap``, controller ``hardware_force`` above ``max_force``, supervisor
  ``release_min_s`` above ``release_max_s``) is answered ``successful=False`` with the
  reason; the node's parameters (get_parameters) and the configuration it reports in
  ``/diagnostics`` are unchanged; a valid change after it applies.
* The driver end to end: after a rejected ``min_gap = 0.1``, ``max_force = 4.0`` is
  accepted, reported in ``/diagnostics`` and holds: fingers closing on box1 of the
  simulator stop at about 4 N, not at the 30 N of the parameter file.
* Start-up: a params file that is not YAML or is a bare string (of a node executable or
  of a node in composed mode), and ``release_min_s`` above ``release_max_s``, stop the
  node with one line naming the problem and exit 2.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rosgraph import Proc, RosClient, ros_env, running, start_process, wait_for
from sensor_msgs.msg import JointState

from grasp_common.qos import SENSOR_DATA

pytestmark = [pytest.mark.graph]

BIN = Path(sys.executable).parent
PARAMS = Path(__file__).resolve().parents[1] / "ros2_ws" / "params"
FILES = {
    "gripper_sim": "sim.yaml",
    "gripper_driver": "driver.yaml",
    "grasp_controller": "controller.yaml",
    "grasp_supervisor": "supervisor.yaml",
}
DIAGNOSTICS_WAIT_S = 3.0  # diagnostics come at 2 Hz


def start_node(exe: str, domain_id: int, *ros_args: str) -> Proc:
    """``exe`` of the venv with its parameter file of ros2_ws/params."""
    return start_process(
        [BIN / exe, "--ros-args", "--params-file", PARAMS / FILES[exe], *ros_args],
        env=ros_env(domain_id),
        name=exe,
    )


def _double(name: str, value: float) -> Parameter:
    return Parameter(
        name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    )


class NodeParams:
    """The parameter services and the /diagnostics status of one node, seen by ``client``."""

    def __init__(self, client: RosClient, node: str) -> None:
        self.client = client
        self.node = node
        self._lock = threading.Lock()
        self._reports: list[dict[str, str]] = []
        client.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == self.node:
                with self._lock:
                    self._reports.append({kv.key: kv.value for kv in status.values})

    def set(self, name: str, value: float, timeout: float = 20.0):
        request = SetParameters.Request(parameters=[_double(name, value)])
        return self.client.call(
            SetParameters, f"/{self.node}/set_parameters", request, timeout=timeout
        ).results[0]

    def get(self, *names: str) -> list[float]:
        response = self.client.call(
            GetParameters,
            f"/{self.node}/get_parameters",
            GetParameters.Request(names=list(names)),
            timeout=10,
        )
        return [v.double_value for v in response.values]

    def report_after(self, count: int, timeout: float = DIAGNOSTICS_WAIT_S) -> dict[str, str]:
        """A /diagnostics report published after the first ``count`` ones arrived: the
        second to arrive after them (the first may have been on its way already)."""

        def newer():
            with self._lock:
                return self._reports[count + 1] if len(self._reports) > count + 1 else None

        report = wait_for(newer, timeout)
        assert report is not None, f"no /diagnostics from {self.node} within {timeout} s"
        return report

    def reports(self) -> int:
        with self._lock:
            return len(self._reports)

    def reject_then_accept(
        self, bad: tuple[str, float], good: tuple[str, float], watched: dict[str, str]
    ) -> tuple[str, dict[str, str]]:
        """Set ``bad`` (must be rejected, changing nothing), then ``good`` (must apply).

        ``watched`` maps parameters to their /diagnostics keys. Returns the rejection's
        reason and the report after the accepted change.
        """
        names = list(watched)
        before_params = self.get(*names)
        before = self.report_after(0, timeout=15.0 + DIAGNOSTICS_WAIT_S)
        rejected = self.set(*bad)
        assert not rejected.successful, f"{bad} was accepted"
        assert rejected.reason, "a rejection without a reason"
        assert self.get(*names) == before_params
        after = self.report_after(self.reports())
        assert {k: after[k] for k in watched.values()} == {k: before[k] for k in watched.values()}
        accepted = self.set(*good)
        assert accepted.successful, accepted.reason
        assert self.get(good[0]) == [good[1]]
        return rejected.reason, self.report_after(self.reports())


def test_driver_rejects_min_gap_above_max_gap_then_applies_max_force(domain_id: int) -> None:
    """The reported case, end to end: min_gap = 0.1 is rejected, max_force = 4.0 then
    applies, is reported, and the fingers closing on box1 stop at about 4 N."""
    sim = start_node("gripper_sim", domain_id)
    driver = start_node("gripper_driver", domain_id)
    with running(sim, driver), RosClient(domain_id) as client:
        params = NodeParams(client, "gripper_driver")
        efforts: list[float] = []
        client.node.create_subscription(
            JointState, "gripper/joint_states", lambda m: efforts.append(m.effort[0]), SENSOR_DATA
        )
        reason, report = params.reject_then_accept(
            ("min_gap", 0.1),
            ("max_force", 4.0),
            {"min_gap": "min_gap_m", "max_force": "max_force_n"},
        )
        assert "min_gap" in reason and "max_gap" in reason, reason
        assert float(report["max_force_n"]) == 4.0 and float(report["min_gap_m"]) == 0.0

        publisher = client.node.create_publisher(TwistStamped, "gripper/command", 10)

        def close() -> None:
            msg = TwistStamped()
            msg.header.stamp = client.node.get_clock().now().to_msg()
            msg.twist.linear.x = 0.02  # m/s, closing
            publisher.publish(msg)

        timer = client.node.create_timer(0.01, close)
        try:
            # box1 is 50 mm wide, the fingers open 90 mm: contact after about 1 s at 20 mm/s;
            # then the force stops rising at the limit (it would reach 30 N without it)
            touched = wait_for(lambda: any(f > 3.0 for f in efforts), 8.0)
            assert touched, f"no contact: efforts up to {max(efforts, default=None)}"
            time.sleep(1.0)
        finally:
            timer.cancel()
        peak = max(efforts)
        assert peak <= 6.0, f"grip force {peak:.2f} N with max_force 4 N"
        assert driver.alive() and sim.alive()


def test_controller_rejects_hardware_force_above_max_force(domain_id: int) -> None:
    proc = start_node("grasp_controller", domain_id)
    with running(proc), RosClient(domain_id) as client:
        params = NodeParams(client, "grasp_controller")
        watched = {"hardware_force": "hardware_force_n", "max_force": "max_force_n"}
        reason, report = params.reject_then_accept(
            ("hardware_force", 30.0), ("max_force", 30.0), watched
        )
        assert "hardware_force" in reason and "max_force" in reason, reason
        assert float(report["max_force_n"]) == 30.0
        # the same change is valid now that the limit is higher
        count = params.reports()
        assert params.set("hardware_force", 30.0).successful
        assert float(params.report_after(count)["hardware_force_n"]) == 30.0
        assert proc.alive()


def test_supervisor_rejects_release_min_above_release_max(domain_id: int) -> None:
    proc = start_node("grasp_supervisor", domain_id)
    with running(proc), RosClient(domain_id) as client:
        params = NodeParams(client, "grasp_supervisor")
        watched = {"release_min_s": "release_min_s", "release_max_s": "release_max_s"}
        reason, report = params.reject_then_accept(
            ("release_min_s", 5.0), ("release_max_s", 10.0), watched
        )
        assert "release_min_s (5 s) must not exceed release_max_s (3 s)" in reason, reason
        assert float(report["release_max_s"]) == 10.0
        count = params.reports()
        assert params.set("release_min_s", 5.0).successful
        assert float(params.report_after(count)["release_min_s"]) == 5.0
        assert proc.alive()


def _exits_with_one_line(proc: Proc) -> str:
    with running(proc):
        code = proc.wait(timeout=30)
    text = proc.text().strip()
    assert code == 2, (code, text)
    assert "Traceback" not in text, text
    assert len(text.splitlines()) == 1, text
    return text


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        ("/**:\n  ros__parameters:\n    max_force: [4.0\n", "invalid YAML at line 4"),
        ('"max_force: 4.0"\n', "expected a mapping of node names to 'ros__parameters'"),
    ],
)
def test_malformed_params_file_exits_2_with_one_line_naming_it(
    tmp_path: Path, content: str, reason: str, domain_id: int
) -> None:
    path = tmp_path / "driver.yaml"
    path.write_text(content)
    proc = start_process(
        [BIN / "gripper_driver", "--ros-args", "--params-file", path],
        env=ros_env(domain_id),
        name="gripper_driver",
    )
    text = _exits_with_one_line(proc)
    assert text.startswith(f"gripper_driver: params file '{path}': "), text
    assert reason in text, text


def test_malformed_params_file_of_a_composed_node_exits_2_with_one_line(
    tmp_path: Path, domain_id: int
) -> None:
    path = tmp_path / "driver.yaml"
    path.write_text('"max_force: 4.0"\n')
    spec = {
        "nodes": [
            {
                "name": "gripper_driver",
                "plugin": "gripper_sim.driver_node:GripperDriverNode",
                "cli_args": ["--ros-args", "--params-file", str(path)],
            }
        ]
    }
    proc = start_process(
        [sys.executable, "-m", "grasp_bringup.composed", json.dumps(spec)],
        env=ros_env(domain_id),
        name="composed",
    )
    text = _exits_with_one_line(proc)
    assert text.startswith(f"composed: node 'gripper_driver': params file '{path}': "), text


def test_release_min_above_release_max_at_start_up_exits_2(domain_id: int) -> None:
    proc = start_node("grasp_supervisor", domain_id, "-p", "release_min_s:=5.0")
    text = _exits_with_one_line(proc)
    assert "release_min_s (5 s) must not exceed release_max_s (3 s)" in text, text
