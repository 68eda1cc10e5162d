"""The parameter machinery: a change is validated as a whole before anything is stored, a
rejected change changes nothing, and params files are checked before rcl reads them."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from grasp_common.params import (
    ParameterError,
    ParamSpec,
    apply_change,
    check_params_file,
    declare,
    params_files,
    rename_fields,
)

PARAMS_DIR = Path(__file__).resolve().parents[3] / "ros2_ws" / "params"

SPECS = [
    ParamSpec("low", 0.0, "lower end", 0.0, 1.0, unit="m"),
    ParamSpec("high", 0.5, "upper end", 0.0, 1.0, unit="m"),
    ParamSpec("mode", "a", "a choice", choices=("a", "b")),
    ParamSpec("count", 3, "an integer", 1, 10),
]
START = {"low": 0.0, "high": 0.5, "mode": "a", "count": 3}


def ordered(values: dict) -> None:
    """A node's cross-check: ``low`` below ``high``."""
    if values["low"] >= values["high"]:
        raise ParameterError(f"low ({values['low']:g}) must be below high ({values['high']:g})")


# ----------------------------------------------------------------------- apply_change
def test_a_valid_change_gives_the_full_new_snapshot() -> None:
    new = apply_change(SPECS, START, [("low", 0.2)], ordered)
    assert new == {**START, "low": 0.2}


def test_a_change_failing_the_cross_check_is_rejected_naming_it_and_changes_nothing() -> None:
    current = dict(START)
    with pytest.raises(ParameterError, match=r"low = 0\.7 rejected: low \(0\.7\) must be below"):
        apply_change(SPECS, current, [("low", 0.7)], ordered)
    assert current == START


def test_the_cross_check_sees_every_value_of_the_change_together() -> None:
    # each alone would break the order; together they keep it
    new = apply_change(SPECS, START, [("high", 0.9), ("low", 0.7)], ordered)
    assert (new["low"], new["high"]) == (0.7, 0.9)
    with pytest.raises(ParameterError, match=r"high = 0\.1"):
        apply_change(SPECS, START, [("low", 0.05), ("high", 0.1), ("low", 0.2)], ordered)


def test_a_valid_change_after_a_rejected_one_applies() -> None:
    current = dict(START)
    with pytest.raises(ParameterError):
        apply_change(SPECS, current, [("low", 0.7)], ordered)
    current = apply_change(SPECS, current, [("high", 0.8)], ordered)
    assert current["high"] == 0.8
    assert apply_change(SPECS, current, [("low", 0.7)], ordered)["low"] == 0.7


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("low", 2.0, r"'low' = 2.0 is outside \[0, 1\] m"),
        ("mode", "c", r"'mode' = 'c' is not one of \['a', 'b'\]"),
        ("count", 2.5, "'count' must be an integer"),
        ("high", "wide", "'high' must be a number"),
        ("high", float("nan"), "'high' must be finite"),
    ],
)
def test_a_value_outside_its_spec_is_rejected_before_the_cross_check(
    name: str, value: object, reason: str
) -> None:
    calls = []
    with pytest.raises(ParameterError, match=reason):
        apply_change(SPECS, START, [(name, value)], calls.append)
    assert calls == []


def test_an_integer_for_a_float_parameter_is_a_float_and_other_names_are_left_alone() -> None:
    new = apply_change(SPECS, START, [("high", 1), ("use_sim_time", True)], ordered)
    assert new["high"] == 1.0 and isinstance(new["high"], float)
    assert "use_sim_time" not in new


def test_a_core_value_error_is_a_rejection() -> None:
    def core(values: dict) -> None:
        raise ValueError("the core says no")

    with pytest.raises(ParameterError, match="count = 4 rejected: the core says no"):
        apply_change(SPECS, START, [("count", 4)], core)


def test_rename_fields_tells_a_core_message_in_parameter_names() -> None:
    text = "need 0 <= min_gap_m < max_gap_m, got min_gap_m = 0.1 m"
    names = {"min_gap_m": "min_gap", "max_gap_m": "max_gap"}
    assert rename_fields(text, names) == "need 0 <= min_gap < max_gap, got min_gap = 0.1 m"


# ----------------------------------------------------------------------- ParamSpec
@pytest.mark.parametrize(
    ("spec", "value", "reason"),
    [
        (ParamSpec("on", True, "a flag"), 1, "'on' must be a bool, got 1"),
        (ParamSpec("count", 3, "an integer"), True, "'count' must be a number, got True"),
        (ParamSpec("gain", 1.0, "a float"), False, "'gain' must be a number"),
        (ParamSpec("gain", 1.0, "a float"), float("inf"), "'gain' must be finite"),
        (ParamSpec("gain", 1.0, "a float", min=0.0), -1.0, r"-1.0 is outside \[0, inf\]$"),
        (ParamSpec("gain", 1.0, "a float", max=2.0), 3.0, r"3.0 is outside \[-inf, 2\]$"),
        (
            ParamSpec("rate", 10.0, "a rate", 1.0, 100.0, unit="Hz"),
            0.5,
            r"'rate' = 0.5 is outside \[1, 100\] Hz",
        ),
        (ParamSpec("name", "x", "a string"), 5, "'name' must be a string, got 5"),
    ],
)
def test_a_spec_rejects_what_breaks_it_naming_the_parameter(
    spec: ParamSpec, value: object, reason: str
) -> None:
    with pytest.raises(ParameterError, match=reason):
        spec.check(value)


@pytest.mark.parametrize(
    ("spec", "value"),
    [
        (ParamSpec("on", False, "a flag"), True),
        (ParamSpec("count", 3, "an integer", 1, 10), 10),
        (ParamSpec("gain", 1.0, "a float"), -1e300),  # no limits: any finite number
        (ParamSpec("gain", 1.0, "a float", 0.0, 1.0), 0),  # an int where a float is expected
        (ParamSpec("name", "x", "any string"), ""),
        (ParamSpec("mode", "a", "a choice", choices=("a", "b")), "b"),
    ],
)
def test_a_spec_accepts_values_within_it(spec: ParamSpec, value: object) -> None:
    spec.check(value)


def test_coerce_turns_only_an_int_for_a_float_parameter_into_a_float() -> None:
    gain = ParamSpec("gain", 1.0, "a float")
    assert gain.coerce(2) == 2.0 and isinstance(gain.coerce(2), float)
    assert gain.coerce(True) is True  # a bool stays a bool (and check rejects it)
    assert gain.coerce("2") == "2"
    count = ParamSpec("count", 3, "an integer")
    assert count.coerce(2) == 2 and isinstance(count.coerce(2), int)
    assert count.coerce(2.0) == 2.0 and isinstance(count.coerce(2.0), float)


# ----------------------------------------------------------------------- declare on a node
@pytest.fixture
def node(monkeypatch):
    """An rclpy node of this process, without parameter services (set_parameters is called
    on it directly)."""
    rclpy = pytest.importorskip("rclpy")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    node = rclpy.create_node("params_test", context=context, start_parameter_services=False)
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def _set(node, name: str, value: object):
    from rclpy.parameter import Parameter

    return node.set_parameters([Parameter(name, value=value)])[0]


@pytest.mark.ros
def test_declare_rejects_an_inconsistent_change_and_keeps_accepting_valid_ones(node) -> None:
    changes: list[dict] = []
    values = declare(node, SPECS, validate=ordered, on_change=changes.append)
    assert values == START

    result = _set(node, "low", 0.7)
    assert not result.successful
    assert "low = 0.7 rejected" in result.reason and "must be below high" in result.reason
    assert node.get_parameter("low").value == 0.0
    assert changes == []

    assert _set(node, "high", 0.9).successful
    assert changes == [{**START, "high": 0.9}]
    assert _set(node, "low", 0.7).successful
    assert node.get_parameter("low").value == 0.7
    assert changes[-1] == {**START, "high": 0.9, "low": 0.7}


@pytest.mark.ros
def test_declare_rejects_out_of_range_and_calls_nothing(node) -> None:
    changes: list[dict] = []
    declare(node, SPECS, validate=ordered, on_change=changes.append)
    result = _set(node, "count", 99)
    assert not result.successful and "count" in result.reason
    assert node.get_parameter("count").value == 3 and changes == []


@pytest.mark.ros
def test_declare_checks_the_start_up_values_with_the_cross_check(node) -> None:
    node.declare_parameter("unrelated", 1)
    bad = [
        ParamSpec("low", 0.8, "lower end", 0.0, 1.0),
        ParamSpec("high", 0.5, "upper end", 0.0, 1.0),
    ]
    with pytest.raises(ParameterError, match=r"low \(0.8\) must be below high \(0.5\)"):
        declare(node, bad, validate=ordered)


# ----------------------------------------------------------------------- params files
def test_params_files_are_the_ros_arguments_named_by_params_file() -> None:
    argv = [
        "node",
        "--params-file",
        "not_ros.yaml",
        "--ros-args",
        "-p",
        "a:=1",
        "--params-file",
        "one.yaml",
        "--",
        "--params-file",
        "app.yaml",
        "--ros-args",
        "--params-file",
        "two.yaml",
        "--params-file",
    ]
    assert params_files(argv) == ["one.yaml", "two.yaml"]


@pytest.mark.parametrize("path", sorted(PARAMS_DIR.glob("*.yaml")), ids=lambda p: p.name)
def test_the_project_params_files_pass(path: Path) -> None:
    check_params_file(path)


@pytest.mark.parametrize(
    "text",
    [
        "",
        "# only a comment\n",
        "/**:\n  ros__parameters: {}\n",
        "/ns:\n  node:\n    ros__parameters:\n      a: 1\n      b: {c: [1, 2]}\n",
        "/**:\n  ros__parameters:\n    names: [a, b]\n---\n/**:\n  ros__parameters: {}\n",
    ],
)
def test_valid_params_files_pass(tmp_path: Path, text: str) -> None:
    path = tmp_path / "params.yaml"
    path.write_text(text)
    check_params_file(path)


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("/**:\n  ros__parameters:\n    max_force: [1, 2\n", "invalid YAML at line 4"),
        ('"just a string"\n', "expected a mapping of node names to 'ros__parameters'"),
        ("42\n", "expected a mapping"),
        ("- a\n- b\n", "expected a mapping"),
        ("/**: 5\n", "'/\\*\\*' must be a node name or namespace"),
        ("/**:\n  ros__parameters: 5\n", "'ros__parameters' of '/\\*\\*' must be a mapping"),
        ("/**:\n  ros__parameters:\n    a: [1, x]\n", "parameter 'a' of '/\\*\\*' must be a list"),
        ("/**:\n  max_force: 4.0\n", "'/\\*\\*/max_force' must be a node name"),
    ],
)
def test_malformed_params_files_are_rejected_naming_the_file(
    tmp_path: Path, text: str, reason: str
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=reason) as err:
        check_params_file(path)
    assert str(err.value).startswith(f"params file '{path}': ")
    assert "\n" not in str(err.value)


def test_a_missing_params_file_is_rejected_naming_it(tmp_path: Path) -> None:
    path = tmp_path / "missing.yaml"
    with pytest.raises(ParameterError, match=re.escape(f"params file '{path}': cannot read")):
        check_params_file(path)


@pytest.mark.ros
def test_declare_describes_each_parameter_with_its_range_unit_and_choices(node) -> None:
    specs = [
        *SPECS,
        ParamSpec("fixed", 2.0, "set at start", min=1.0, read_only=True),
        ParamSpec("free", 1.0, "no limits"),
    ]
    declare(node, specs)
    low, count, mode, fixed, free = node.describe_parameters(
        ["low", "count", "mode", "fixed", "free"]
    )
    assert low.description == "lower end [m]"
    assert [(r.from_value, r.to_value) for r in low.floating_point_range] == [(0.0, 1.0)]
    assert [(r.from_value, r.to_value) for r in count.integer_range] == [(1, 10)]
    assert mode.description == "a choice (one of: a, b)"
    assert not mode.floating_point_range and not mode.integer_range
    assert fixed.read_only and not low.read_only
    assert fixed.floating_point_range[0].from_value == 1.0
    assert fixed.floating_point_range[0].to_value == 1e300  # no upper limit
    assert not free.floating_point_range
    result = _set(node, "fixed", 3.0)
    assert not result.successful and node.get_parameter("fixed").value == 2.0
