"""The README documents what the code declares: every node parameter and contract topic."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from grasp_common import contract

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _param_tables():
    spec = importlib.util.spec_from_file_location("param_tables",
                                                  ROOT / "scripts" / "param_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_declared_node_parameter_is_in_the_readme():
    tables = _param_tables()
    missing = [f"{exe}.{spec.name}" for exe, module, cls in tables.NODES
               for spec in tables.node_params(module, cls) if f"`{spec.name}`" not in README]
    assert not missing, f"parameters missing from README.md: {missing}"


def test_every_contract_topic_is_in_the_readme():
    missing = [t.name for t in contract.TOPICS if f"`{t.name}`" not in README]
    assert not missing, f"topics missing from README.md: {missing}"


def test_readme_starts_with_the_two_commands():
    head = README.split("\n## ", 1)[0]
    assert "make demo" in head and "make test" in head
