"""The documentation documents what the code declares, and its pages hang together.

docs/parameters.md names every node parameter under its node, docs/interface.md every
contract topic and service; the README is the short front page (the two commands first, at
most 12 KB, a link to every page of docs/, every known limitation); relative links resolve.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from grasp_bringup import docs_gen
from grasp_common import contract

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
DOCS = ROOT / "docs"
PACKAGES = sorted(p.name for p in (ROOT / "src").iterdir() if (p / "setup.py").is_file())


def _sections(text: str) -> dict[str, str]:
    """``{heading line: body}`` of the ``## `` sections of ``text``."""
    parts = re.split(r"^(## .*)$", text, flags=re.M)
    return {parts[i]: parts[i + 1] for i in range(1, len(parts) - 1, 2)}


def test_every_declared_node_parameter_is_in_its_node_section_of_parameters_md():
    sections = _sections((DOCS / "parameters.md").read_text())
    missing = []
    for exe, module, cls in docs_gen.NODES:
        heading = f"## `{exe}` (`{module}:{cls}`)"
        body = sections.get(heading)
        if body is None:
            missing.append(heading)
            continue
        missing += [
            f"{exe}.{spec.name}"
            for spec in docs_gen.node_params(module, cls)
            if f"| `{spec.name}` |" not in body
        ]
    assert not missing, f"missing from docs/parameters.md: {missing}"


def test_every_contract_topic_and_service_is_in_interface_md():
    text = (DOCS / "interface.md").read_text()
    names = [t.name for t in (*contract.TOPICS, *contract.EXTRA_TOPICS)]
    names += [s.name for s in contract.SERVICES]
    missing = [n for n in names if f"| `{n}` |" not in text]
    assert not missing, f"topics/services missing from docs/interface.md: {missing}"


def test_readme_starts_with_the_two_commands():
    head = README.split("\n## ", 1)[0]
    first_block = head.split("```bash\n", 1)[1].split("```", 1)[0].splitlines()
    assert [line.split()[:2] for line in first_block] == [["make", "demo"], ["make", "test"]]
    assert "set everything up themselves" in head


def test_readme_is_the_short_front_page():
    size = len(README.encode())
    assert size <= 12 * 1024, f"README.md is {size} bytes; move detail into docs/"
    for section in (
        "## The node graph",
        "## Packages",
        "## Documentation",
        "## Measured figures",
        "## Known limitations",
    ):
        assert f"\n{section}\n" in README, section


def test_readme_links_every_docs_page_and_every_package_readme():
    pages = [f"docs/{p.name}" for p in sorted(DOCS.glob("*.md"))]
    packages = [f"src/{name}/README.md" for name in PACKAGES]
    missing = [link for link in pages + packages if f"]({link})" not in README]
    assert not missing, f"README.md does not link: {missing}"


def test_readme_keeps_the_headline_measured_figures():
    figures = _sections(README)["## Measured figures"]
    assert "](docs/measured.md)" in figures
    for key in (
        "lost",
        "p50",
        "p99",
        "of one core",
        "Monte Carlo",
        "held adaptively",
        "msg/s",
        "0 drops",
    ):
        assert key in figures, key


def test_every_known_limitation_is_listed_in_the_readme():
    titles = re.findall(r"^- \*\*(.+?)\*\*", (DOCS / "known-limitations.md").read_text(), re.M)
    assert len(titles) >= 10
    listed = _sections(README)["## Known limitations"]
    missing = [t for t in titles if f"- **{t}**" not in listed]
    assert not missing, f"limitations of docs/known-limitations.md not in README.md: {missing}"


def _console_scripts(package: str) -> list[str]:
    tree = ast.parse((ROOT / "src" / package / "setup.py").read_text())
    scripts = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and " = " in node.value:
            scripts.append(node.value.split(" = ")[0].strip())
    return scripts


@pytest.mark.parametrize("package", PACKAGES)
def test_every_package_has_a_readme_naming_its_executables(package):
    path = ROOT / "src" / package / "README.md"
    assert path.is_file(), f"{path} is missing"
    text = path.read_text()
    missing = [s for s in _console_scripts(package) if f"`{s}`" not in text]
    assert not missing, f"{path.relative_to(ROOT)} does not name {missing}"
    assert f"src/{package}/test" in text, "the README says how to run the package's tests"


# ----------------------------------------------------------------------------- links

LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^```.*?^```", re.M | re.S)


def _slug(heading: str) -> str:
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    anchors = set()
    for heading in re.findall(r"^#{1,6} (.+)$", FENCE.sub("", path.read_text()), re.M):
        slug = _slug(heading)
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        anchors.add(slug if n == 0 else f"{slug}-{n}")
    return anchors


MARKDOWN = sorted(
    [
        ROOT / "README.md",
        *DOCS.glob("*.md"),
        *ROOT.glob("src/*/README.md"),
        ROOT / "bags" / "README.md",
        ROOT / "ros2_ws" / "README.md",
    ]
)


@pytest.mark.parametrize("path", MARKDOWN, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path):
    broken = []
    for target in LINK.findall(FENCE.sub("", path.read_text())):
        if re.match(r"^[a-z]+:", target):
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path
        missing_anchor = (
            dest.exists() and anchor and dest.suffix == ".md" and anchor not in _anchors(dest)
        )
        if not dest.exists() or missing_anchor:
            broken.append(target)
    assert not broken, f"{path.relative_to(ROOT)}: broken links {broken}"
