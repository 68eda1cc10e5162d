"""The tier check of tests/tiers.py judges test code as the tiers are defined."""

from __future__ import annotations

import configparser
import textwrap
from pathlib import Path

import pytest
import tiers

ROOT = Path(__file__).resolve().parents[1]


def _write(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "test_sample.py"
    path.write_text(textwrap.dedent(body))
    return path


def test_every_tier_is_a_registered_marker_and_strict() -> None:
    ini = configparser.ConfigParser()
    ini.read(ROOT / "pytest.ini")
    registered = {
        line.split(":")[0].strip() for line in ini["pytest"]["markers"].splitlines() if line.strip()
    }
    assert set(tiers.TIERS) <= registered
    assert "--strict-markers" in ini["pytest"]["addopts"].split()


def test_a_ros_free_test_fits_unit_only_by_its_code(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        """
        import subprocess
        import numpy as np
        from grasp_common import contract

        def test_plain():
            subprocess.run(["true"])
            assert contract.GRASP_EVENT.name
    """,
    )
    assert tiers.check(path, "test_plain", {"unit"}) is None
    assert tiers.check(path, "test_plain", {"ros"}) is None


def test_rclpy_at_module_level_is_not_unit(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        """
        from rclpy.serialization import serialize_message

        def test_codec():
            pass
    """,
    )
    problem = tiers.check(path, "test_codec", {"unit"})
    assert problem is not None and "imports rclpy" in problem
    assert tiers.check(path, "test_codec", {"ros"}) is None


def test_a_project_module_importing_rclpy_makes_its_importer_ros(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        """
        from gripper_sim.driver_node import GripperDriverNode

        def test_params():
            assert GripperDriverNode.PARAMS
    """,
    )
    problem = tiers.check(path, "test_params", {"unit"})
    assert problem is not None and "the module imports rclpy" in problem


def test_a_lazy_import_counts_for_the_test_that_makes_it_only(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        """
        import pytest

        @pytest.fixture
        def node():
            rclpy = pytest.importorskip("rclpy")
            yield rclpy

        def _message():
            from std_msgs.msg import String
            return String()

        def test_with_node(node):
            pass

        def test_with_message():
            _message()

        def test_without():
            pass
    """,
    )
    assert "node imports rclpy" in tiers.check(path, "test_with_node", {"unit"})
    assert "_message imports std_msgs" in tiers.check(path, "test_with_message", {"unit"})
    assert tiers.check(path, "test_without", {"unit"}) is None


def test_starting_processes_is_graph_only(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        """
        import rosgraph
        from grasp_bringup.graph_runner import start_graph

        def _start(env):
            return rosgraph.start_process(["talker"], env)

        def test_helper(ros_env):
            _start(ros_env)

        def test_runner():
            start_graph("sim_grasp")

        class TestInClass:
            def test_method(self, domain_id):
                with rosgraph.RosClient(domain_id):
                    pass
    """,
    )
    for name in ("test_helper", "test_runner"):
        for tier in ("unit", "ros"):
            problem = tiers.check(path, name, {tier})
            assert problem is not None and "mark it graph" in problem, (name, tier)
        assert tiers.check(path, name, {"graph"}) is None
    problem = tiers.check(path, "TestInClass.test_method", {"unit"})
    assert "RosClient" in problem and "domain_id" in problem
    assert tiers.check(path, "TestInClass.test_method", {"ros"}) is None


def test_an_autouse_fixture_counts_for_every_test(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        """
        import pytest

        @pytest.fixture(autouse=True)
        def context():
            import rclpy
            yield rclpy

        def test_any():
            pass
    """,
    )
    assert "context imports rclpy" in tiers.check(path, "test_any", {"unit"})


def test_type_checking_imports_do_not_count(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        """
        from typing import TYPE_CHECKING

        if TYPE_CHECKING:
            from rclpy.node import Node

        def test_plain():
            pass
    """,
    )
    assert tiers.check(path, "test_plain", {"unit"}) is None


def test_exactly_one_tier(tmp_path: Path) -> None:
    path = _write(tmp_path, "def test_plain():\n    pass\n")
    assert "exactly one tier" in tiers.check(path, "test_plain", {"unit", "ros"})
    assert "exactly one tier" in tiers.check(path, "test_plain", set())


@pytest.mark.parametrize(
    ("name", "ros"),
    [
        ("rclpy.node", True),
        ("std_msgs.msg", True),
        ("std_srvs", True),
        ("rcl_interfaces.srv", True),
        ("builtin_interfaces", True),
        ("rosidl_runtime_py", True),
        ("rosbags.typesys", False),
        ("mcap_ros2", False),
        ("rosgraph", False),
        ("numpy", False),
    ],
)
def test_ros_modules_by_name(name: str, ros: bool) -> None:
    assert tiers.is_ros_module(name) is ros
