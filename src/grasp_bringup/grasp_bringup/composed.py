"""Composed mode: several nodes of a graph in one process and one executor.

Started by the graph runner as ``python -m grasp_bringup.composed '<json>'`` where the JSON
is ``{"nodes": [{"name": ..., "plugin": "module:Class" | "/path/file.py:Class",
"cli_args": [...]}, ...]}``. Each plugin class is a ``rclpy.node.Node`` subclass whose
``__init__(**kwargs)`` forwards to ``Node.__init__``; it is built with
``cli_args=[..., '--ros-args', '-r', '__node:=<name>', ...]`` so names, namespaces,
parameters and remappings apply per node, and all nodes are spun by
:func:`grasp_common.runtime.run_nodes`. A node entry with ``"required": false`` (the
Foxglove bridge of ``grasp_graph --composed --foxglove``) that fails to start is reported
on stderr and the other nodes run without it.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import json
import sys
from pathlib import Path
from typing import Any

from grasp_common.entry import exiting_on_stop_signals, stop_quietly_while_starting

PROG = "composed"


class PluginError(RuntimeError):
    """A plugin that cannot be imported or is not a node class."""


def load_plugin(plugin: str) -> type:
    """Load the class named by ``module:Class`` or ``/path/to/file.py:Class``."""
    target, _, cls_name = plugin.rpartition(":")
    if not target or not cls_name:
        raise PluginError(f"plugin {plugin!r} is not 'module:Class'")
    try:
        if target.endswith(".py"):
            path = Path(target)
            spec = importlib.util.spec_from_file_location(f"_graph_plugin_{path.stem}", path)
            if spec is None or spec.loader is None:
                raise PluginError(f"cannot import {path}")
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        else:
            module = importlib.import_module(target)
    except PluginError:
        raise
    except Exception as exc:  # any import-time failure of the plugin's module
        raise PluginError(f"cannot import {target!r}: {type(exc).__name__}: {exc}") from exc
    cls = getattr(module, cls_name, None)
    if not isinstance(cls, type):
        raise PluginError(f"{target!r} has no class {cls_name!r}")
    from rclpy.node import Node

    if not issubclass(cls, Node):
        raise PluginError(f"{plugin!r} is not a rclpy.node.Node subclass")
    return cls


def parse_spec(text: str) -> list[dict[str, Any]]:
    """Return the node list of a composed-mode JSON spec (raises ValueError)."""
    spec = json.loads(text)
    nodes = spec.get("nodes") if isinstance(spec, dict) else None
    if not isinstance(nodes, list) or not nodes:
        raise ValueError('spec must be {"nodes": [...]} with at least one node')
    for n in nodes:
        if not (
            isinstance(n, dict)
            and isinstance(n.get("name"), str)
            and isinstance(n.get("plugin"), str)
            and isinstance(n.get("cli_args"), list)
        ):
            raise ValueError(f"bad node entry {n!r}: needs name, plugin, cli_args")
    return nodes


def _optional(factory: Any, name: str) -> Any:
    """Build a node that is not required; on failure say why and return None.

    The other nodes run on without it.
    """
    try:
        return factory()
    except Exception as exc:  # any start-up failure of an optional node
        print(
            f"{PROG}: node '{name}' (not required) did not start: {exc}; the other nodes run on",
            file=sys.stderr,
        )
        return None


def main(argv: list[str] | None = None) -> int:
    """Build every node of the spec and spin them together; return the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0] in ("-h", "--help"):
        print(
            f"usage: python -m grasp_bringup.composed '<json spec>'\n\n{__doc__}",
            file=sys.stderr if argv[:1] != ["--help"] else sys.stdout,
        )
        return 0 if argv[:1] in (["-h"], ["--help"]) else 2
    try:
        nodes = parse_spec(argv[0])
    except ValueError as exc:
        print(f"{PROG}: bad spec: {exc}", file=sys.stderr)
        return 2
    with exiting_on_stop_signals(PROG):  # the imports: a stop meanwhile exits at once
        from grasp_common.params import ParameterError
        from grasp_common.runtime import check_ros_args, run_nodes

        factories = []
        for n in nodes:
            cli_args = [str(a) for a in n["cli_args"]]
            try:
                cls = load_plugin(n["plugin"])
                check_ros_args(cli_args)
            except (PluginError, ParameterError) as exc:
                print(f"{PROG}: node '{n['name']}': {exc}", file=sys.stderr)
                return 2
            factory = functools.partial(cls, cli_args=cli_args)
            if n.get("required", True) is False:
                factory = functools.partial(_optional, factory, n["name"])
            factories.append(factory)

    return run_nodes(factories, args=[], prog=PROG)


if __name__ == "__main__":
    sys.exit(stop_quietly_while_starting(PROG, main))
