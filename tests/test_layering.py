"""The packages' layering: each package's code imports only the sibling packages it may.

The control side deploys without the simulator and the evaluation harness: adaptive_grasp
depends on grasp_common only. grasp_common, the base, imports no sibling. The sensor
drivers take the bag replay from grasp_bag; the evaluation harness wires the cores of every
side together; grasp_bringup runs and watches the whole graph. Tests may import more.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "setup.py").is_file())

ALLOWED = {
    "grasp_common": set(),
    "grasp_bag": {"grasp_common"},
    "gripper_sim": {"grasp_common"},
    "fsr_driver": {"grasp_common", "grasp_bag"},
    "slip_sensor": {"grasp_common", "grasp_bag"},
    "adaptive_grasp": {"grasp_common"},
    "hf_analysis": {"grasp_common"},
    "grasp_eval": {"grasp_common", "adaptive_grasp", "gripper_sim", "fsr_driver", "slip_sensor"},
    "grasp_bringup": {
        "grasp_common",
        "grasp_bag",
        "grasp_eval",
        "adaptive_grasp",
        "gripper_sim",
        "fsr_driver",
        "slip_sensor",
        "hf_analysis",
    },
}


def sibling_imports(
    package: str, src: Path = SRC, packages: list[str] = PACKAGES
) -> dict[str, list[str]]:
    """Sibling package -> the modules of ``package`` that import it (lazy imports too)."""
    found: dict[str, list[str]] = {}
    root = src / package / package
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top in packages and top != package:
                    found.setdefault(top, []).append(str(path.relative_to(root)))
    return found


def test_every_package_has_a_rule() -> None:
    assert set(PACKAGES) == set(ALLOWED), set(PACKAGES) ^ set(ALLOWED)


@pytest.mark.parametrize("package", PACKAGES)
def test_a_package_imports_only_the_siblings_it_may(package: str) -> None:
    wrong = {
        k: v for k, v in sibling_imports(package).items() if k not in ALLOWED.get(package, set())
    }
    assert not wrong, f"{package} imports siblings it must not: {wrong}"


def test_the_scan_sees_a_forbidden_lazy_import(tmp_path: Path) -> None:
    pkg = tmp_path / "adaptive_grasp" / "adaptive_grasp"
    pkg.mkdir(parents=True)
    (pkg / "x.py").write_text("import math\ndef f():\n    from gripper_sim.plant import P\n")
    found = sibling_imports("adaptive_grasp", tmp_path, ["adaptive_grasp", "gripper_sim"])
    assert found == {"gripper_sim": ["x.py"]}
