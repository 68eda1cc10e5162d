"""``colcon build`` of the workspace (no --symlink-install) and a start of a built executable.

Slow: one build of all packages, about 10-15 s on 2 cores (module-scoped, done once).
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
COLCON = VENV_BIN / "colcon"
PACKAGES = sorted(p.parent for p in (REPO / "src").glob("*/package.xml"))


def package_name(pkg_dir: Path) -> str:
    return re.search(r"<name>\s*([^<\s]+)\s*</name>", (pkg_dir / "package.xml").read_text())[1]


def console_scripts(setup_py: Path) -> list[str]:
    """The console-script names declared in a setup.py (read with ast, not executed)."""
    names: list[str] = []
    for node in ast.walk(ast.parse(setup_py.read_text())):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    names += [e.value.split("=")[0].strip() for e in value.elts]
    return names


@pytest.fixture(scope="module")
def install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Build every package under src/ into a temporary install base; return it."""
    if not COLCON.exists():
        pytest.fail(f"colcon is not installed in the venv ({COLCON})")
    base = tmp_path_factory.mktemp("colcon")
    before = {n for n in ("build", "install", "log") if (REPO / n).exists()}
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH", "PYTHONPATH")
    }
    out = subprocess.run(
        [
            str(COLCON),
            "--log-base",
            str(base / "log"),
            "build",
            "--base-paths",
            "src",
            "--build-base",
            str(base / "build"),
            "--install-base",
            str(base / "install"),
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=170,
    )
    assert out.returncode == 0, f"colcon build failed:\n{out.stdout[-4000:]}\n{out.stderr[-4000:]}"
    assert f"Summary: {len(PACKAGES)} packages finished" in out.stdout, out.stdout[-2000:]
    after = {n for n in ("build", "install", "log") if (REPO / n).exists()}
    assert after == before, "colcon wrote build/, install/ or log/ into the repository"
    return base / "install"


def sourced_env(install: Path) -> dict[str, str]:
    """The environment after ``source install/setup.bash``, plus the venv on the ament path."""
    clean = {
        k: v
        for k, v in os.environ.items()
        if k not in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH", "PYTHONPATH")
    }
    out = subprocess.run(
        ["bash", "-c", f"source '{install}/setup.bash' && env -0"],
        env=clean,
        capture_output=True,
        check=True,
        timeout=30,
    )
    env = dict(item.split("=", 1) for item in out.stdout.decode().split("\0") if "=" in item)
    # the rclpy wheels live in the venv: keep it on AMENT_PREFIX_PATH after sourcing
    env["AMENT_PREFIX_PATH"] = env["AMENT_PREFIX_PATH"] + os.pathsep + sys.prefix
    return env


def test_workspace_has_the_expected_packages() -> None:
    names = {package_name(p) for p in PACKAGES}
    assert {
        "grasp_common",
        "gripper_sim",
        "fsr_driver",
        "slip_sensor",
        "adaptive_grasp",
        "hf_analysis",
        "grasp_bringup",
    } <= names


def test_every_console_script_lands_in_lib_pkg_with_the_venv_python(install: Path) -> None:
    checked = 0
    for pkg_dir in PACKAGES:
        pkg = package_name(pkg_dir)
        for exe in console_scripts(pkg_dir / "setup.py"):
            path = install / pkg / "lib" / pkg / exe
            assert path.is_file(), f"{pkg}: {exe} not installed at {path}"
            assert os.access(path, os.X_OK), f"{path} is not executable"
            shebang = path.read_text().splitlines()[0]
            assert shebang.startswith("#!"), shebang
            assert Path(shebang[2:].split()[0]).parent == VENV_BIN, shebang
            checked += 1
    assert checked >= 10  # the packages declare a dozen executables between them


def test_every_package_has_its_manifest_and_ament_marker(install: Path) -> None:
    for pkg_dir in PACKAGES:
        pkg = package_name(pkg_dir)
        assert (install / pkg / "share" / pkg / "package.xml").is_file(), pkg
        marker = install / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg
        assert marker.is_file(), marker


def test_built_grasp_graph_starts_from_the_install_space(install: Path) -> None:
    env = sourced_env(install)
    exe = install / "grasp_bringup" / "lib" / "grasp_bringup" / "grasp_graph"
    out = subprocess.run(
        [str(exe), "--help"], env=env, capture_output=True, text=True, timeout=60, cwd=REPO
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage: grasp_graph")
    # the code that runs is the installed copy, not the source tree
    where = subprocess.run(
        [sys.executable, "-c", "import grasp_bringup.graph_runner as m; print(m.__file__)"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout.strip()
    assert Path(where).is_relative_to(install / "grasp_bringup"), where
    # and it resolves node executables from install/<pkg>/lib/<pkg>/ via AMENT_PREFIX_PATH
    dry = subprocess.run(
        [str(exe), "sim_grasp", "--dry-run"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        cwd=REPO,
    )
    assert dry.returncode == 0, dry.stderr
    assert f"{install}/gripper_sim/lib/gripper_sim/gripper_sim --ros-args" in dry.stdout
    assert f"{install}/adaptive_grasp/lib/adaptive_grasp/grasp_supervisor" in dry.stdout
