"""The Foxglove layout names only contract topics, fields their types have, and services.

The layout (``grasp_bringup/layouts/grasp.json``, the Foxglove app's export format) serves
the live bridge and recorded bags alike, so every topic it plots must be a contract topic
(as the bridge advertises it and a bag records it: absolute names) and every message path
must lead through the fields of the topic's message definition to a plottable value.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.base import Nodetype

from grasp_bag.reader import open_bag
from grasp_bringup.foxglove_bridge import layout_path
from grasp_common import contract

# grasp_bringup.foxglove_bridge imports rclpy (no node is made here).
pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_BAG = ROOT / "bags" / "box1"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
CONTRACT = {("/" + t.name).replace("//", "/"): t for t in contract.TOPICS}
SERVICES = {"/" + contract.GRASP_START, "/" + contract.GRASP_RELEASE}
_TOKEN = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def load_layout() -> dict:
    return json.loads(layout_path().read_text())


def mosaic_leaves(node) -> list[str]:
    """The panel ids of a mosaic tree, in order."""
    if isinstance(node, str):
        return [node]
    return mosaic_leaves(node["first"]) + mosaic_leaves(node["second"])


def message_paths(layout: dict) -> list[str]:
    """Every message path the panels read (plots, state transitions, raw messages)."""
    paths = []
    for panel_id, cfg in layout["configById"].items():
        kind = panel_id.split("!")[0]
        if kind in ("Plot", "StateTransitions"):
            paths += [p["value"] for p in cfg["paths"]]
        elif kind == "RawMessages":
            paths.append(cfg["topicPath"])
    return paths


def field_type(msgtype: str, fields: list[str]) -> str:
    """The primitive type at ``fields`` inside ``msgtype`` (KeyError naming the bad step)."""
    current: tuple = (Nodetype.NAME, msgtype)
    for token in fields:
        match = _TOKEN.match(token)
        if match is None:
            raise KeyError(f"'{token}' is not a field name")
        name, indices = match.groups()
        if current[0] != Nodetype.NAME:
            raise KeyError(f"'{name}': the value before it is not a message")
        members = dict(TYPESTORE.fielddefs[current[1]][1])
        if name not in members:
            raise KeyError(f"{current[1]} has no field '{name}'")
        current = members[name]
        for _ in re.findall(r"\[\d+\]", indices):
            if current[0] not in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                raise KeyError(f"'{name}' is not an array")
            current = current[1][0]
    if current[0] != Nodetype.BASE:
        raise KeyError(f"the path ends at the message {current[1]}, not at a value")
    return current[1][0]


def check_path(path: str) -> contract.Topic:
    """The contract topic a message path reads (KeyError if it or its fields do not exist)."""
    topic_name = max(
        (t for t in CONTRACT if path == t or path.startswith(t + ".")), key=len, default=None
    )
    if topic_name is None:
        raise KeyError(f"{path}: no contract topic")
    topic = CONTRACT[topic_name]
    rest = path[len(topic_name) + 1 :]
    if rest:
        field_type(topic.type, rest.split("."))
    return topic


def test_the_layout_is_package_data_in_the_apps_format() -> None:
    path = layout_path()
    assert path.is_file(), path
    assert path.parent.parent.name == "grasp_bringup"  # inside the Python package
    layout = load_layout()
    assert {"configById", "layout", "globalVariables", "userNodes"} <= set(layout)
    leaves = mosaic_leaves(layout["layout"])
    assert len(leaves) == len(set(leaves)), "a panel appears twice"
    assert set(leaves) == set(layout["configById"]), "panels without a place, or the reverse"


def test_every_message_path_exists_in_the_contract() -> None:
    paths = message_paths(load_layout())
    assert paths
    bad = {}
    for path in paths:
        try:
            check_path(path)
        except KeyError as exc:
            bad[path] = str(exc)
    assert not bad, bad


@pytest.mark.parametrize(
    "path",
    [
        "/fsr/force.wrench.force.q",  # no such field
        "/fsr/force.wrench.force",  # a message, not a value
        "/fsr/forces.wrench.force.z",  # no such topic
        "/slip/velocity.twist.linear.y[0]",  # not an array
        "/gripper/joint_states.position[0].x",  # a float has no fields
    ],
)
def test_the_path_check_rejects_what_does_not_exist(path: str) -> None:
    with pytest.raises(KeyError):
        check_path(path)


def test_array_elements_are_valid_paths() -> None:
    assert field_type(contract.GRIPPER_JOINT_STATES.type, ["position[0]"]) == "float64"


def test_the_panels_show_the_thesis_signals_the_state_and_the_diagnostics() -> None:
    layout = load_layout()
    plotted = {
        p["value"]
        for pid, cfg in layout["configById"].items()
        if pid.startswith("Plot!")
        for p in cfg["paths"]
    }

    def path(topic: contract.Topic, field: str) -> str:
        return f"/{topic.name}.{field}"

    thesis = {  # figures 3.6-3.15: F_a, F_d, F_d^v, F_d^w, v, w
        "F_a": path(contract.FSR_FORCE, "wrench.force.z"),
        "F_d": path(contract.DESIRED_FORCE, "wrench.force.z"),
        "F_d^v": path(contract.DESIRED_FORCE_V, "wrench.force.z"),
        "F_d^w": path(contract.DESIRED_FORCE_W, "wrench.force.z"),
        "v": path(contract.SLIP_VELOCITY, "twist.linear.y"),
        "w": path(contract.SLIP_VELOCITY, "twist.angular.z"),
    }
    missing = {k: v for k, v in thesis.items() if v not in plotted}
    assert not missing, missing
    kinds = {pid.split("!")[0]: cfg for pid, cfg in layout["configById"].items()}
    states = [
        p["value"]
        for pid, cfg in layout["configById"].items()
        if pid.startswith("StateTransitions!")
        for p in cfg["paths"]
    ]
    assert path(contract.GRASP_STATE, "data") in states
    diagnostics = [
        cfg["topicToRender"]
        for pid, cfg in layout["configById"].items()
        if pid.startswith(("DiagnosticSummary!", "DiagnosticStatusPanel!"))
    ]
    assert diagnostics and set(diagnostics) == {contract.DIAGNOSTICS.name}
    assert "DiagnosticSummary" in kinds


def test_the_buttons_call_the_contract_services() -> None:
    layout = load_layout()
    called = {
        cfg["serviceName"]
        for pid, cfg in layout["configById"].items()
        if pid.startswith("ServiceCall!")
    }
    assert called == SERVICES
    for pid, cfg in layout["configById"].items():
        if pid.startswith("ServiceCall!"):
            assert json.loads(cfg["requestPayload"]) == {}  # std_srvs/Trigger has no fields


def test_a_recorded_bag_has_every_topic_the_layout_reads() -> None:
    if not SAMPLE_BAG.is_dir():
        pytest.skip(f"no sample bag at {SAMPLE_BAG}")
    recorded = open_bag(SAMPLE_BAG).topics()
    layout = load_layout()
    for path in message_paths(layout):
        topic = check_path(path)
        name = "/" + topic.name.lstrip("/")
        assert recorded.get(name) == topic.type, (path, recorded.get(name))
