"""Test tiers by marker, and a static check that a test's tier fits what it does.

Every test carries exactly one tier marker (``pytest.ini`` declares them, ``--strict-markers``
rejects any other name):

* ``unit``: ROS-free. Neither the test module (with everything it imports from the project
  at module level, transitively) nor the test (its body, the module's fixtures and helper
  functions it uses) imports rclpy or a ROS interface package, and it starts no ROS
  process. It may run a ROS-free command line of the project in a subprocess (a CLI on a
  file, ``grasp_graph --dry-run``): no DDS participant exists in such a test.
* ``ros``: uses rclpy in this process (a node on its own context, message classes, rclpy's
  serialization), starts no process.
* ``graph``: starts real processes of a ROS 2 graph (nodes, the graph runner) talking over
  DDS.

The root ``conftest.py`` marks a test that has neither ``ros`` nor ``graph`` as ``unit``,
then :func:`check` judges each test by its code, statically (``ast``; nothing is imported):

* ROS use: an import of ``rclpy``, ``rosidl_*`` or an interface package (``*_msgs``,
  ``*_srvs``, ``*_interfaces``), at module level or anywhere in the test, its fixtures
  and helpers, or through the module-level imports of project modules (imports inside the
  project's functions are not followed: they run only when called); ``pytest.importorskip``
  of such a package; the in-process client :class:`rosgraph.RosClient`; the fixtures
  ``domain_id`` and ``other_domain_id`` (a private domain only matters to DDS).
* Process start: the helpers ``start_process`` (tests/rosgraph.py) and ``start_graph``
  (grasp_bringup.graph_runner), and ``ros_env`` (the child environment, fixture or
  function).

A ``unit`` test must show neither, a ``ros`` test no process start. A test that fails the
check fails with the reason instead of running.
"""

from __future__ import annotations

import ast
import functools
from dataclasses import dataclass, field
from pathlib import Path

TIERS = ("unit", "ros", "graph")
ROOT = Path(__file__).resolve().parents[1]

ROS_FIXTURES = frozenset({"domain_id", "other_domain_id"})
ROS_NAMES = frozenset({"RosClient"})
PROCESS_NAMES = frozenset({"start_process", "start_graph", "ros_env"})


def is_ros_module(name: str) -> bool:
    """True for rclpy, the rosidl runtime and ROS interface packages (by top-level name)."""
    top = name.split(".")[0]
    return (
        top == "rclpy"
        or top.startswith("rosidl")
        or top.endswith(("_msgs", "_srvs", "_interfaces"))
    )


# --------------------------------------------------------------------------- project modules
@functools.cache
def project_modules(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> file, for the packages under src/ and the helpers of tests/."""
    modules: dict[str, Path] = {}
    for pkg in sorted((root / "src").glob("*/*/__init__.py")):
        base = pkg.parent.parent
        for path in sorted(pkg.parent.rglob("*.py")):
            parts = list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            modules[".".join(parts)] = path
    for folder in ("tests", "tests/bag_nodes", "tests/nodes"):
        for path in sorted((root / folder).glob("*.py")):
            modules.setdefault(path.stem, path)
    return modules


@functools.cache
def _parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


def _package_of(path: Path, modules: dict[str, Path]) -> str:
    """The package a module's relative imports start from ("" outside the project's)."""
    name = _names_by_path(tuple(modules.items())).get(path)
    if name is None:
        return ""
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


@functools.cache
def _names_by_path(items: tuple[tuple[str, Path], ...]) -> dict[Path, str]:
    return {path: name for name, path in items}


def _imported(
    node: ast.Import | ast.ImportFrom, package: str, modules: dict[str, Path]
) -> list[str]:
    """The dotted module names an import statement loads."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    base = node.module or ""
    if node.level:
        parts = package.split(".") if package else []
        parts = parts[: len(parts) - (node.level - 1)] if node.level > 1 else parts
        base = ".".join([*parts, base] if base else parts)
    names = [base] if base else []
    for alias in node.names:
        sub = f"{base}.{alias.name}" if base else alias.name
        if sub in modules:
            names.append(sub)
    return names


def _is_type_checking(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return isinstance(node, ast.If) and (
        (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
        or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")
    )


def _module_level_imports(tree: ast.Module, package: str, modules: dict[str, Path]) -> list[str]:
    """Imports that run when the module is imported (not those inside functions)."""
    out: list[str] = []

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                continue
            if _is_type_checking(child):
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                out.extend(_imported(child, package, modules))
            visit(child)

    visit(tree)
    return out


def _with_parents(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts) + 1)]


def ros_imports_of(names: list[str], root: Path = ROOT) -> list[str]:
    """The ROS packages ``names`` load (top-level names), following project modules'
    module-level imports."""
    found: set[str] = set()
    for name in set(names):
        found.update(_ros_imports_of_one(name, root))
    return sorted(found)


@functools.cache
def _ros_imports_of_one(name: str, root: Path) -> frozenset[str]:
    modules = project_modules(root)
    seen: set[str] = set()
    found: set[str] = set()
    todo = [name]
    while todo:
        for full in _with_parents(todo.pop()):
            if full in seen:
                continue
            seen.add(full)
            if is_ros_module(full):
                found.add(full.split(".")[0])
            path = modules.get(full)
            if path is not None:
                todo.extend(_imports_of_module(path, root))
    return frozenset(found)


@functools.cache
def _imports_of_module(path: Path, root: Path) -> tuple[str, ...]:
    modules = project_modules(root)
    return tuple(_module_level_imports(_parse(path), _package_of(path, modules), modules))


# --------------------------------------------------------------------------- test functions
@dataclass
class Evidence:
    """What a test does that decides its tier, with where it was seen."""

    ros: list[str] = field(default_factory=list)
    process: list[str] = field(default_factory=list)


def _is_fixture(node: ast.FunctionDef | ast.AsyncFunctionDef) -> tuple[bool, bool]:
    """(is a pytest fixture, is autouse)."""
    for dec in node.decorator_list:
        target = dec.func if isinstance(dec, ast.Call) else dec
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name == "fixture":
            autouse = isinstance(dec, ast.Call) and any(
                k.arg == "autouse" and isinstance(k.value, ast.Constant) and k.value.value
                for k in dec.keywords
            )
            return True, autouse
    return False, False


def _params(node: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    args = node.args
    return [a.arg for a in (*args.posonlyargs, *args.args, *args.kwonlyargs)]


def _function_evidence(
    node: ast.AST,
    where: str,
    package: str,
    modules: dict[str, Path],
    local: dict[str, ast.AST],
    done: set[str],
    ev: Evidence,
) -> None:
    imports: list[str] = []
    for sub in ast.walk(node):
        if isinstance(sub, (ast.Import, ast.ImportFrom)):
            imports.extend(_imported(sub, package, modules))
        elif isinstance(sub, ast.Call):
            func = sub.func
            if (
                isinstance(func, ast.Attribute)
                and func.attr == "importorskip"
                and sub.args
                and isinstance(sub.args[0], ast.Constant)
            ):
                imports.append(str(sub.args[0].value))
        if isinstance(sub, (ast.Name, ast.Attribute)):
            name = sub.id if isinstance(sub, ast.Name) else sub.attr
            if name in ROS_NAMES:
                ev.ros.append(f"{where} uses {name}")
            if name in PROCESS_NAMES:
                ev.process.append(f"{where} uses {name}")
            if isinstance(sub, ast.Name) and name in local and name not in done:
                done.add(name)
                _function_evidence(local[name], name, package, modules, local, done, ev)
    ros = ros_imports_of(imports)
    if ros:
        ev.ros.append(f"{where} imports {', '.join(ros)}")
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
        for param in _params(node):
            if param in ROS_FIXTURES:
                ev.ros.append(f"{where} takes the fixture {param}")
            if param in PROCESS_NAMES:
                ev.process.append(f"{where} takes the fixture {param}")
            if param in local and param not in done:
                done.add(param)
                _function_evidence(local[param], param, package, modules, local, done, ev)


def evidence(path: Path, qualname: str) -> Evidence:
    """What the test ``qualname`` (``test_x`` or ``TestClass.test_x``) of ``path`` does."""
    return _evidence(Path(path).resolve(), qualname)


@functools.cache
def _evidence(path: Path, qualname: str) -> Evidence:
    modules = project_modules()
    tree = _parse(path)
    package = _package_of(path, modules)
    ev = Evidence()
    ros = ros_imports_of(_module_level_imports(tree, package, modules))
    if ros:
        ev.ros.append(f"the module imports {', '.join(ros)}")
    local: dict[str, ast.AST] = {}
    autouse: list[str] = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            local[node.name] = node
            if _is_fixture(node)[1]:
                autouse.append(node.name)
    scope: list[ast.stmt] = tree.body
    *classes, name = qualname.split(".")
    for cls in classes:
        found = next((n for n in scope if isinstance(n, ast.ClassDef) and n.name == cls), None)
        if found is None:
            return ev
        scope = found.body
        for node in scope:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _is_fixture(node)[1]:
                local[node.name] = node
                autouse.append(node.name)
    test = next(
        (
            n
            for n in scope
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.name == name
        ),
        None,
    )
    done = {name}
    if test is not None:
        _function_evidence(test, name, package, modules, local, done, ev)
    for fixture in autouse:
        if fixture not in done:
            done.add(fixture)
            _function_evidence(local[fixture], fixture, package, modules, local, done, ev)
    return ev


def check(path: Path, qualname: str, tiers: set[str]) -> str | None:
    """Why the tier markers ``tiers`` do not fit the test, or None when they do."""
    if len(tiers) != 1:
        return f"needs exactly one tier marker of {TIERS}, has {sorted(tiers)}"
    (tier,) = tiers
    if tier == "graph":
        return None
    ev = evidence(path, qualname)
    if ev.process:
        return f"is marked {tier} but starts processes ({_join(ev.process)}): mark it graph"
    if tier == "unit" and ev.ros:
        return f"is marked unit but uses ROS ({_join(ev.ros)}): mark it ros or graph"
    return None


def _join(items: list[str]) -> str:
    return "; ".join(dict.fromkeys(items))
