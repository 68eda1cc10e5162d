"""Graph descriptions: which nodes to run, with which parameters, names and remappings.

A description is a YAML file (``ros2_ws/graphs/<name>.yaml``)::

    description: free text (optional)
    namespace: ""                 # optional, applied to every node
    parameters:                   # optional, applied to every node (before its own)
      - use_sim_time: false       # inline dict -> -p name:=value
      - common.yaml               # file -> --params-file
    nodes:
      - name: gripper_sim                      # node name (-r __node:=...)
        package: gripper_sim                   # where install/<pkg>/lib/<pkg>/<exe> lives
        executable: gripper_sim                # console script, or a path (see below)
        plugin: gripper_sim.sim_node:GripperSimNode   # for --composed
        namespace: sim                         # optional; relative to the graph namespace
        parameters: [sim.yaml, {rate_hz: 1000.0}]
        remappings: {gripper/command: /cmd}    # -r from:=to
        required: true                         # default true
        args: []                               # extra command-line arguments

A bare list of nodes is accepted too. ``executable`` containing a ``/`` is a path relative
to the description's directory; a ``.py`` path is run with the current Python interpreter.
``plugin`` is ``module:Class`` or ``path/to/file.py:Class`` (relative to the description).
Parameter files are looked up relative to the description's directory, its sibling
``params/`` directory, the repository's ``ros2_ws/params`` and
``share/grasp_bringup/params`` under each ``AMENT_PREFIX_PATH`` entry.

This module imports no ROS: loading and validating a description is plain Python.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

TOP_KEYS = {"description", "namespace", "parameters", "nodes"}
NODE_KEYS = {
    "name",
    "package",
    "executable",
    "plugin",
    "namespace",
    "parameters",
    "remappings",
    "required",
    "args",
}
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_NS_TOKEN_RE = re.compile(r"^[A-Za-z_~][A-Za-z0-9_]*$")
_MODULE_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


class GraphError(ValueError):
    """A graph description (or a command-line override of it) that cannot be run."""


# --------------------------------------------------------------------------- search paths
def _ament_prefixes() -> list[Path]:
    return [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]


def _repo_dir(kind: str) -> Path | None:
    """``ros2_ws/<kind>`` of the source tree holding this module, if there is one."""
    for parent in Path(__file__).resolve().parents:
        candidate = parent / "ros2_ws" / kind
        if candidate.is_dir():
            return candidate
    return None


def graph_search_path() -> list[Path]:
    """Directories searched for a graph given by name, in order."""
    dirs = [Path(p) for p in os.environ.get("GRASP_GRAPH_PATH", "").split(os.pathsep) if p]
    dirs.append(Path.cwd() / "ros2_ws" / "graphs")
    repo = _repo_dir("graphs")
    if repo is not None:
        dirs.append(repo)
    dirs += [p / "share" / "grasp_bringup" / "graphs" for p in _ament_prefixes()]
    unique: list[Path] = []
    for d in dirs:
        if d not in unique:
            unique.append(d)
    return unique


def find_graph(path_or_name: str | os.PathLike[str]) -> Path:
    """Find the description file for a path, or for a name searched in :func:`graph_search_path`."""
    text = os.fspath(path_or_name)
    as_path = Path(text).expanduser()
    if as_path.is_file():
        return as_path.resolve()
    if os.sep in text or text.endswith((".yaml", ".yml")):
        raise GraphError(f"graph description '{text}' not found")
    searched = graph_search_path()
    for d in searched:
        for candidate in (d / f"{text}.yaml", d / f"{text}.yml", d / text):
            if candidate.is_file():
                return candidate.resolve()
    looked = ", ".join(str(d) for d in searched) or "(no directories)"
    raise GraphError(f"graph '{text}' not found; looked in: {looked}")


def list_graphs() -> list[tuple[str, Path]]:
    """``(name, path)`` of every description on the search path (first one wins)."""
    found: dict[str, Path] = {}
    for d in graph_search_path():
        if d.is_dir():
            for f in sorted(d.glob("*.yaml")):
                found.setdefault(f.stem, f)
    return sorted(found.items())


def param_search_dirs(base_dir: Path) -> list[Path]:
    """Directories searched for a relative parameter-file name, in order."""
    dirs = [base_dir, base_dir.parent / "params"]
    repo = _repo_dir("params")
    if repo is not None:
        dirs.append(repo)
    dirs += [p / "share" / "grasp_bringup" / "params" for p in _ament_prefixes()]
    unique: list[Path] = []
    for d in dirs:
        if d not in unique:
            unique.append(d)
    return unique


def find_param_file(name: str, base_dir: Path, where: str) -> Path:
    """Resolve a parameter-file name and check that it is a readable YAML mapping."""
    path = Path(name).expanduser()
    candidates = [path] if path.is_absolute() else [d / path for d in param_search_dirs(base_dir)]
    for candidate in candidates:
        if candidate.is_file():
            _check_param_file(candidate, where)
            return candidate.resolve()
    looked = ", ".join(str(c.parent) for c in candidates)
    raise GraphError(f"{where}: parameter file '{name}' not found; looked in: {looked}")


def _check_param_file(path: Path, where: str) -> None:
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise GraphError(f"{where}: parameter file {path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict) or not data:
        raise GraphError(
            f"{where}: parameter file {path} must map node names "
            "(or /**) to {{ros__parameters: {{...}}}}"
        )


# --------------------------------------------------------------------------- the model
@dataclass(frozen=True)
class NodeSpec:
    """One node of a graph, with its parameter files and overrides resolved."""

    name: str
    executable: str
    package: str = ""
    plugin: str = ""
    namespace: str = ""
    parameters: tuple[Path | tuple[str, Any], ...] = ()
    remappings: tuple[tuple[str, str], ...] = ()
    required: bool = True
    args: tuple[str, ...] = ()
    base_dir: Path = field(default_factory=Path.cwd)

    @property
    def param_files(self) -> list[Path]:
        """The parameter files, in the order they are applied."""
        return [p for p in self.parameters if isinstance(p, Path)]

    @property
    def param_values(self) -> dict[str, Any]:
        """The single-parameter values (``-p``); later ones win."""
        return dict(p for p in self.parameters if not isinstance(p, Path))

    def ros_args(self, graph_namespace: str = "") -> list[str]:
        """Build the ``--ros-args ...`` section: name, namespace, parameters, remappings."""
        out = ["--ros-args", "-r", f"__node:={self.name}"]
        ns = join_namespace(graph_namespace, self.namespace)
        if ns != "/":
            out += ["-r", f"__ns:={ns}"]
        for source in self.parameters:  # in order: rcl lets a later source win
            if isinstance(source, Path):
                out += ["--params-file", str(source)]
            else:
                out += ["-p", f"{source[0]}:={yaml_value(source[1])}"]
        for src, dst in self.remappings:
            out += ["-r", f"{src}:={dst}"]
        return out

    def cli_args(self, graph_namespace: str = "") -> list[str]:
        """All arguments after the executable: ``args`` then the ROS section."""
        return [*self.args, *self.ros_args(graph_namespace)]


@dataclass(frozen=True)
class Graph:
    """A loaded, validated graph description."""

    name: str
    path: Path | None
    nodes: tuple[NodeSpec, ...]
    namespace: str = ""
    description: str = ""

    @classmethod
    def load(cls, path_or_name: str | os.PathLike[str]) -> Graph:
        """Load and validate a description given by path or by name (raises GraphError)."""
        path = find_graph(path_or_name)
        try:
            data = yaml.safe_load(path.read_text())
        except OSError as exc:
            raise GraphError(f"cannot read graph description {path}: {exc}") from None
        except yaml.YAMLError as exc:
            raise GraphError(f"graph description {path} is not valid YAML: {exc}") from None
        return cls.from_dict(data, name=path.stem, base_dir=path.parent, path=path)

    @classmethod
    def from_dict(
        cls, data: Any, name: str = "graph", base_dir: Path | None = None, path: Path | None = None
    ) -> Graph:
        """Build a graph from parsed YAML (a mapping with ``nodes``, or a list of nodes)."""
        base = (base_dir or Path.cwd()).resolve()
        where = f"graph '{name}'"
        if isinstance(data, list):
            data = {"nodes": data}
        if not isinstance(data, dict):
            raise GraphError(f"{where}: expected a mapping with 'nodes' or a list of nodes")
        _no_unknown_keys(data, TOP_KEYS, where)
        namespace = _namespace(data.get("namespace", ""), where)
        common = _parameters(data.get("parameters", []), base, where)
        raw_nodes = data.get("nodes")
        if not isinstance(raw_nodes, list) or not raw_nodes:
            raise GraphError(f"{where}: 'nodes' must be a non-empty list")
        nodes: list[NodeSpec] = []
        for index, raw in enumerate(raw_nodes):
            node = _node(raw, index, base, where)
            nodes.append(replace(node, parameters=common + node.parameters))
        names = [n.name for n in nodes]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise GraphError(f"{where}: node names must be unique; repeated: {', '.join(dupes)}")
        description = data.get("description", "")
        if not isinstance(description, str):
            raise GraphError(f"{where}: 'description' must be a string")
        return cls(
            name=name, path=path, nodes=tuple(nodes), namespace=namespace, description=description
        )

    def node(self, name: str) -> NodeSpec:
        """Return the node called ``name`` (raises GraphError naming the known nodes)."""
        for n in self.nodes:
            if n.name == name:
                return n
        known = ", ".join(n.name for n in self.nodes)
        raise GraphError(f"graph '{self.name}' has no node '{name}'; nodes: {known}")

    def with_overrides(
        self,
        namespace: str | None = None,
        only: Sequence[str] = (),
        param_files: Iterable[tuple[str, str]] = (),
        sets: Iterable[tuple[str, str, str]] = (),
    ) -> Graph:
        """Return a copy with command-line overrides applied.

        ``param_files`` are ``(node, file)``; ``sets`` are ``(node, param, yaml_text)``;
        node ``*`` means every node. Parameter sources apply in order, later ones winning
        (rcl's rule): graph-level entries, the node's own, ``param_files``, ``sets``.
        """
        for node in only:
            self.node(node)
        nodes = {n.name: n for n in self.nodes}
        base = self.path.parent if self.path is not None else Path.cwd()
        for node, file in param_files:
            where = f"--param-file {node}={file}"
            local = Path(file).expanduser()
            f = find_param_file(str(local.resolve()) if local.is_file() else file, base, where)
            for target in self._targets(node):
                nodes[target] = replace(nodes[target], parameters=(*nodes[target].parameters, f))
        for node, param, text in sets:
            if not param:
                raise GraphError(f"--set {node}.{param}=...: empty parameter name")
            value = parse_value(text)
            for target in self._targets(node):
                nodes[target] = replace(
                    nodes[target], parameters=(*nodes[target].parameters, (param, value))
                )
        selected = tuple(nodes[n.name] for n in self.nodes if not only or n.name in only)
        ns = self.namespace if namespace is None else _namespace(namespace, "--namespace")
        return replace(self, nodes=selected, namespace=ns)

    def _targets(self, node: str) -> list[str]:
        if node == "*":
            return [n.name for n in self.nodes]
        return [self.node(node).name]


# --------------------------------------------------------------------------- helpers
def join_namespace(outer: str, inner: str) -> str:
    """Return the effective namespace: ``inner`` if absolute, else ``outer/inner``.

    The result is '/' if it would be empty.
    """
    if inner.startswith("/"):
        return "/" + inner.strip("/") if inner.strip("/") else "/"
    parts = [p for p in (outer.strip("/"), inner.strip("/")) if p]
    return "/" + "/".join(parts)


def yaml_value(value: Any) -> str:
    """``value`` as YAML flow text for ``-p name:=value`` (types survive rcl's parsing)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=1 << 20).strip()
    if text.endswith("\n..."):
        text = text[: -len("\n...")]
    return text.removesuffix("...").strip()


def parse_value(text: str) -> Any:
    """Parse a ``--set`` value as YAML (``1`` int, ``1.0`` float, ``true`` bool, else string)."""
    try:
        return yaml.safe_load(text) if text.strip() else ""
    except yaml.YAMLError:
        return text


def resolve_executable(node: NodeSpec) -> list[str]:
    """Return the command prefix that starts ``node`` (raises GraphError when not found).

    Looks in ``<prefix>/lib/<package>/<executable>`` for each ``AMENT_PREFIX_PATH`` entry
    (colcon's ``install/<pkg>``), then ``PATH``, then beside ``sys.executable``.
    """
    exe = node.executable
    if "/" in exe:
        path = (node.base_dir / exe).resolve()
        if not path.is_file():
            raise GraphError(f"node '{node.name}': executable {path} not found")
        if path.suffix == ".py":
            return [sys.executable, str(path)]
        if not os.access(path, os.X_OK):
            raise GraphError(f"node '{node.name}': {path} is not executable")
        return [str(path)]
    looked: list[str] = []
    if node.package:
        for prefix in _ament_prefixes():
            candidate = prefix / "lib" / node.package / exe
            looked.append(str(candidate.parent))
            if candidate.is_file() and os.access(candidate, os.X_OK):
                return [str(candidate)]
    on_path = shutil.which(exe)
    looked.append("PATH")
    if on_path:
        return [on_path]
    sibling = Path(sys.executable).parent / exe
    looked.append(str(sibling.parent))
    if sibling.is_file() and os.access(sibling, os.X_OK):
        return [str(sibling)]
    pkg = f" of package '{node.package}'" if node.package else ""
    raise GraphError(
        f"node '{node.name}': executable '{exe}'{pkg} not found; looked in: " + ", ".join(looked)
    )


def _no_unknown_keys(data: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        raise GraphError(
            f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}"
        )


def _namespace(value: Any, where: str) -> str:
    if value is None:
        return ""
    if not isinstance(value, str):
        raise GraphError(f"{where}: namespace must be a string, got {value!r}")
    tokens = [t for t in value.strip("/").split("/") if t]
    bad = [t for t in tokens if not _NS_TOKEN_RE.match(t)]
    if bad or "//" in value:
        raise GraphError(f"{where}: invalid namespace {value!r}")
    return value


def _parameters(value: Any, base: Path, where: str) -> tuple[Path | tuple[str, Any], ...]:
    if value is None:
        return ()
    if isinstance(value, (str, dict)):
        value = [value]
    if not isinstance(value, list):
        raise GraphError(f"{where}: 'parameters' must be a list of file names and/or mappings")
    sources: list[Path | tuple[str, Any]] = []
    for item in value:
        if isinstance(item, str):
            sources.append(find_param_file(item, base, where))
        elif isinstance(item, dict):
            for key, v in item.items():
                if not isinstance(key, str) or not key:
                    raise GraphError(f"{where}: parameter names must be strings, got {key!r}")
                if isinstance(v, dict):
                    raise GraphError(
                        f"{where}: parameter '{key}': nested mappings are not "
                        "parameter values (use dotted names, e.g. 'a.b: 1')"
                    )
                sources.append((key, v))
        else:
            raise GraphError(
                f"{where}: 'parameters' entries must be file names or mappings, got {item!r}"
            )
    return tuple(sources)


def _node(raw: Any, index: int, base: Path, graph_where: str) -> NodeSpec:
    if not isinstance(raw, dict):
        raise GraphError(f"{graph_where}: node #{index + 1} must be a mapping, got {raw!r}")
    name = raw.get("name")
    where = f"{graph_where}, node '{name}'" if name else f"{graph_where}, node #{index + 1}"
    _no_unknown_keys(raw, NODE_KEYS, where)
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise GraphError(
            f"{where}: 'name' must be a ROS node name ([A-Za-z_][A-Za-z0-9_]*), got {name!r}"
        )
    executable = raw.get("executable")
    if not isinstance(executable, str) or not executable:
        raise GraphError(f"{where}: missing 'executable'")
    package = raw.get("package", "")
    if not isinstance(package, str):
        raise GraphError(f"{where}: 'package' must be a string")
    plugin = raw.get("plugin", "")
    if plugin:
        plugin = _plugin(plugin, base, where)
    remap = raw.get("remappings", {}) or {}
    if not isinstance(remap, dict) or not all(
        isinstance(k, str) and isinstance(v, str) and k and v for k, v in remap.items()
    ):
        raise GraphError(f"{where}: 'remappings' must map topic/service names to names")
    required = raw.get("required", True)
    if not isinstance(required, bool):
        raise GraphError(f"{where}: 'required' must be true or false, got {required!r}")
    args = raw.get("args", []) or []
    if (
        isinstance(args, str)
        or not isinstance(args, list)
        or not all(isinstance(a, (str, int, float)) for a in args)
    ):
        raise GraphError(f"{where}: 'args' must be a list of strings")
    return NodeSpec(
        name=name,
        executable=executable,
        package=package,
        plugin=plugin,
        namespace=_namespace(raw.get("namespace", ""), where),
        parameters=_parameters(raw.get("parameters", []), base, where),
        remappings=tuple(remap.items()),
        required=required,
        args=tuple(str(a) for a in args),
        base_dir=base,
    )


def _plugin(value: Any, base: Path, where: str) -> str:
    if not isinstance(value, str) or value.count(":") != 1:
        raise GraphError(
            f"{where}: 'plugin' must be 'module:Class' or 'file.py:Class', got {value!r}"
        )
    target, cls = value.split(":")
    if not _NAME_RE.match(cls):
        raise GraphError(f"{where}: plugin class {cls!r} is not a Python name")
    if target.endswith(".py"):
        path = (base / target).resolve()
        if not path.is_file():
            raise GraphError(f"{where}: plugin file {path} not found")
        return f"{path}:{cls}"
    if not _MODULE_RE.match(target):
        raise GraphError(f"{where}: plugin module {target!r} is not a Python module name")
    return value
