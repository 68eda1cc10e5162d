"""The generated tables of docs/ are what the generator renders from the code today.

No ROS process is started: the generator only imports the node modules for their PARAMS.
"""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

from grasp_bringup import docs_gen
from grasp_common import contract

ROOT = Path(__file__).resolve().parents[1]
REGENERATE = f".venv/bin/{docs_gen.COMMAND} (from the repository root)"


def test_generated_docs_match_the_code():
    stale = docs_gen.outdated(ROOT)
    assert not stale, (
        f"{', '.join(stale)}: the generated tables differ from the code; "
        f"regenerate them with '{REGENERATE}'"
    )


def _copy_docs(tmp_path: Path) -> Path:
    for rel in docs_gen.FILES:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / rel, tmp_path / rel)
    return tmp_path


def test_check_fails_on_a_hand_edited_table_and_the_generator_repairs_it(tmp_path, capsys):
    root = _copy_docs(tmp_path)
    assert docs_gen.main(["--root", str(root)]) == 0  # current, whatever the repository's state
    params = root / "docs" / "parameters.md"
    text = params.read_text()
    assert "| `k1` | `400.0` |" in text
    params.write_text(text.replace("| `k1` | `400.0` |", "| `k1` | `401.0` |"))
    assert docs_gen.main(["--check", "--root", str(root)]) == 1
    err = capsys.readouterr().err
    assert "docs/parameters.md" in err and docs_gen.COMMAND in err
    assert docs_gen.main(["--root", str(root)]) == 0
    assert docs_gen.main(["--check", "--root", str(root)]) == 0
    assert params.read_text() == text


def test_check_fails_when_a_file_lost_its_markers(tmp_path, capsys):
    root = _copy_docs(tmp_path)
    interface = root / "docs" / "interface.md"
    interface.write_text(interface.read_text().replace("<!-- generated: contract -->\n", ""))
    assert docs_gen.main(["--check", "--root", str(root)]) == 2
    assert "docs/interface.md" in capsys.readouterr().err


def test_prose_around_the_markers_is_kept():
    text = (
        "before\n<!-- generated: parameters slip_filter -->\nold\n<!-- end generated -->\nafter\n"
    )
    out = docs_gen.render(text)
    assert out.startswith("before\n<!-- generated: parameters slip_filter -->\n| parameter |")
    assert out.endswith("<!-- end generated -->\nafter\n") and "old" not in out
    assert "`cutoff_hz`" in out


def _classes_declaring_params() -> set[tuple[str, str]]:
    found = set()
    for path in sorted(ROOT.glob("src/*/*/**/*.py")):
        rel = path.relative_to(ROOT / "src")
        if rel.parts[1] in ("test", f"{rel.parts[0]}.egg-info"):
            continue
        module = ".".join(rel.with_suffix("").parts[1:])
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                for stmt in node.body:
                    target = getattr(stmt, "target", None) or (
                        stmt.targets[0] if isinstance(stmt, ast.Assign) else None
                    )
                    if isinstance(target, ast.Name) and target.id == "PARAMS":
                        found.add((module, node.name))
    return found


def test_every_node_class_declaring_params_is_rendered():
    listed = {(module, cls) for _, module, cls in docs_gen.NODES}
    declared = _classes_declaring_params()
    assert declared, "no class with PARAMS found under src/"
    assert declared == listed, (
        f"declared but not in docs_gen.NODES: {declared - listed}; "
        f"listed but not declared: {listed - declared}"
    )


def test_the_contract_table_names_every_topic_and_service():
    text = docs_gen.contract_tables()
    for t in (*contract.TOPICS, *contract.EXTRA_TOPICS):
        assert f"| `{t.name}` | {t.type} |" in text, t.name
    for s in contract.SERVICES:
        assert f"| `{s.name}` | {s.type} |" in text, s.name
