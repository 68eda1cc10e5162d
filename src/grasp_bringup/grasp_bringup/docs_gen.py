"""Render the generated parts of the documentation from the code.

``docs/interface.md`` carries the interface contract (:mod:`grasp_common.contract`: topic
and service names, types, QoS, rates, publishers; the QoS profiles of
:mod:`grasp_common.qos`), ``docs/parameters.md`` every node's declared parameters (the
nodes' ``PARAMS``, :class:`grasp_common.params.ParamSpec`), ``docs/foxglove.md`` the
bridge's. Each generated part sits between two marker comments::

    <!-- generated: contract -->
    ...
    <!-- end generated -->

and the prose around the markers is left as it is. Usage, from the repository root::

    .venv/bin/python -m grasp_bringup.docs_gen            # rewrite the generated parts
    .venv/bin/python -m grasp_bringup.docs_gen --check    # exit 1 if a file is out of date

No ROS graph is started; the node modules are only imported for their ``PARAMS``.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import re
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

COMMAND = "python -m grasp_bringup.docs_gen"

NODES: tuple[tuple[str, str, str], ...] = (
    # (executable, module, node class): every node class that declares PARAMS
    ("gripper_sim", "gripper_sim.sim_node", "GripperSimNode"),
    ("gripper_driver", "gripper_sim.driver_node", "GripperDriverNode"),
    ("fsr_driver", "fsr_driver.driver_node", "FsrDriverNode"),
    ("slip_sensor", "slip_sensor.sensor_node", "SlipSensorNode"),
    ("slip_filter", "slip_sensor.filter_node", "SlipFilterNode"),
    ("grasp_controller", "adaptive_grasp.controller_node", "GraspControllerNode"),
    ("grasp_supervisor", "adaptive_grasp.supervisor_node", "GraspSupervisorNode"),
    ("foxglove_bridge", "grasp_bringup.foxglove_bridge", "FoxgloveBridgeNode"),
)

FILES: dict[str, tuple[str, ...]] = {
    # file (relative to the repository root) -> the generated parts it must hold
    "docs/interface.md": ("contract",),
    "docs/parameters.md": ("parameters",),
    "docs/foxglove.md": ("parameters foxglove_bridge",),
}

MARKER = re.compile(
    r"(<!-- generated: (?P<name>[^>]*?) -->\n)(?P<body>.*?)"
    r"(<!-- end generated -->)",
    re.S,
)


class DocsError(RuntimeError):
    """A documentation file the generator cannot render (missing or unknown markers)."""


# ---------------------------------------------------------------------------- formatting


def _cell(text: object) -> str:
    """``text`` safe inside a Markdown table cell."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _number(value: float, integer: bool) -> str:
    if integer and float(value).is_integer():
        return str(int(value))
    return f"{value:g}"


def _range(spec) -> str:
    if spec.choices:
        return ", ".join(spec.choices)
    if spec.min is None and spec.max is None:
        return ""
    integer = isinstance(spec.default, int) and not isinstance(spec.default, bool)
    lo = "-inf" if spec.min is None else _number(spec.min, integer)
    hi = "inf" if spec.max is None else _number(spec.max, integer)
    return f"[{lo}, {hi}]"


def _rate(rate_hz: float | None) -> str:
    return "on change" if rate_hz is None else f"{rate_hz:g} Hz"


def _table(header: Sequence[str], rows: Iterable[Sequence[object]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return out


# ------------------------------------------------------------------------------ contract


def _policy(value) -> str:
    return value.name.lower().replace("_", " ")


def qos_rows() -> list[tuple[str, str, object, list[str]]]:
    """(QoS name, where it is defined, profile, what uses it) for every profile of the docs."""
    from adaptive_grasp import supervisor_node
    from grasp_common import contract, qos

    topics = (*contract.TOPICS, *contract.EXTRA_TOPICS)

    def users(key: str) -> list[str]:
        return [t.name for t in topics if t.qos == key]

    rows = []
    for key, profile in qos.BY_NAME.items():
        names = users(key)
        what = (
            f"{len(names)} topics: the streams"
            if len(names) > 6
            else ", ".join(f"`{n}`" for n in names)
        )
        rows.append((f"`{key}`", f"`grasp_common.qos.{_const(qos, profile)}`", profile, what))
    rows.append(
        (
            "reader of the streams",
            "`grasp_common.qos.SENSOR_DATA`",
            qos.SENSOR_DATA,
            "the graph's own readers of the `stream` topics (`grasp_common.qos.reader_for`)"
            " and the recorder: no acknowledgements at 1 kHz, no late repairs",
        )
    )
    rows.append(
        (
            "writer of `grasp/state`",
            "`grasp_common.qos.STATE_PUBLISHER`",
            qos.STATE_PUBLISHER,
            "the supervisor's state publisher: every transition reaches a reader that fell behind",
        )
    )
    rows.append(
        (
            "writer of `grasp/event`",
            "`adaptive_grasp.supervisor_node.EVENT_PUBLISHER`",
            supervisor_node.EVENT_PUBLISHER,
            "the supervisor's event publisher: the last transitions for late joiners",
        )
    )
    rows.append(
        (
            "services",
            "`grasp_common.qos.SERVICE`",
            qos.SERVICE,
            "every service of the graph: requests queued, responses kept until delivered",
        )
    )
    return rows


def _const(module, value) -> str:
    for name, candidate in vars(module).items():
        if candidate is value and name.isupper():
            return name
    raise DocsError(f"no constant of {module.__name__} holds {value!r}")


def contract_tables() -> str:
    """Generate the QoS, topic and service tables of docs/interface.md."""
    from grasp_common import contract

    listed = {id(t) for t in (*contract.TOPICS, *contract.EXTRA_TOPICS)}
    unlisted = [
        name
        for name, value in vars(contract).items()
        if isinstance(value, contract.Topic) and id(value) not in listed
    ]
    if unlisted:
        raise DocsError(
            f"grasp_common.contract defines topics in neither TOPICS nor EXTRA_TOPICS: {unlisted}"
        )

    out = ["### QoS profiles", ""]
    out += _table(
        ("QoS", "defined as", "reliability", "durability", "history", "used by"),
        (
            (
                name,
                where,
                _policy(p.reliability),
                _policy(p.durability),
                f"{_policy(p.history)} {p.depth}",
                what,
            )
            for name, where, p, what in qos_rows()
        ),
    )

    header = ("topic", "type", "rate", "QoS", "publisher", "fields, units")

    def topic_rows(topics):
        return (
            (f"`{t.name}`", t.type, _rate(t.rate_hz), f"`{t.qos}`", t.publisher, t.meaning)
            for t in topics
        )

    out += ["", "### Topics (`contract.TOPICS`)", ""]
    out += _table(header, topic_rows(contract.TOPICS))
    out += ["", "### Other topics (`contract.EXTRA_TOPICS`)", ""]
    out += _table(header, topic_rows(contract.EXTRA_TOPICS))
    out += ["", "### Services (`contract.SERVICES`)", ""]
    out += _table(
        ("service", "type", "QoS", "server", "meaning"),
        ((f"`{s.name}`", s.type, "services", s.server, s.meaning) for s in contract.SERVICES),
    )
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------- parameters


def node_params(module: str, cls: str) -> list:
    """Return the ``PARAMS`` of ``module.cls`` (imports the module, starts nothing)."""
    return list(getattr(importlib.import_module(module), cls).PARAMS)


def _node(exe: str) -> tuple[str, str, str]:
    for entry in NODES:
        if entry[0] == exe:
            return entry
    raise DocsError(f"no node '{exe}' in grasp_bringup.docs_gen.NODES")


def param_table(exe: str) -> str:
    """Generate the parameter table of one node."""
    _, module, cls = _node(exe)
    rows = []
    for spec in node_params(module, cls):
        ro = " (read-only)" if spec.read_only else ""
        rows.append(
            (
                f"`{spec.name}`",
                f"`{spec.default!r}`",
                _range(spec),
                spec.unit,
                f"{spec.description}{ro}",
            )
        )
    return (
        "\n".join(_table(("parameter", "default", "range / choices", "unit", "meaning"), rows))
        + "\n"
    )


def parameter_tables() -> str:
    """Generate a section per node: heading, parameter table."""
    out = []
    for exe, module, cls in NODES:
        out += [f"## `{exe}` (`{module}:{cls}`)", "", param_table(exe)]
    return "\n".join(out)


# ------------------------------------------------------------------------------- render


def block(name: str) -> str:
    """Generate the text of the part called ``name``."""
    renderers: dict[str, Callable[[], str]] = {
        "contract": contract_tables,
        "parameters": parameter_tables,
    }
    if name in renderers:
        return renderers[name]()
    kind, _, arg = name.partition(" ")
    if kind == "parameters" and arg:
        return param_table(arg)
    raise DocsError(f"unknown generated part '{name}'")


def render(text: str, path: str = "<text>", expected: Sequence[str] | None = None) -> str:
    """``text`` with every generated part rendered anew."""
    names = [m["name"] for m in MARKER.finditer(text)]
    if expected is not None and sorted(names) != sorted(expected):
        raise DocsError(
            f"{path}: expected the generated parts {list(expected)} between "
            f"'<!-- generated: NAME -->' and '<!-- end generated -->', found "
            f"{names}"
        )
    return MARKER.sub(lambda m: m[1] + block(m["name"]) + m[4], text)


def default_root() -> Path:
    """Return the repository this module lives in (editable install), else the working directory."""
    here = Path(__file__).resolve().parents[3]
    return here if (here / "docs").is_dir() else Path.cwd()


def outdated(root: Path) -> dict[str, tuple[str, str]]:
    """``{file: (current text, generated text)}`` of every file that differs."""
    result = {}
    for rel, expected in FILES.items():
        path = root / rel
        if not path.is_file():
            raise DocsError(f"{path} does not exist")
        current = path.read_text()
        wanted = render(current, rel, expected)
        if wanted != current:
            result[rel] = (current, wanted)
    return result


def main(argv: Sequence[str] | None = None) -> int:
    """Write the generated docs, or with ``--check`` only compare them; return the exit code.

    Exit code 1: out of date, 2: error.
    """
    parser = argparse.ArgumentParser(prog=COMMAND.split()[-1], description=__doc__.split("\n")[0])
    parser.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 if a file differs from what it would be",
    )
    parser.add_argument(
        "--root",
        type=Path,
        default=None,
        help="repository root (default: the one this module is in)",
    )
    ns = parser.parse_args(argv)
    root = ns.root or default_root()
    try:
        stale = outdated(root)
    except DocsError as exc:
        print(f"docs_gen: error: {exc}", file=sys.stderr)
        return 2
    if ns.check:
        for rel, (current, wanted) in stale.items():
            diff = difflib.unified_diff(
                current.splitlines(),
                wanted.splitlines(),
                rel,
                f"{rel} (generated)",
                lineterm="",
                n=1,
            )
            print("\n".join(list(diff)[:40]))
        if stale:
            print(f"docs_gen: out of date: {', '.join(stale)}; run '{COMMAND}'", file=sys.stderr)
            return 1
        return 0
    for rel, (_, wanted) in stale.items():
        (root / rel).write_text(wanted)
        print(f"docs_gen: wrote {rel}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
