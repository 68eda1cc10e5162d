"""``grasp_graph``: run a graph description, one process per node or all nodes composed.

Usage::

    grasp_graph sim_grasp                              # one process per node
    grasp_graph sim_grasp --composed                   # all nodes in one process
    grasp_graph sim_grasp --namespace left --set '*.use_sim_time=true'
    grasp_graph sim_grasp --param-file gripper_sim=my_sim.yaml --only gripper_sim
    grasp_graph sim_grasp --duration 20                # stop cleanly after 20 s
    grasp_graph sim_grasp --composed --record bags/run1 --record-zstd   # record an MCAP bag
    grasp_graph sim_grasp --composed --foxglove        # live view: Foxglove on ws://127.0.0.1:8765
    grasp_graph sim_grasp --dry-run                    # print the exact commands
    grasp_graph --list                                 # the graphs on the search path

Exit codes: 0 after a stop asked for (Ctrl-C, SIGTERM, ``--duration``), 1 when a required
node fails (the message names it and its exit code), 2 for a bad description or usage.

A process of the graph that dies by a signal or with an error (SIGKILL, a crash, or the
runner's own SIGKILL after the grace period) leaves Fast DDS shared-memory files in
/dev/shm; the runner removes those whose owner is gone (:mod:`grasp_bringup.shm`, only
files created since the graph started) and says how many.

Python API (used by tests and the demo)::

    graph = Graph.load("sim_grasp")
    with start_graph(graph, env=env, overrides={"sets": [("*", "use_sim_time", "false")]}) as g:
        g.pids                      # {node name: pid}
        g.output_lines["gripper_sim"].wait_for("some log text", timeout=10)
        g.alive()
    # leaving the block stops every process (SIGINT, SIGTERM, SIGKILL)

``extra_processes`` (a list of :class:`ProcessSpec`) starts further processes (a probe),
supervised and stopped together with the graph. ``recorders`` (e.g. from
:func:`recorder_process`) are started before the nodes and stopped after every other process
has exited, so a bag holds every message the nodes published::

    with start_graph("sim_grasp", composed=True,
                     recorders=[recorder_process("out/bag", compression="zstd")]) as g:
        ...
    # the bag out/bag is closed (summary and metadata.yaml written) once the block is left

:func:`with_foxglove` composes the Foxglove bridge with the nodes (``--composed
--foxglove``): it then takes the in-process hops directly, with no DDS reception for them.
:func:`foxglove_process` is the bridge as a process of its own (``--foxglove`` without
``--composed``, or beside a composed graph from Python)::

    graph = with_foxglove(Graph.load("sim_grasp"), port=8765)
    with start_graph(graph, composed=True) as g:
        ...
    with start_graph("sim_grasp", composed=True, extra_processes=[foxglove_process()]) as g:
        ...
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from grasp_bringup.graph import (
    Graph,
    GraphError,
    NodeSpec,
    join_namespace,
    list_graphs,
    resolve_executable,
)
from grasp_bringup.processes import (
    LineBuffer,
    LineSink,
    ManagedProcess,
    ProcessSpec,
    describe_exit,
    stop_all,
)
from grasp_bringup.shm import clean_stale, fastdds_files
from grasp_common.entry import releases_stop_signals

PROG = "grasp_graph"
COMPOSED = "composed"
RECORDER = "recorder"
FOXGLOVE = "foxglove_bridge"
FOXGLOVE_NICE = 10
DEFAULT_GRACE_S = 5.0
RECORD_COMPRESSIONS = ("none", "zstd", "lz4")

__all__ = [
    "FOXGLOVE",
    "FOXGLOVE_NICE",
    "RECORDER",
    "Graph",
    "GraphError",
    "GraphProcess",
    "ProcessSpec",
    "RecorderSpec",
    "build_processes",
    "foxglove_node",
    "foxglove_process",
    "main",
    "recorder_process",
    "start_graph",
    "with_bridge",
    "with_foxglove",
]


# --------------------------------------------------------------------------- commands
def node_command(node: NodeSpec, graph_namespace: str = "") -> list[str]:
    """Return the full command that runs ``node`` in its own process."""
    return [*resolve_executable(node), *node.cli_args(graph_namespace)]


def composed_command(graph: Graph) -> list[str]:
    """Return the command that runs every node of ``graph`` in one process."""
    missing = [n.name for n in graph.nodes if not n.plugin]
    if missing:
        raise GraphError(
            f"graph '{graph.name}': node(s) {', '.join(missing)} have no "
            "'plugin'; cannot run --composed"
        )
    spec = {
        "nodes": [
            {
                "name": n.name,
                "plugin": n.plugin,
                "cli_args": n.cli_args(graph.namespace),
                **({} if n.required else {"required": False}),
            }
            for n in graph.nodes
        ]
    }
    return [sys.executable, "-m", "grasp_bringup.composed", json.dumps(spec)]


def build_processes(graph: Graph, composed: bool = False) -> list[ProcessSpec]:
    """Return the processes that run ``graph`` (raises GraphError if an executable is missing)."""
    if composed:
        return [
            ProcessSpec(COMPOSED, composed_command(graph), required=True, holds_stop_signals=True)
        ]
    return [node_process(n, graph.namespace) for n in graph.nodes]


def node_process(node: NodeSpec, namespace: str = "") -> ProcessSpec:
    """Return the process spec that runs ``node`` on its own.

    Its stop signals are held while it starts when its executable is a
    :func:`grasp_common.entry.lazy_main`.
    """
    return ProcessSpec(
        node.name,
        node_command(node, namespace),
        required=node.required,
        holds_stop_signals=releases_stop_signals(node.executable),
    )


RECORDER_READY_TIMEOUT_S = 30.0


@dataclass(frozen=True)
class RecorderSpec(ProcessSpec):
    """A bag recorder process; :meth:`ready` once it has opened its bag and subscribed."""

    out_dir: str = ""

    def ready(self) -> bool:
        """Whether the bag file exists (the recorder subscribes right after creating it)."""
        return any(Path(self.out_dir).glob("*.mcap"))


def recorder_process(
    out_dir: str | os.PathLike[str],
    namespace: str = "",
    compression: str = "none",
    name: str = RECORDER,
    use_sim_time: bool = False,
    topics: Sequence[str] = (),
) -> RecorderSpec:
    """Return the bag recorder of a graph: ``grasp_bag record -o DIR --all`` as a process spec.

    It records every contract topic and every other topic that appears (``--all``), or only
    ``topics`` if given, in ``namespace`` (the graph's, so relative names resolve like the
    nodes'). Not
    required: a recorder that fails is reported and the graph keeps running. Pass it to
    :func:`start_graph` as one of its ``recorders``.

    With ``use_sim_time`` the log times follow the graph's ``/clock``.

    Raises
    ------
    GraphError
        ``out_dir`` exists and is not an empty directory, ``compression`` is unknown, or the
        ``grasp_bag`` executable is not installed.
    """
    if compression not in RECORD_COMPRESSIONS:
        raise GraphError(
            f"recording compression must be one of "
            f"{', '.join(RECORD_COMPRESSIONS)}, not {compression!r}"
        )
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise GraphError(f"cannot record to {out}: it exists and is not an empty directory")
    exe = resolve_executable(NodeSpec(name=name, executable="grasp_bag", package="grasp_bringup"))
    cmd = [*exe, "record", "-o", str(out), *(topics or ["--all"])]
    if compression != "none":
        cmd += ["--compression", compression]
    ros_args = []
    ns = join_namespace(namespace, "")
    if ns != "/":
        ros_args += ["-r", f"__ns:={ns}"]
    if use_sim_time:  # log times on the graph's /clock (a lockstep simulator's time)
        ros_args += ["-p", "use_sim_time:=true"]
    if ros_args:
        cmd += ["--ros-args", *ros_args]
    return RecorderSpec(name, cmd, required=False, out_dir=str(out))


def foxglove_node(
    port: int | None = None, host: str | None = None, nice: int = 0, name: str = FOXGLOVE
) -> NodeSpec:
    """Return the Foxglove bridge as a node of a graph (not required).

    It listens on ``host:port`` (None: the bridge's defaults) at niceness ``nice`` (0: composed with
    the nodes, where it must not lower theirs). Raises GraphError for a bad port or niceness.
    """
    if port is not None and not 0 <= port <= 65535:
        raise GraphError(f"Foxglove port must be in 0..65535, not {port}")
    if not 0 <= nice <= 19:
        raise GraphError(f"Foxglove bridge niceness must be in 0..19, not {nice}")
    params: list[tuple[str, Any]] = [("nice", int(nice))] if nice else []
    if host is not None:
        params.append(("host", host))
    if port is not None:
        params.append(("port", int(port)))
    return NodeSpec(
        name=name,
        executable=FOXGLOVE,
        package="grasp_bringup",
        plugin="grasp_bringup.foxglove_bridge:FoxgloveBridgeNode",
        parameters=tuple(params),
        required=False,
    )


def with_foxglove(
    graph: Graph, port: int | None = None, host: str | None = None, name: str = FOXGLOVE
) -> Graph:
    """Return ``graph`` with the Foxglove bridge as one more node (not required).

    This is for ``--composed``: in the nodes' process it takes their in-process hops through taps
    (no DDS reception for them, see :mod:`grasp_bringup.foxglove_bridge`); a bridge that cannot
    start is reported and the other nodes run on.
    """
    if any(n.name == name for n in graph.nodes):
        raise GraphError(f"graph '{graph.name}' already has a node '{name}'")
    return replace(graph, nodes=(*graph.nodes, foxglove_node(port, host, nice=0, name=name)))


def foxglove_process(
    namespace: str = "",
    port: int | None = None,
    host: str | None = None,
    nice: int = FOXGLOVE_NICE,
    name: str = FOXGLOVE,
) -> ProcessSpec:
    """Return the Foxglove bridge of a graph (``foxglove_bridge``) as a process spec.

    It runs in ``namespace`` (the graph's, so ``grasp/start`` resolves like the nodes'
    names) and listens on ``host:port`` (None: the bridge's defaults, 127.0.0.1:8765). Not
    required: a bridge that cannot start (the port is taken) is reported and the graph keeps
    running. Pass it to :func:`start_graph` as one of its ``extra_processes``. It runs at
    niceness ``nice`` (the bridge's ``nice`` parameter), so when the CPU is short the
    graph's nodes run first and the viewer lags.

    Its log times follow ``/clock`` while the graph publishes one (lockstep simulation).

    Raises
    ------
    GraphError
        ``port`` is outside 0..65535, ``nice`` outside 0..19, or the ``foxglove_bridge``
        executable is not installed.
    """
    return node_process(foxglove_node(port, host, nice=nice, name=name), namespace)


# --------------------------------------------------------------------------- running
class GraphProcess:
    """A running graph: its processes, their output, and a staged stop.

    Attributes
    ----------
    pids : dict[str, int]
        Process id per node name (one entry ``"composed"`` in composed mode), plus any
        extra processes.
    output_lines : dict[str, LineBuffer]
        Each process's recent output lines (stdout and stderr merged).
    failure : tuple[str, int] | None
        ``(name, exit code)`` of the required process that ended the graph, if any.
    recorders : tuple[str, ...]
        Names of the processes stopped last (bag recorders).
    """

    def __init__(
        self,
        graph: Graph,
        processes: Sequence[ManagedProcess],
        composed: bool,
        sink: LineSink | None = None,
        grace: float = DEFAULT_GRACE_S,
        recorders: Sequence[str] = (),
        shm_before: set[str] | None = None,
    ) -> None:
        self.graph = graph
        self._shm_before = fastdds_files() if shm_before is None else set(shm_before)
        self.shm_removed: list[str] = []
        self.recorders = tuple(recorders)
        self.grace = grace
        self.composed = composed
        self.processes = list(processes)
        self.pids = {p.name: p.pid for p in self.processes}
        self.output_lines: dict[str, LineBuffer] = {p.name: p.output for p in self.processes}
        self.failure: tuple[str, int] | None = None
        self.status: int | None = None
        self.exit_codes: dict[str, int] = {}
        self._sink = sink
        self._reported: set[str] = set()
        self._stopped = False
        self._lock = threading.Lock()

    def output(self, name: str) -> list[str]:
        """Return a snapshot of one process's output lines."""
        return self.output_lines[name].lines()

    def alive(self, name: str | None = None) -> bool:
        """Whether process ``name`` (default: every process) is still running."""
        if name is not None:
            return self._proc(name).alive()
        return all(p.alive() for p in self.processes)

    def returncode(self, name: str) -> int | None:
        """Return the exit code of process ``name`` (None while it runs)."""
        return self._proc(name).returncode

    def poll(self) -> int | None:
        """Check for exits; the graph's exit status once it has ended, else None.

        A required process that exits ends the graph (status 1 if it failed, 0 if it
        exited with code 0); the others are stopped. A process that is not required is
        reported and the graph keeps running; when no process is left the status is 0 if
        all exited with code 0, else 1. After :meth:`stop` the status is 0 (a stop asked for)
        unless the graph had already ended.
        """
        if self.status is not None:
            return self.status
        for p in self.processes:
            code = p.returncode
            if code is None or p.name in self._reported:
                continue
            self._reported.add(p.name)
            if code != 0:
                self.clean_shm(f"'{p.name}' ({describe_exit(code)})")
            if p.required:
                if code != 0:
                    self.failure = (p.name, code)
                    self._say(
                        f"required node '{p.name}' exited with {describe_exit(code)}; "
                        "stopping the graph"
                    )
                else:
                    self._say(f"required node '{p.name}' exited with code 0; stopping the graph")
                self.status = 1 if code != 0 else 0
                self.stop()
                return self.status
            self._say(
                f"node '{p.name}' exited with {describe_exit(code)} "
                "(not required; the graph keeps running)"
            )
        if all(p.returncode is not None for p in self.processes):
            self.status = 0 if all(p.returncode == 0 for p in self.processes) else 1
            self.stop()
            return self.status
        return None

    def wait(self, timeout: float | None = None, interval: float = 0.05) -> int | None:
        """Wait until the graph ends by itself; its status (see :meth:`poll`) or None."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            status = self.poll()
            if status is not None:
                return status
            if deadline is not None and time.monotonic() >= deadline:
                return None
            time.sleep(interval)

    def stop(
        self, timeout: float | None = None, abort: threading.Event | None = None
    ) -> dict[str, int]:
        """Stop every process and return the exit codes.

        SIGINT first, SIGTERM after ``timeout`` s (default: :attr:`grace`), then SIGKILL;
        the :attr:`recorders` get their SIGINT only once every other process has exited.
        """
        timeout = self.grace if timeout is None else timeout
        with self._lock:
            if self._stopped:
                return dict(self.exit_codes)
            self._stopped = True
            if self.status is None:
                self.status = 0
        first = [p for p in self.processes if p.name not in self.recorders]
        last = [p for p in self.processes if p.name in self.recorders]
        codes = stop_all(first, grace=timeout, abort=abort)
        codes.update(stop_all(last, grace=timeout, abort=abort))
        self.exit_codes = {p.name: codes[p.name] for p in self.processes}
        failed = [n for n, c in self.exit_codes.items() if c != 0]
        if failed:
            self.clean_shm(
                ", ".join(f"'{n}' ({describe_exit(self.exit_codes[n])})" for n in failed)
            )
        return dict(self.exit_codes)

    def clean_shm(self, who: str = "the graph") -> list[str]:
        """Remove the Fast DDS shared-memory files whose owner is gone; return the names removed.

        Only files created since the graph started whose owner is gone (a process killed or crashed)
        are removed.
        """
        try:
            removed = clean_stale(only=fastdds_files() - self._shm_before, wait=True)
        except OSError as exc:  # /dev/shm unreadable: nothing to do
            self._say(f"cannot check /dev/shm for Fast DDS files: {exc}")
            return []
        if removed:
            self.shm_removed.extend(removed)
            self._say(
                f"removed {len(removed)} Fast DDS shared-memory file(s) in /dev/shm left by {who}"
            )
        return removed

    def __enter__(self) -> GraphProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _proc(self, name: str) -> ManagedProcess:
        for p in self.processes:
            if p.name == name:
                return p
        raise KeyError(f"no process '{name}'; processes: {', '.join(self.pids)}")

    def _say(self, text: str) -> None:
        if self._sink is not None:
            self._sink(PROG, text)


def start_graph(
    graph: Graph | str,
    composed: bool = False,
    env: Mapping[str, str] | None = None,
    overrides: Mapping[str, Any] | None = None,
    extra_processes: Sequence[ProcessSpec] = (),
    sink: LineSink | None = None,
    buffer_lines: int = 5000,
    grace: float = DEFAULT_GRACE_S,
    recorders: Sequence[ProcessSpec] = (),
) -> GraphProcess:
    """Start ``graph`` and return its handle.

    Parameters
    ----------
    graph : Graph or str
        A loaded graph, or a path or name for :meth:`Graph.load`.
    composed : bool
        All nodes in one process instead of one process per node.
    env : mapping, optional
        Environment of the children (default: this process's); PYTHONUNBUFFERED=1 is added.
    overrides : mapping, optional
        Keyword arguments of :meth:`Graph.with_overrides`: ``namespace``, ``only``,
        ``param_files`` [(node, file)], ``sets`` [(node, param, yaml text)].
    extra_processes : sequence of ProcessSpec
        Further processes (a recorder, a probe) started after the nodes and stopped with
        them; ``required=False`` ones may end without ending the graph.
    sink : callable(name, line), optional
        Called from reader threads with every output line (the CLI prints ``[name] line``).
    grace : float
        Seconds between SIGINT and SIGTERM when the graph is stopped.
    recorders : sequence of ProcessSpec
        Processes started before the nodes and stopped after all others (see
        :func:`recorder_process`), so they see the graph from its first to its last message.
        The nodes start once every :class:`RecorderSpec` is :meth:`~RecorderSpec.ready` (at
        most ``RECORDER_READY_TIMEOUT_S``; one that exits or is late is reported to ``sink``).
    """
    if not isinstance(graph, Graph):
        graph = Graph.load(graph)
    if overrides:
        graph = graph.with_overrides(**overrides)
    specs = [*recorders, *build_processes(graph, composed), *extra_processes]
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise GraphError(f"process names must be unique: {', '.join(names)}")
    child_env = dict(os.environ if env is None else env)
    child_env["PYTHONUNBUFFERED"] = "1"
    shm_before = fastdds_files()
    started: list[ManagedProcess] = []
    try:
        for spec in specs:
            started.append(
                ManagedProcess(spec, env=child_env, sink=sink, buffer_lines=buffer_lines)
            )
            if len(started) == len(recorders):
                _wait_until_ready(started, sink)
    except OSError as exc:
        stop_all(started, grace=2.0)
        raise GraphError(f"cannot start {spec.name}: {exc}") from None
    return GraphProcess(
        graph,
        started,
        composed,
        sink=sink,
        grace=grace,
        recorders=[r.name for r in recorders],
        shm_before=shm_before,
    )


def _wait_until_ready(procs: Sequence[ManagedProcess], sink: LineSink | None) -> None:
    """Wait until each recorder has opened its bag, exited, or RECORDER_READY_TIMEOUT_S."""
    deadline = time.monotonic() + RECORDER_READY_TIMEOUT_S
    waiting = [p for p in procs if isinstance(p.spec, RecorderSpec)]
    while waiting and time.monotonic() < deadline:
        waiting = [p for p in waiting if p.alive() and not p.spec.ready()]
        time.sleep(0.02)
    for p in waiting:
        if sink is not None:
            sink(
                PROG,
                f"recorder '{p.name}' not ready after {RECORDER_READY_TIMEOUT_S:g} s; "
                "starting the nodes anyway",
            )


# --------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    """Build the command-line parser (further options, e.g. recording, plug in here)."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run a graph description: every node in its own process (default) "
        "or all nodes composed in one process.",
        epilog="GRAPH is a path or a name searched in $GRASP_GRAPH_PATH, ./ros2_ws/graphs, "
        "the source tree's ros2_ws/graphs and share/grasp_bringup/graphs under "
        "AMENT_PREFIX_PATH.\nExit codes: 0 stopped on request or after --duration, "
        "1 a required node failed, 2 bad description or usage.",
    )
    parser.add_argument("graph", nargs="?", metavar="GRAPH", help="graph description")
    parser.add_argument(
        "--composed",
        action="store_true",
        help="run all nodes in one process (uses each node's 'plugin')",
    )
    parser.add_argument(
        "--namespace", metavar="NS", help="namespace of the graph (replaces the description's)"
    )
    parser.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="NODE.PARAM=VALUE",
        help="set a parameter (VALUE is YAML; NODE '*' = every node)",
    )
    parser.add_argument(
        "--param-file",
        dest="param_files",
        action="append",
        default=[],
        metavar="NODE=FILE",
        help="add a parameter file to a node ('*' = all)",
    )
    parser.add_argument(
        "--only",
        action="append",
        nargs="+",
        default=[],
        metavar="NODE",
        help="run only these nodes",
    )
    parser.add_argument(
        "--duration", type=_positive_float, metavar="S", help="stop cleanly after S seconds"
    )
    parser.add_argument(
        "--grace",
        type=_positive_float,
        default=DEFAULT_GRACE_S,
        metavar="S",
        help=f"SIGINT-to-SIGTERM grace period (default {DEFAULT_GRACE_S:g} s)",
    )
    parser.add_argument(
        "--record",
        metavar="DIR",
        help="record every topic to a new rosbag2 MCAP bag DIR (the recorder "
        "starts before the nodes and stops after them)",
    )
    parser.add_argument(
        "--record-zstd", action="store_true", help="zstd-compress the recorded bag's chunks"
    )
    parser.add_argument(
        "--foxglove",
        action="store_true",
        help="also run the Foxglove bridge, a WebSocket server for the "
        "Foxglove app, ws://127.0.0.1:8765 by default (with --composed "
        "composed with the nodes, else its own process)",
    )
    parser.add_argument(
        "--foxglove-port",
        type=int,
        metavar="PORT",
        help="TCP port of the Foxglove bridge (with --foxglove; default 8765)",
    )
    parser.add_argument(
        "--list",
        action="store_true",
        help="list the graph's nodes (or, without GRAPH, the known graphs)",
    )
    parser.add_argument("--dry-run", action="store_true", help="print the commands and exit")
    return parser


def extra_processes_from_args(args: argparse.Namespace, graph: Graph) -> list[ProcessSpec]:
    """Return processes that command-line options add beside the nodes: the ``--record`` recorder.

    They are passed to :func:`start_graph` as ``recorders`` (started first, stopped last).
    Raises GraphError for a bad combination or an unusable bag directory.
    """
    if args.record is None:
        if args.record_zstd:
            raise GraphError("--record-zstd needs --record DIR")
        return []
    return [
        recorder_process(
            args.record, graph.namespace, compression="zstd" if args.record_zstd else "none"
        )
    ]


def with_bridge(
    graph: Graph, composed: bool, port: int | None = None
) -> tuple[Graph, list[ProcessSpec]]:
    """Return ``graph`` and the extra processes that run the Foxglove bridge with it.

    Composed, the bridge is one more node of the nodes' process (:func:`with_foxglove`) and
    there is no extra process; one process per node, it is a process of its own
    (:func:`foxglove_process`, in the graph's namespace). Raises GraphError for a bad port.
    """
    if composed:
        return with_foxglove(graph, port=port), []
    return graph, [foxglove_process(graph.namespace, port=port)]


def foxglove_from_args(args: argparse.Namespace, graph: Graph) -> tuple[Graph, list[ProcessSpec]]:
    """Return ``graph`` with the ``--foxglove`` bridge (:func:`with_bridge`), if asked for.

    Raises GraphError for ``--foxglove-port`` without ``--foxglove`` or a bad port.
    """
    if not args.foxglove:
        if args.foxglove_port is not None:
            raise GraphError("--foxglove-port needs --foxglove")
        return graph, []
    return with_bridge(graph, args.composed, args.foxglove_port)


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """Return the :meth:`Graph.with_overrides` arguments of the command line (raises GraphError)."""
    sets = []
    for item in args.sets:
        target, eq, value = item.partition("=")
        node, dot, param = target.partition(".")
        if not eq or not dot or not node or not param:
            raise GraphError(f"--set {item!r}: expected NODE.PARAM=VALUE")
        sets.append((node, param, value))
    files = []
    for item in args.param_files:
        node, eq, file = item.partition("=")
        if not eq or not node or not file:
            raise GraphError(f"--param-file {item!r}: expected NODE=FILE")
        files.append((node, file))
    only = [n for group in args.only for n in group]
    return {"namespace": args.namespace, "only": only, "param_files": files, "sets": sets}


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


class _Printer:
    """Prints ``[name] line`` for every output line, one line at a time."""

    def __init__(self, stream=None) -> None:
        self._stream = stream or sys.stdout
        self._lock = threading.Lock()

    def __call__(self, name: str, line: str) -> None:
        with self._lock:
            try:
                self._stream.write(f"[{name}] {line}\n")
                self._stream.flush()
            except BrokenPipeError:
                # the reader went away (e.g. `| head`): keep running the graph, print nothing
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, self._stream.fileno())
                os.close(devnull)


def _print_list(graph: Graph) -> None:
    print(f"graph '{graph.name}' ({graph.path}): {len(graph.nodes)} node(s)")
    if graph.description:
        print(f"  {graph.description.strip()}")
    for n in graph.nodes:
        try:
            where = " ".join(resolve_executable(n))
        except GraphError:
            where = "(executable not found)"
        flags = "" if n.required else " [not required]"
        print(
            f"  {n.name}{flags}: package {n.package or '-'}, executable {n.executable} "
            f"-> {where}, plugin {n.plugin or '-'}"
        )


def _pid_table(handle: GraphProcess, commands: Mapping[str, Sequence[str]]) -> str:
    width = max(len(n) for n in handle.pids)
    mode = "composed in one process" if handle.composed else "one process per node"
    rows = [
        f"graph '{handle.graph.name}': {len(handle.graph.nodes)} node(s), {mode}",
        f"  {'NAME':<{width}}  {'PID':>7}  COMMAND",
    ]
    for name, pid in handle.pids.items():
        cmd = shlex.join(commands[name])
        rows.append(f"  {name:<{width}}  {pid:>7}  {cmd if len(cmd) < 200 else cmd[:197] + '...'}")
    return "\n".join(rows)


def _supervise(
    handle: GraphProcess,
    specs: Sequence[ProcessSpec],
    args: argparse.Namespace,
    printer: _Printer,
    stop_requested: threading.Event,
    abort: threading.Event,
) -> int:
    """Print the PID table, then wait for a stop request, --duration or a node's exit."""
    printer(PROG, _pid_table(handle, {s.name: s.cmd for s in specs}))
    deadline = None if args.duration is None else time.monotonic() + args.duration
    while not stop_requested.is_set():
        if deadline is not None and time.monotonic() >= deadline:
            printer(PROG, f"--duration {args.duration:g} s elapsed; stopping")
            break
        status = handle.wait(timeout=0.1)
        if status is not None:
            return status
    if stop_requested.is_set():
        printer(PROG, "stop requested; sending SIGINT to every node")
    handle.stop(timeout=args.grace, abort=abort)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``grasp_graph`` console script; returns (and exits with) the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    code = _run(args, parser)
    if argv is None:
        sys.exit(code)
    return code


def _run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    if args.graph is None:
        if args.list:
            graphs = list_graphs()
            for name, path in graphs:
                print(f"{name}\t{path}")
            if not graphs:
                print(f"{PROG}: no graph descriptions found", file=sys.stderr)
            return 0
        parser.print_usage(sys.stderr)
        print(f"{PROG}: error: GRAPH is required (or use --list)", file=sys.stderr)
        return 2
    try:
        graph = Graph.load(args.graph).with_overrides(**overrides_from_args(args))
        if args.list:
            _print_list(graph)
            return 0
        recorders = extra_processes_from_args(args, graph)
        graph, bridges = foxglove_from_args(args, graph)
        specs = [*recorders, *build_processes(graph, args.composed), *bridges]
    except GraphError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    if args.dry_run:
        for spec in specs:
            print(f"# {spec.name}{'' if spec.required else ' (not required)'}")
            print(shlex.join(spec.cmd))
        return 0

    printer = _Printer()
    stop_requested = threading.Event()
    abort = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        if stop_requested.is_set():
            abort.set()  # a second Ctrl-C: do not wait out the grace period
        stop_requested.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            handle = start_graph(
                graph,
                composed=args.composed,
                recorders=recorders,
                extra_processes=bridges,
                sink=printer,
                grace=args.grace,
            )
        except GraphError as exc:
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            return 2
        try:
            status = _supervise(handle, specs, args, printer, stop_requested, abort)
        finally:
            handle.stop(timeout=args.grace, abort=abort)  # no-op after a clean stop
        codes = handle.exit_codes
        summary = ", ".join(f"{n} {describe_exit(c)}" for n, c in codes.items())
        printer(PROG, f"stopped ({summary})")
        if handle.failure is not None:
            name, code = handle.failure
            print(
                f"{PROG}: required node '{name}' failed with {describe_exit(code)}", file=sys.stderr
            )
        return status
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


if __name__ == "__main__":
    main()
