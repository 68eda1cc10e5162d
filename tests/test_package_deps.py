"""Each package.xml declares exactly what its package's code uses, in both directions.

For every package under src/ the Python modules are read with ``ast`` (nothing is
imported, no ROS needed) and what they use is turned into rosdep keys:

* every ``import``/``from ... import`` of a third-party module or a sibling package,
  module-level or inside a function (a lazy import is still a dependency: the feature that
  makes it fails without it, unless the code has a fallback, see :data:`OPTIONAL`);
* every ROS interface type named as a string, ``"pkg/msg/Name"`` / ``"pkg/srv/Name"``
  (the nodes create publishers and subscriptions from type names, grasp_common.cdr);
* for grasp_bringup, the packages and plugin modules of the graph descriptions it installs
  (ros2_ws/graphs/*.yaml): the graph runner starts their executables.

The package's own modules (``<pkg>/<pkg>/**``) must match ``<depend>`` + ``<exec_depend>``
exactly; its tests (``<pkg>/test/**``) must be covered by those plus ``<test_depend>``, and
every ``<test_depend>`` must be used by a test and not repeat a run-time dependency. The
repository-level tests/ belong to no package (their Python dependencies are pinned in
requirements.txt).
"""

from __future__ import annotations

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGES = sorted(p.parent.name for p in SRC.glob("*/package.xml"))

# Import name (top-level module) -> rosdep key. Keys of rosdistro's rosdep/python.yaml
# where it has one (the Debian/Ubuntu package of the library); otherwise a pip key in
# rosdep's "<name>-pip" convention, listed in PIP_KEYS with the PyPI project it stands for.
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "pandas": "python3-pandas",
    "matplotlib": "python3-matplotlib",
    "yaml": "python3-yaml",
    "tqdm": "python3-tqdm",
    "evdev": "python3-evdev",
    "pymodbus": "python3-pymodbus",
    "serial": "python3-serial",  # pyserial
    "pytest": "python3-pytest",
    "websockets": "python3-websockets",
    "statsmodels": "python3-statsmodels-pip",
    "mcap": "python3-mcap-pip",
    "rosbags": "python3-rosbags-pip",
    "foxglove": "python3-foxglove-sdk-pip",
    "Phidget22": "python3-phidget22-pip",
}

# The pip keys: rosdistro has no key for these libraries (none is packaged for
# Debian/Ubuntu, or rosdistro lacks the packaged one: statsmodels). rosdep resolves them
# only from a source that defines them; `make setup` installs the PyPI projects from
# requirements.txt.
PIP_KEYS = {
    "python3-statsmodels-pip": "statsmodels",
    "python3-mcap-pip": "mcap",
    "python3-rosbags-pip": "rosbags",
    "python3-foxglove-sdk-pip": "foxglove-sdk",
    "python3-phidget22-pip": "phidget22",
}

# Imports that are not dependencies because the code works without them: (package,
# import name) -> why. Hardware libraries that a chosen source or backend cannot work
# without (Phidget22, evdev, pymodbus) are dependencies even though they are imported
# lazily and a missing one gives a clear error: a user who picks that source needs them.
OPTIONAL = {
    ("fsr_driver", "serial"): "serial_source opens the port with os.open and termios when "
    "pyserial is not installed",
}

# Dependencies that no import of the package shows: (package, rosdep key) -> why.
EXTRA = {
    ("gripper_sim", "python3-serial"): "the robotiq backend's pymodbus ModbusSerialClient "
    "needs pyserial, which pymodbus only names as an "
    "extra ('pymodbus[serial]')",
}

# Data files a package installs that name other packages it runs: package -> YAML graphs.
GRAPH_DESCRIPTIONS = {"grasp_bringup": sorted((ROOT / "ros2_ws" / "graphs").glob("*.yaml"))}

FICTITIOUS = frozenset({"my_msgs", "mystery_msgs", "nope_msgs"})
"""Interface packages that exist only as test data (custom and unknown types in the bag
tests), not as dependencies."""
TYPE_NAME = re.compile(r"([a-z][a-z0-9_]*)/(?:msg|srv|action)/[A-Z][A-Za-z0-9]*")
STDLIB = frozenset(sys.stdlib_module_names) | {"__future__"}


def is_interface_package(name: str) -> bool:
    return name.endswith(("_msgs", "_srvs", "_interfaces"))


def rosdep_key(name: str) -> str | None:
    """The rosdep key of a top-level import or interface package name (None: stdlib)."""
    if name in STDLIB:
        return None
    if name in PACKAGES or name == "rclpy" or is_interface_package(name):
        return name
    if name not in ROSDEP_KEYS:
        raise KeyError(f"no rosdep key for the import '{name}': add it to ROSDEP_KEYS")
    return ROSDEP_KEYS[name]


def used_names(path: Path) -> set[str]:
    """Top-level modules imported anywhere in ``path`` and interface packages it names."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "importorskip"
            and node.args
            and isinstance(node.args[0], ast.Constant)
        ):
            names.add(str(node.args[0].value).split(".")[0])
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            match = TYPE_NAME.fullmatch(node.value)
            if match and match[1] not in FICTITIOUS:
                names.add(match[1])
    return names


def graph_packages(paths: list[Path]) -> set[str]:
    names: set[str] = set()
    for path in paths:
        description = yaml.safe_load(path.read_text())
        nodes = description["nodes"] if isinstance(description, dict) else description
        for node in nodes:
            if node.get("package"):
                names.add(node["package"])
            if node.get("plugin"):
                names.add(node["plugin"].split(":")[0].split(".")[0])
    return names


def used_keys(package: str, tests: bool) -> dict[str, list[str]]:
    """rosdep key -> the files (relative to the package) that make it a dependency."""
    pkg_dir = SRC / package
    files = (
        sorted((pkg_dir / "test").rglob("*.py"))
        if tests
        else sorted((pkg_dir / package).rglob("*.py"))
    )
    keys: dict[str, list[str]] = {}
    for path in files:
        for name in used_names(path):
            if name == package or (not tests and (package, name) in OPTIONAL):
                continue
            key = rosdep_key(name)
            if key is not None:
                keys.setdefault(key, []).append(str(path.relative_to(pkg_dir)))
    if not tests:
        for name in graph_packages(GRAPH_DESCRIPTIONS.get(package, [])):
            if name != package:
                keys.setdefault(rosdep_key(name), []).append("installed graph descriptions")
        for (pkg, key), _why in EXTRA.items():
            if pkg == package:
                keys.setdefault(key, []).append("EXTRA")
    return keys


def declared(package: str) -> tuple[set[str], set[str]]:
    """(depend + exec_depend, test_depend) of the package's manifest."""
    root = ET.parse(SRC / package / "package.xml").getroot()

    def tags(*names: str) -> list[str]:
        return [e.text.strip() for n in names for e in root.findall(n)]

    run = tags("depend", "exec_depend")
    test = tags("test_depend")
    assert len(run) == len(set(run)) and len(test) == len(set(test)), (
        f"{package}/package.xml lists a dependency twice"
    )
    return set(run), set(test)


@pytest.mark.parametrize("package", PACKAGES)
def test_run_dependencies_are_the_imports(package: str) -> None:
    run, _ = declared(package)
    used = used_keys(package, tests=False)
    missing = {k: v for k, v in sorted(used.items()) if k not in run}
    unused = sorted(run - set(used))
    assert not missing and not unused, (
        f"{package}/package.xml: <exec_depend> missing for {missing or 'nothing'}; "
        f"declared but not used by its code: {unused or 'nothing'}"
    )


@pytest.mark.parametrize("package", PACKAGES)
def test_test_dependencies_are_the_test_imports(package: str) -> None:
    run, test = declared(package)
    used = used_keys(package, tests=True)
    missing = {k: v for k, v in sorted(used.items()) if k not in run | test}
    unused = sorted(test - set(used))
    repeated = sorted(test & run)
    assert not missing and not unused and not repeated, (
        f"{package}/package.xml: <test_depend> missing for {missing or 'nothing'}; "
        f"not used by a test: {unused or 'nothing'}; "
        f"already a run-time dependency: {repeated or 'nothing'}"
    )


def test_every_pip_key_is_a_pinned_requirement_and_every_key_is_mapped() -> None:
    pinned = {
        re.split(r"[\[=<>~ ]", line.strip())[0].lower()
        for line in (ROOT / "requirements.txt").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    }
    for key, project in PIP_KEYS.items():
        assert key in ROSDEP_KEYS.values(), key
        assert project.lower() in pinned, f"{project} ({key}) is not in requirements.txt"
    pip_style = {k for k in ROSDEP_KEYS.values() if k.endswith("-pip")}
    assert pip_style == set(PIP_KEYS)
    for package, name in OPTIONAL:
        assert package in PACKAGES and name in ROSDEP_KEYS, (package, name)
    for package, key in EXTRA:
        assert package in PACKAGES and key in ROSDEP_KEYS.values(), (package, key)


def test_the_scan_sees_lazy_imports_type_names_and_skips_the_stdlib(tmp_path: Path) -> None:
    module = tmp_path / "m.py"
    module.write_text(
        '"""Publishes geometry_msgs/msg/WrenchStamped."""\n'
        "import os\nimport numpy as np\nfrom . import sibling\n"
        "T = 'sensor_msgs/msg/JointState'\n"
        "def f():\n    from rclpy.node import Node\n    import evdev\n"
    )
    names = used_names(module)
    assert names == {"os", "numpy", "sensor_msgs", "rclpy", "evdev"}
    assert {rosdep_key(n) for n in names} == {
        None,
        "python3-numpy",
        "sensor_msgs",
        "rclpy",
        "python3-evdev",
    }
    with pytest.raises(KeyError, match="no rosdep key for the import 'leftpad'"):
        rosdep_key("leftpad")
